"""Obstacles: geometry, the effect on motion (rock stop + collision count, kelp slow-down and
entanglement), the sonar (sees rock, not kelp) and the scenario schema."""

import math
from importlib import resources

import numpy as np
import pytest
import yaml

from cpt_sim.core.obstacles import (
    Circle,
    Kelp,
    ObstacleField,
    Obstacles,
    Polygon,
    Rock,
    SonarParams,
    constrain_motion,
    contains,
    parse_obstacles,
    sonar_scan,
)

SQUARE = Polygon(((0.0, 10.0), (4.0, 10.0), (4.0, 14.0), (0.0, 14.0)))


def test_contains_circle_and_polygon_vectorised():
    assert contains(Circle(0, 0, 1), [0.0, 0.5, 1.5], [0.0, 0.5, 0.0]).tolist() == [True, True, False]
    assert contains(SQUARE, [2.0, 5.0, 2.0], [12.0, 12.0, 9.0]).tolist() == [True, False, False]


def test_sonar_sees_rock_and_not_kelp():
    rock_only = Obstacles(rocks=(Rock(Circle(10.0, 0.0, 2.0)),))
    with_kelp = Obstacles(rocks=rock_only.rocks, kelp=(Kelp(Circle(5.0, 0.0, 2.0)), Kelp(Circle(0.0, 8.0, 3.0))))
    p = SonarParams()
    r1 = sonar_scan(rock_only, 0.0, 0.0, 0.0, p)
    r2 = sonar_scan(with_kelp, 0.0, 0.0, 0.0, p)
    np.testing.assert_array_equal(r1, r2)  # kelp is invisible to the sonar
    ahead = int(np.argmin(np.abs(p.angles())))
    assert r1[ahead] == pytest.approx(8.0, abs=1e-9)
    assert np.isinf(r1[0]) and np.isinf(r1[-1])  # ±90°: nothing there
    only_kelp = Obstacles(kelp=with_kelp.kelp)
    assert np.all(np.isinf(sonar_scan(only_kelp, 0.0, 0.0, 0.0, p)))


def test_sonar_ranges_follow_the_yaw_and_see_polygons():
    obs = Obstacles(rocks=(Rock(SQUARE),))
    p = SonarParams(angle_min=-0.15, angle_max=0.15, angle_increment=0.05)
    assert len(p.angles()) == 7
    r = sonar_scan(obs, 2.0, 0.0, math.pi / 2, p)  # facing north, square's edge y = 10
    np.testing.assert_allclose(r, 10.0 / np.cos(p.angles()), rtol=1e-12)
    far = sonar_scan(obs, 2.0, -30.0, math.pi / 2, p)
    assert np.all(np.isinf(far))  # 40 m > range_max


def test_rock_stops_the_vehicle_at_its_boundary_and_counts_one_collision_per_contact():
    obs = Obstacles(rocks=(Rock(Circle(10.0, 0.0, 2.0)),))
    x, y, blocked, kelp = constrain_motion(obs, 7.5, 0.0, 8.5, 0.0)
    assert blocked and not kelp and x == pytest.approx(8.0, abs=2e-3) and x < 8.0
    field = ObstacleField(obs, np.random.default_rng(0))
    px = 6.0
    for _ in range(20):  # keeps pushing east into the rock for 2 s: one contact
        m = field.constrain(px, 0.0, px + 0.2, 0.0, 0.0, 0.1)
        px = m.x
        assert not contains(Circle(10.0, 0.0, 2.0), m.x, m.y)
    assert field.collisions == 1
    field.constrain(px, 0.0, px - 0.2, 0.0, math.pi, 0.1)  # backs off ...
    field.constrain(px - 0.2, 0.0, px + 0.1, 0.0, 0.0, 0.1)  # ... and hits again
    assert field.collisions == 2


def test_polygon_rock_blocks_a_move_through_its_corner():
    obs = Obstacles(rocks=(Rock(SQUARE),))
    x, y, blocked, _ = constrain_motion(obs, -1.0, 9.0, 5.0, 15.0)  # diagonal through the square
    assert blocked and (x, y) == pytest.approx((0.0, 10.0), abs=2e-3)


