"""Refactors must not move results: 80 fixed missions equal what the code before the architecture change gave.

``tests/data/mission_results_before.json`` holds the mission JSONs of the commit before "one tick,
one registry" (50 paper seeds, 10 obstacles, 10 verify, 10 refined with the plume map) per
floating-point target (``float_target``: the same code gives other last bits on another CPU, and an
obstacles mission then another path). Every mission JSON key of this machine's entry must be
identical (floats bit-for-bit); keys added since (``path_m``, ``path_total_m``, ``strategy``) are new
information, not a moved result. On a target without an entry the test is skipped and says how to
add one (``scripts/mission_results.py --add-this-machine`` runs the old commit's code here).

The map's missions run with its exact update (``evidence_period: 0``, the only one the old code
had); its default, the update at the evidence's rate, moves results by design and is checked on
1000 hold-out missions instead (``cpt results --only map_rate_exact,map_rate``).
"""

from __future__ import annotations

import json
import multiprocessing as mp
from pathlib import Path

import pytest

from cpt_experiments.results import float_target
from cpt_mission.mission import run_mission
from cpt_mission.scenario import load_scenario

BEFORE = Path(__file__).resolve().parents[3] / "tests" / "data" / "mission_results_before.json"


def _one(key: str) -> tuple[str, dict]:
    case, seed = key.rsplit("/", 1)
    name, *sets = case.split("+")
    if "behaviors.plume_map.enabled=true" in sets:
        sets.append("behaviors.plume_map.evidence_period=0")
    r = run_mission(load_scenario(name, sets), int(seed))
    r.pop("wall_s", None)
    return key, json.loads(json.dumps(r))


@pytest.mark.slow
def test_mission_jsons_of_80_fixed_missions_are_unchanged():
    doc = json.loads(BEFORE.read_text())
    target = float_target()
    if target not in doc["targets"]:
        pytest.skip(f"no results of {doc['before']} for this CPU ({target}; stored: {', '.join(doc['targets'])}): "
                    "python scripts/mission_results.py --add-this-machine")
    before = doc["targets"][target]["results"]
    assert len(before) == 80
    with mp.get_context("forkserver").Pool(2) as pool:
        after = dict(pool.map(_one, sorted(before), chunksize=4))
    assert all(before[k].keys() <= after[k].keys() for k in before), "a mission JSON key disappeared"
    moved = [k for k in before if before[k] != {key: after[k][key] for key in before[k]}]
    assert not moved, f"{len(moved)} missions moved, e.g. {moved[0]}: {before[moved[0]]} -> {after[moved[0]]}"
