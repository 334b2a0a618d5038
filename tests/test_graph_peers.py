"""The peer strategies through the node graph: one seed per strategy, graph == runner.

Each strategy's layers are started as nodes from the layer registry (``strategy=<name>``); the
lockstep graph must give the in-process runner's mission JSON — the declared point to 1e-9 m, every
time, the LCDP count, the path lengths — so `cpt benchmark` (in-process) measures what the nodes do.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import pytest

from cpt_bringup import procs

pytestmark = pytest.mark.graph
CPT = [sys.executable, "-m", "cpt_bringup.cli.main"]
#: candidate seeds per peer; the test takes the first whose in-process mission declares (so the
#: declaration and the way home cross the wire too) and ends within 500 s (surge-spiral's tuned
#: rule, refined, mostly declares at its 600 s fallback: of seeds 1-30 only 26 ends within 500 s)
SEEDS = (4, 5, 2, 6, 7, 8, 3, 1, 26)
PEERS = ("surge_cast", "surge_spiral", "infotaxis", "particle_filter")


def _cpt(args, timeout=300):
    return subprocess.run(CPT + args, capture_output=True, text=True, timeout=timeout, env=procs.ros_env())


def assert_same_mission(a: dict, b: dict, strategy: str) -> None:
    """Two mission JSONs of ``strategy`` (the runner's, the graph's) are the same declaring mission:
    the declared point to 1e-9 m, every time, the LCDP count, the path lengths (also
    tests/test_plugins.py, for a plugin's strategy)."""
    assert a["strategy"] == b["strategy"] == strategy
    assert a["outcome"] == b["outcome"]
    assert a["declared"] is not None and b["declared"] is not None
    assert math.dist(a["declared"], b["declared"]) <= 1e-9, (a["declared"], b["declared"])
    for key in ("t_declare_s", "t_d_s", "t_mission_s", "lcdp_count", "seed", "method", "path_m", "path_total_m"):
        assert a[key] == b[key], (key, a[key], b[key])


def _seed(strategy: str) -> tuple[int, dict]:
    from cpt_mission.mission import run_mission
    from cpt_mission.scenario import load_scenario

    sc = load_scenario("paper", [f"strategy={strategy}"])
    for seed in SEEDS:
        r = run_mission(sc, seed)
        if r["declared"] is not None and r["t_mission_s"] is not None and r["t_mission_s"] < 500.0:
            return seed, r
    raise AssertionError(f"{strategy}: no seed of {SEEDS} declares and ends within 500 s: pick new ones")


@pytest.mark.parametrize("strategy", PEERS)
def test_peer_strategy_through_the_graph_equals_the_runner(strategy, ros_domain, tmp_path):
    seed, _ = _seed(strategy)
    args = ["--seed", str(seed), "--set", f"strategy={strategy}", "--json"]
    mission = _cpt(["mission", *args])
    assert mission.returncode == 0, mission.stderr[-2000:]
    launched = _cpt(["launch", *args, "--domain", str(ros_domain), "--run-dir", str(tmp_path / "run"), "--timeout", "250"])
    assert launched.returncode == 0, launched.stderr[-2000:]
    assert "Traceback" not in launched.stderr
    assert_same_mission(json.loads(mission.stdout), json.loads(launched.stdout), strategy)
    run = tmp_path / "run"
    from cpt_bringup.graph import run_logs
    from cpt_mission.layers import LAYERS, layers_for
    from cpt_mission.scenario import load_scenario

    wanted = {la.name for la in layers_for(load_scenario("paper", [f"strategy={strategy}"]))}
    # composed: one process for the mission's nodes and the viz observer; its log holds every node's lines
    assert {p.stem for p in (run / "logs").glob("*.log")} == {"composed", "viz"}
    logs = run_logs(run)
    # the strategy's nodes, none of the paper's others
    assert {la.name for la in LAYERS if f"[{la.node_name}]" in logs} == wanted, logs[-2000:]
    arbiter = (run / "params" / "arbiter.yaml").read_text()
    assert strategy in arbiter
    declarer = next(la.node_name for la in LAYERS if la.name == ("declare_source" if "declare_source" in wanted
                                                                 else strategy))
    assert any(f"[{declarer}]" in ln and "source declared at" in ln for ln in logs.splitlines())
    for pid in json.loads((run / "pids.json").read_text()).values():  # torn down
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)
