"""The geofence in a whole mission: a vehicle carried out of the area is aborted with a reason in the JSON;
with the geofence off it keeps searching outside; in the paper scenario it changes nothing."""

from __future__ import annotations

from cpt_behaviors.core.geofence import Geofence
from cpt_mission import layers as L
from cpt_mission.mission import Mission, run_mission
from cpt_mission.scenario import load_scenario

# a through-water vehicle of 1 m/s in a 3 m/s current: it cannot make way back into the area
CARRIED = ["behaviors.geofence.enabled=true", "flow.mean=[3.0, 0.0]", "vehicle.speed_mode=water", "vehicle.max_speed=1.0",
           "behaviors.geofence.abort_after=20", "t_max=300"]


def test_a_vehicle_carried_out_of_the_area_aborts_the_mission_with_the_reason():
    m = Mission(load_scenario("paper", CARRIED), 3, trace=True)
    r = m.run()
    assert r["aborted"].startswith("outside the operating area for more than 20 s")
    assert r["outcome"] == "aborted" and r["declared"] is None and r["t_mission_s"] is None
    t_end = m.trace.t[-1] - m.t0
    assert t_end < 120.0, "the mission ends at the abort, not at T_max"
    assert "geofence" in m.trace.active  # it tried to bring the vehicle back first


def test_without_the_geofence_the_same_vehicle_searches_on_outside_the_area():
    m = Mission(load_scenario("paper", CARRIED + ["behaviors.geofence.enabled=false", "t_max=120"]), 3, trace=True)
    r = m.run()
    assert "aborted" not in r
    assert max(m.trace.x) > 150.0  # nothing watched the area


def test_in_simulation_the_geofence_is_off_unless_set_and_on_for_a_vehicle():
    paper = load_scenario("paper")
    assert "geofence" not in [la.name for la in L.layers_for(paper)]  # Table I has none
    assert [la.name for la in L.layers_for(L.for_vehicle(paper))][-1] == "geofence"  # top priority
    off = load_scenario("paper", ["behaviors.geofence.enabled=false"])
    assert "geofence" not in [la.name for la in L.layers_for(L.for_vehicle(off))]


def test_with_the_geofence_on_a_mission_that_stays_inside_is_unchanged():
    r = run_mission(load_scenario("paper", ["behaviors.geofence.enabled=true"]), 2)
    off = run_mission(load_scenario("paper"), 2)
    r.pop("wall_s", None)
    off.pop("wall_s", None)
    assert r == off and "aborted" not in r


def test_a_mission_that_traces_the_plume_past_the_edge_is_turned_back():
    """Seed 251 of the paper scenario sweeps 22 m beyond the area's north-west corner at t = 309 s (Find-Plume
    follows the meandering flow) without the geofence; with it, the vehicle is turned back at the fence."""
    def worst(sets):
        m = Mission(load_scenario("paper", sets + ["t_max=400"]), 251, trace=True)
        m.run()
        g = Geofence()
        return max(g.beyond(x, y) for x, y in zip(m.trace.x, m.trace.y, strict=True)), m.trace.active

    assert worst([])[0] > 15.0
    beyond, active = worst(["behaviors.geofence.enabled=true"])
    assert "geofence" in active and beyond < 10.0 + 3.0  # the fence plus the turn
