"""Refactors must not move results: 80 fixed missions equal the file stored before the architecture change.

``tests/data/mission_results_before.json`` was written by ``scripts/mission_results.py`` on the
commit before "one tick, one registry" (50 paper seeds, 10 obstacles, 10 verify, 10 refined with the
plume map). Every mission JSON key of that file must be identical (floats bit-for-bit); keys added
since (``path_m``, ``path_total_m``, ``strategy``) are new information, not a moved result.
"""

from __future__ import annotations

import json
import multiprocessing as mp
from pathlib import Path

import pytest

from cpt_bringup.core.mission import run_mission
from cpt_bringup.core.scenario import load_scenario

BEFORE = Path(__file__).resolve().parents[3] / "tests" / "data" / "mission_results_before.json"


def _one(key: str) -> tuple[str, dict]:
    case, seed = key.rsplit("/", 1)
    name, *sets = case.split("+")
    r = run_mission(load_scenario(name, sets), int(seed))
    r.pop("wall_s", None)
    return key, json.loads(json.dumps(r))


@pytest.mark.slow
def test_mission_jsons_of_80_fixed_missions_are_unchanged():
    before = json.loads(BEFORE.read_text())
    assert len(before) == 80
    with mp.get_context("forkserver").Pool(2) as pool:
        after = dict(pool.map(_one, sorted(before), chunksize=4))
    assert all(before[k].keys() <= after[k].keys() for k in before), "a mission JSON key disappeared"
    moved = [k for k in before if before[k] != {key: after[k][key] for key in before[k]}]
    assert not moved, f"{len(moved)} missions moved, e.g. {moved[0]}: {before[moved[0]]} -> {after[moved[0]]}"
