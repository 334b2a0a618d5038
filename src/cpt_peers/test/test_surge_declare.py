"""Each surge peer's own declaration rule fits the LCDPs it makes; the paper's SIZ_T settings do not.

The LCDP streams are recorded on the peers' tuning missions (batch seed 7, the tuned motion, the
declaration off: ``scripts/peer_lcdp_streams.py``). A declarator cannot change the vehicle's path
before it declares, so replaying a stream through a rule gives exactly the declaration the rule
would have made in that mission.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import pytest

from cpt_declare.core.methods import make_declarator
from cpt_declare.core.types import DeclareParams
from cpt_peers.core.surge_cast import SurgeCastDeclare
from cpt_peers.core.surge_spiral import SurgeSpiralDeclare
from cpt_ros.types import Lcdp

DATA = Path(__file__).resolve().parent / "data"
PEERS = {"surge_cast": SurgeCastDeclare, "surge_spiral": SurgeSpiralDeclare}
#: the settings Li et al. chose for Maintain-Plume's LCDP pattern, the surge peers' rule before tuning
PAPER = DeclareParams()


def _streams(peer: str) -> dict:
    return json.loads((DATA / f"lcdp_{peer}_seed7.json").read_text())


def _none(v):
    return math.nan if v is None else v


def replay(doc: dict, params: DeclareParams) -> list[str]:
    """Each mission's outcome had it declared with ``params``: success | spurious | over_time."""
    sx, sy = doc["source"]
    out = []
    for m in doc["missions"]:
        d = make_declarator(None, params)
        outcome = "over_time"
        for emitted, t_last, x, y, fu, fv, t_first in m["lcdps"]:
            if emitted > doc["t_max"]:
                break
            decl = d.add_lcdp(Lcdp(t_last, x, y, _none(fu), _none(fv), _none(t_first)), t=emitted)
            if decl is not None:
                outcome = "success" if math.hypot(decl.x - sx, decl.y - sy) <= doc["success_radius"] else "spurious"
                break
        out.append(outcome)
    return out


def _rule(cls) -> DeclareParams:
    r = cls()
    return replace(PAPER, method=r.method, eps_t=r.eps_t, n_dec=r.n_dec)


@pytest.mark.parametrize("peer", sorted(PEERS))
def test_the_peers_own_rule_declares_its_lcdp_pattern_where_the_papers_settings_run_out_of_time(peer):
    doc = _streams(peer)
    own = replay(doc, _rule(PEERS[peer]))
    paper = replay(doc, PAPER)
    n = len(own)
    assert own.count("success") >= THRESHOLDS[peer] * n, (peer, own.count("success"), n)
    assert own.count("success") >= paper.count("success") + MARGIN * n, (peer, own.count("success"), paper.count("success"))
    assert own.count("spurious") <= SPURIOUS * n, "the peer's rule buys its successes with spurious declarations"


@pytest.mark.parametrize("peer", sorted(PEERS))
def test_the_papers_settings_miss_lcdps_that_lie_near_the_source(peer):
    """What the issue saw on surge-spiral: missions with many LCDPs within the success radius that
    SIZ_T at eps_T = 6 m, N_dec = 6 never declares (no six in a row inside a 6 m box)."""
    doc = _streams(peer)
    sx, sy = doc["source"]
    paper = replay(doc, PAPER)
    near = [sum(math.hypot(x - sx, y - sy) <= doc["success_radius"] for e, _, x, y, *_ in m["lcdps"] if e <= doc["t_max"])
            for m in doc["missions"]]
    missed = [k for k, o in zip(near, paper, strict=True) if o == "over_time" and k >= 6]
    assert len(missed) >= MISSED[peer], (peer, sorted(missed))


#: from the recorded streams (40 missions each): the own rule declares 33 (surge-cast: 3 spurious,
#: 4 over time) and 39 (surge-spiral: 1 spurious), the paper's settings 1 and 0 (the rest over
#: time). The bounds sit below what the rules reach and far above what the paper's settings reach,
#: so the test fails if a peer is given the paper's rule back (or SIZ_T's zone test is broken).
THRESHOLDS = {"surge_cast": 0.75, "surge_spiral": 0.9}
#: the own rule beats the paper's settings by at least half of the missions
MARGIN = 0.5
#: spurious declarations of the own rule: at most 10 % of the missions
SPURIOUS = 0.1
#: missions the paper's settings leave undeclared with >= 6 LCDPs within the success radius (35, 40)
MISSED = {"surge_cast": 30, "surge_spiral": 30}
