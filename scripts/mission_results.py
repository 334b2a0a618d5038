"""Mission JSONs of 80 fixed missions: the before-file of the architecture change.

``tests/data/mission_results_before.json`` holds, per floating-point target
(``cpt_experiments.results.float_target``: results are bit-for-bit only within one), the mission
JSONs the code of BEFORE (the commit before "one tick, one registry") gives;
``src/cpt_experiments/test/test_results_unchanged.py`` checks today's code against them.

    python scripts/mission_results.py OUT.json   # these missions with the code of this checkout
    python scripts/mission_results.py --add-this-machine
        # BEFORE's code, from a temporary git worktree, on this machine: adds its float target

The second form needs the git history (a clone, not an archive) and this checkout's venv.
"""

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

BEFORE = "f3255ab"
ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "mission_results_before.json"
CASES = (("paper", [], range(1, 51)), ("obstacles", [], range(1, 11)), ("verify", [], range(1, 11)),
         ("paper", ["declare.method=refined", "behaviors.plume_map.enabled=true"], range(1, 11)))


def run(out_path: str) -> None:
    try:  # BEFORE's layout (its worktree's packages come first on the path): the mission was in cpt_bringup
        from cpt_bringup.core.mission import run_mission
        from cpt_bringup.core.scenario import load_scenario
    except ImportError:  # today's
        from cpt_mission.mission import run_mission
        from cpt_mission.scenario import load_scenario

    out = {}
    for name, sets, seeds in CASES:
        sc = load_scenario(name, sets)
        for s in seeds:
            r = run_mission(sc, s)
            r.pop("wall_s", None)
            out[f"{name}{'+' + '+'.join(sets) if sets else ''}/{s}"] = r
    Path(out_path).write_text(json.dumps(out, indent=1, sort_keys=True))


def add_this_machine() -> None:
    from cpt_experiments.results import float_target, machine

    with tempfile.TemporaryDirectory(prefix="cpt-before-") as tmp:
        tree = Path(tmp) / "tree"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(tree), BEFORE], check=True,
                       capture_output=True)
        try:
            # BEFORE's packages shadow this checkout's editable installs (PYTHONPATH comes first)
            path = os.pathsep.join(str(p) for p in sorted((tree / "src").glob("cpt_*")) if p.name != "cpt_interfaces")
            out = Path(tmp) / "before.json"
            subprocess.run([sys.executable, __file__, str(out)], cwd=tree, check=True,
                           env={**os.environ, "PYTHONPATH": path})
            results = json.loads(out.read_text())
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(tree)], check=False)
    doc = json.loads(DATA.read_text())
    doc["targets"][float_target()] = {"cpu": machine()["cpu"], "results": results}
    DATA.write_text(json.dumps(doc, indent=1, sort_keys=True) + "\n")
    print(f"{DATA}: {len(results)} missions of {BEFORE} for {float_target()}")


if __name__ == "__main__":
    if sys.argv[1:] == ["--add-this-machine"]:
        add_this_machine()
    elif len(sys.argv) == 2 and not sys.argv[1].startswith("-"):
        run(sys.argv[1])
    else:
        sys.exit(__doc__)
