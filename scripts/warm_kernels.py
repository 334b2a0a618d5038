"""Compile cpt's numba kernels into their on-disk cache (``cache=True``: ``__pycache__`` beside each
kernel module) once, at install (``make setup``), so no process pays the compile later.

Without it the first process of a fresh install to run a kernel compiles it: ~13 CPU-s for the
plume map's and ~4 for the simulator's, and that process may be a node in the middle of a mission
(a plume-map node under a load of 8 took over 60 s for its first tick; two side-by-side fresh-clone
`.ci/run`s failed on it). Runs the map's own warm-up and a few ticks of a mission per strategy with
kernels of its own; a kernel not reached here still compiles where it is first used, as before.
"""

from cpt_behaviors.core import plume_map
from cpt_mission.mission import Mission
from cpt_mission.scenario import load_scenario

#: the paper scenario's strategies whose cores have compiled kernels (cpt_sim's run in every mission)
STRATEGIES = ([], ["strategy=infotaxis"], ["strategy=particle_filter"])
TICKS = 200  # enough for each core's first update, scoring and sensor sample


def main() -> None:
    plume_map._warm_kernels()
    for sets in STRATEGIES:
        m = Mission(load_scenario("paper", sets), 1)
        for _ in range(TICKS):
            if not m.tick():
                break
    print("numba kernels compiled into their caches")


if __name__ == "__main__":
    main()