def test_kelp_slows_and_entangles_until_the_vehicle_turns_away():
    kelp = Kelp(Circle(0.0, 0.0, 10.0), speed_factor=0.3, trap_rate=1e6, trap_duration=30.0)
    obs = Obstacles(kelp=(kelp,))
    x, y, blocked, in_kelp = constrain_motion(obs, 0.0, 0.0, 1.0, 0.0)
    assert in_kelp and not blocked and x == pytest.approx(0.3)
    field = ObstacleField(obs, np.random.default_rng(0))
    m = field.constrain(0.0, 0.0, 0.2, 0.0, 0.0, 0.1)
    assert m.stuck and (m.x, m.y) == (0.0, 0.0)
    for _ in range(10):  # still heading the same way: stays trapped
        assert field.constrain(0.0, 0.0, 0.2, 0.0, 0.3, 0.1).stuck
    m = field.constrain(0.0, 0.0, -0.2, 0.0, math.pi, 0.1)  # turned around: free (then slow)
    assert not m.stuck and m.x == pytest.approx(-0.06)


def test_entanglement_ends_after_its_duration_and_outside_kelp_nothing_happens():
    obs = Obstacles(kelp=(Kelp(Circle(0.0, 0.0, 5.0), trap_rate=1e6, trap_duration=1.0),))
    field = ObstacleField(obs, np.random.default_rng(0))
    stuck = [field.constrain(0.0, 0.0, 0.2, 0.0, 0.0, 0.1).stuck for _ in range(10)]
    assert all(stuck)
    field._stuck_until = field.t  # duration over (trap_rate is huge, so it would trap again)
    m = field.constrain(20.0, 0.0, 20.2, 0.0, 0.0, 0.1)
    assert (m.x, m.in_kelp, m.stuck) == (20.2, False, False)


def test_parse_obstacles_builds_rocks_and_kelp():
    obs = parse_obstacles([
        {"kind": "rock", "center": [55, -15], "radius": 4},
        {"kind": "rock", "vertices": [[0, 0], [1, 0], [0, 1]], "name": "wedge"},
        {"kind": "kelp", "center": [0, 0], "radius": 3, "speed_factor": 0.5, "trap_rate": 0.0},
    ])
    assert obs.rocks[0] == Rock(Circle(55.0, -15.0, 4.0))
    assert isinstance(obs.rocks[1].shape, Polygon)
    assert obs.kelp[0].speed_factor == 0.5 and obs.kelp[0].trap_rate == 0.0
    assert parse_obstacles(None) == Obstacles() == parse_obstacles([])


@pytest.mark.parametrize(("spec", "msg"), [
    ({"kind": "rock"}, r"obstacles: expected a list"),
    ([{"kind": "tree", "center": [0, 0], "radius": 1}], r"obstacles\[0\]\.kind: expected 'rock' or 'kelp'"),
    ([{"kind": "rock", "center": [0, 0], "radius": -1}], r"obstacles\[0\]\.radius: must be > 0"),
    ([{"kind": "rock", "center": [0], "radius": 1}], r"obstacles\[0\]\.center: expected \[x, y\]"),
    ([{"kind": "rock", "radius": 1}], r"needs both center and radius"),
    ([{"kind": "rock"}], r"either center \+ radius"),
    ([{"kind": "rock", "vertices": [[0, 0], [1, 1]]}], r"at least 3"),
    ([{"kind": "rock", "vertices": [[0, 0], [1, 1], [2, 2]]}], r"zero area"),
    ([{"kind": "rock", "center": [0, 0], "radius": 1, "speed_factor": 0.3}], r"unknown key 'speed_factor' for a rock"),
    ([{"kind": "kelp", "center": [0, 0], "radius": 1, "speed_factor": 1.5}], r"speed_factor: must be <= 1"),
    ([{"kind": "kelp", "center": [0, "a"], "radius": 1}], r"center\[1\]: expected a finite number"),
    (["rock"], r"obstacles\[0\]: expected a mapping"),
])
def test_parse_obstacles_rejects_bad_specs_in_one_line(spec, msg):
    with pytest.raises(ValueError, match=msg) as exc:
        parse_obstacles(spec)
    assert "\n" not in str(exc.value)


def test_builtin_obstacles_scenario_parses_and_keeps_home_and_source_clear():
    text = (resources.files("cpt_bringup") / "scenarios" / "obstacles.yaml").read_text()
    sc = yaml.safe_load(text)
    obs = parse_obstacles(sc["obstacles"])
    assert obs.rocks and obs.kelp
    home, src = (80.0, -30.0), (20.0, 0.0)
    for o in (*obs.rocks, *obs.kelp):
        for px, py in (home, src):  # the vehicle starts free and the source neighbourhood is open
            for ang in np.linspace(0, 2 * np.pi, 16, endpoint=False):
                assert not contains(o.shape, px + 6 * np.cos(ang), py + 6 * np.sin(ang))
