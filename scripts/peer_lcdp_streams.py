#!/usr/bin/env python3
"""Record a surge peer's LCDP streams on tuning missions, for the declaration-rule test.

    .venv/bin/python scripts/peer_lcdp_streams.py surge_cast --runs 40 --seed 7
    .venv/bin/python scripts/peer_lcdp_streams.py surge_spiral --runs 40 --seed 7

Runs the first ``--runs`` missions of batch ``--seed`` (``montecarlo.mission_seeds``; 7 is the peers'
tuning seed, so no hold-out mission is looked at) with the peer's tuned motion and the declaration
switched off (``declare.n_dec`` = 1000), and writes every LCDP the Declare-Source layer received
until T_max to ``src/cpt_peers/test/data/lcdp_<peer>_seed<seed>.json``. A declarator cannot change
the vehicle's path before it declares, so replaying a stream through any rule gives exactly the
declaration that rule would have made in that mission (``test_surge_declare.py``).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from cpt_experiments import montecarlo as mc
from cpt_mission.mission import Mission
from cpt_mission.scenario import load_scenario

OUT = Path(__file__).resolve().parents[1] / "src" / "cpt_peers" / "test" / "data"
NEVER = "declare.n_dec=1000"  # SIZ_T then needs 1000 LCDPs: no mission declares


def record(peer: str, seed: int) -> dict:
    """One mission's LCDPs as the Declare-Source layer got them: [emitted, t_last, x, y, flow_u,
    flow_v, t_first] (s from the mission start, m, m/s; NaN flow or t_first as null)."""
    sc = load_scenario("paper", [f"strategy={peer}", NEVER])
    m = Mission(sc, seed)
    layer = m.cores["declare_source"]
    got = []
    notify = layer.notify_lcdp

    def keep(emitted_t, lcdp):
        got.append([emitted_t - m.t0, lcdp.t_last - m.t0, lcdp.x, lcdp.y, lcdp.flow_u, lcdp.flow_v,
                    lcdp.t_first - m.t0])
        return notify(emitted_t, lcdp)

    layer.notify_lcdp = keep
    m._plan()  # the runner binds the layers' methods once: bind the wrapped one
    r = m.run()
    assert r["declared"] is None, "the declaration was to be off"
    clean = [[None if v != v else round(v, 4) for v in row] for row in got]  # NaN -> null
    return {"seed": seed, "lcdps": clean}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("peer", choices=["surge_cast", "surge_spiral"])
    p.add_argument("--runs", type=int, default=40)
    p.add_argument("--seed", type=int, default=7)
    a = p.parse_args(argv)
    sc = load_scenario("paper", [f"strategy={a.peer}"])
    missions = [record(a.peer, s) for s in mc.mission_seeds(a.seed, a.runs)]
    doc = {"peer": a.peer, "batch_seed": a.seed, "runs": a.runs, "source": sc["source"], "t_max": sc["t_max"],
           "success_radius": sc["mission"]["success_radius"],
           "motion": {k: v for k, v in sc["behaviors"][a.peer].items() if k != "declare"},
           "fields": ["emitted", "t_last", "x", "y", "flow_u", "flow_v", "t_first"], "missions": missions,
           "made_by": f"scripts/peer_lcdp_streams.py {a.peer} --runs {a.runs} --seed {a.seed}"}
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / f"lcdp_{a.peer}_seed{a.seed}.json"
    path.write_text(json.dumps(doc, separators=(",", ":")) + "\n")
    print(f"wrote {path} ({sum(len(m['lcdps']) for m in missions)} LCDPs in {a.runs} missions)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
