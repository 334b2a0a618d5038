"""The scene of a mission: what changes the picture, and what the picture holds."""

from __future__ import annotations

import math

import pytest

from cpt_sim.core.obstacles import parse_obstacles
from cpt_viz.core.scene import COLOURS, Scene, Shape, age_colour


def _zone(diameter: float, eps_t: float = 6.0, declared: bool = False) -> dict:
    return {"t": 10.0, "x": (20.0, 24.0), "y": (-1.0, 2.0), "diameter": diameter, "eps_t": eps_t,
            "declared": declared, "lcdps": [(20.0, -1.0), (24.0, 2.0)], "source": (22.0, 0.5)}


def test_setters_report_a_change_only_when_the_picture_changes():
    s = Scene(home=(80.0, -30.0))
    v0 = s.version
    assert s.set_behavior("find_plume") and not s.set_behavior("find_plume")
    assert s.set_zone(_zone(8.0)) and not s.set_zone(_zone(8.0)) and s.set_zone(_zone(5.0))
    assert s.add_lcdp(1.0, 30.0, 2.0) and not s.add_lcdp(2.0, math.nan, 0.0)
    assert s.set_declared(22.0, 0.5) and not s.set_declared(22.0, 0.5)
    assert s.set_petals([[(1.0, 2.0), (3.0, 4.0)]]) and not s.set_petals([[(1.0, 2.0), (3.0, 4.0)]])
    assert s.set_petals([])
    assert s.version == v0 + 7


def test_lcdps_are_coloured_from_oldest_to_newest():
    s = Scene()
    for t, x in ((5.0, 1.0), (10.0, 2.0), (30.0, 3.0)):
        s.add_lcdp(t, x, 0.0)
    cols = s.lcdp_colours()
    assert cols[0] == age_colour(0.0) and cols[-1] == age_colour(1.0)
    assert cols[1] == pytest.approx(age_colour(0.2))
    # viridis: the newest is the brightest
    assert sum(cols[-1][:3]) > sum(cols[1][:3]) > sum(cols[0][:3])
    lcdp = [sh for sh in s.shapes() if sh.ns == "lcdp"][0]
    assert lcdp.kind == "spheres" and [p[:2] for p in lcdp.points] == [(1.0, 0.0), (2.0, 0.0), (3.0, 0.0)]
    assert list(lcdp.colors) == cols


def test_zone_box_and_label_say_the_diameter_against_eps_t_and_green_once_it_declares():
    s = Scene()
    s.set_zone(_zone(8.0))
    box, label = [sh for sh in s.shapes() if sh.ns == "siz"]
    assert box.kind == "line_strip" and box.points[0] == box.points[-1] and len(box.points) == 5
    assert {p[:2] for p in box.points} == {(20.0, -1.0), (24.0, -1.0), (24.0, 2.0), (20.0, 2.0)}
    assert box.color == COLOURS["zone_open"] and "8.00 m > eps_T 6 m" in label.text
    s.set_zone(_zone(0.0))  # one LCDP: a zone of diameter 0 that has not declared
    box, label = [sh for sh in s.shapes() if sh.ns == "siz"]
    assert box.color == COLOURS["zone_open"] and "0.00 m <= eps_T 6 m" in label.text
    s.set_zone(_zone(5.0, declared=True))
    box, label = [sh for sh in s.shapes() if sh.ns == "siz"]
    assert box.color == COLOURS["zone_declared"] and "5.00 m <= eps_T 6 m" in label.text


def test_declaration_verdict_home_behavior_petals_and_obstacles():
    obstacles = parse_obstacles([{"kind": "rock", "center": [50.0, 0.0], "radius": 3.0},
                                 {"kind": "kelp", "vertices": [[60, 10], [70, 10], [65, 20]]}])
    s = Scene(home=(80.0, -30.0), obstacles=obstacles)
    s.set_declared(22.0, 0.5)
    s.set_verification({"verified": True, "confidence": 0.9, "matched_fraction": 0.1, "blob_area_px": 900})
    s.set_behavior("reacquire_plume")
    s.set_petals([[(30.0, 10.0)], [(31.0, 11.0), (32.0, 10.0), (30.0, 10.0)]])
    s.set_likely((25.0, 1.0))
    by = {}
    for sh in s.shapes():
        by.setdefault(sh.ns, []).append(sh)
    assert by["declared"][0].color == COLOURS["verified"] and "verified (confidence 0.90)" in by["declared"][1].text
    assert by["home"][0].position[:2] == (80.0, -30.0)
    text = by["behavior"][0]
    assert (text.text, text.frame, text.frame_locked) == ("reacquire_plume", "base_link", True)
    assert [len(p.points) for p in by["petals"]] == [1, 3]
    assert by["rock"][0].kind == "cylinder" and by["rock"][0].scale[:2] == (6.0, 6.0)
    assert by["kelp"][0].kind == "line_strip" and by["kelp"][0].points[0] == by["kelp"][0].points[-1]
    assert by["likely_source"][0].position[:2] == (25.0, 1.0)
    assert len({(sh.ns, sh.id) for sh in s.shapes()}) == len(s.shapes())  # (ns, id) names one marker


def test_a_shape_kind_must_be_a_marker_kind():
    with pytest.raises(ValueError, match="kind"):
        Shape("x", 0, "teapot")
