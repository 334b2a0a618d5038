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
    obstacles_from_yaml,
    parse_obstacles,
    ray_hits,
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
    ([{"kind": "rock", "center": [0, 0], "radius": -1}],
         r"^obstacles\[0\]\.radius: -1\.0 is out of range; allowed 0 \(exclusive\) \.\. 1e5 m$"),
    ([{"kind": "rock", "center": [0], "radius": 1}], r"^obstacles\[0\]\.center: \[0\.0\] has 1 element; allowed a list of 2"),
    ([{"kind": "rock", "radius": 1}], r"needs both center and radius"),
    ([{"kind": "rock"}], r"either center \+ radius"),
    ([{"kind": "rock", "vertices": [[0, 0], [1, 1]]}], r"at least 3"),
    ([{"kind": "rock", "vertices": [[0, 0], [1, 1], [2, 2]]}], r"zero area"),
    ([{"kind": "rock", "center": [0, 0], "radius": 1, "speed_factor": 0.3}], r"unknown key 'speed_factor' for a rock"),
    ([{"kind": "kelp", "center": [0, 0], "radius": 1, "speed_factor": 1.5}],
         r"^obstacles\[0\]\.speed_factor: 1\.5 is out of range; allowed 0 \(exclusive\) \.\. 1$"),
        ([{"kind": "kelp", "center": [0, 0], "radius": 1, "trap_rate": -1}], r"^obstacles\[0\]\.trap_rate: -1\.0 is out"),
    ([{"kind": "kelp", "center": [0, "a"], "radius": 1}], r"center: \[0\.0, 'a'\] holds 'a', not a number"),
    (["rock"], r"obstacles\[0\]: expected a mapping"),
])
def test_parse_obstacles_rejects_bad_specs_in_one_line(spec, msg):
    with pytest.raises(ValueError, match=msg) as exc:
        parse_obstacles(spec)
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize(("item", "key"), [
    ({"kind": "rock", "center": [10, 10], "radius": 1e200}, "radius"),
    ({"kind": "kelp", "center": [10, 10], "radius": 1e6}, "radius"),
    ({"kind": "rock", "center": [10, 10], "radius": math.nan}, "radius"),
    ({"kind": "rock", "center": [1e300, 10], "radius": 1}, "center"),
    ({"kind": "rock", "center": [10, -math.inf], "radius": 1}, "center"),
    ({"kind": "rock", "vertices": [[0, 0], [1e200, 0], [0, 1e200]]}, "vertices[1]"),
    ({"kind": "rock", "vertices": [[0, 0], [1, 0], [0, math.nan]]}, "vertices[2]"),
])
def test_huge_or_not_finite_geometry_is_refused_with_the_allowed_range(item, key):
    """Bounded as source and home are (cpt_sim.core.params.COORD): a radius of 1e200 squared was an
    OverflowError in contains(), a vertex of 1e200 an inf area (issue 24)."""
    with pytest.raises(ValueError) as exc:
        parse_obstacles([item])
    text = str(exc.value)
    assert text.startswith(f"obstacles[0].{key}: ") and "allowed" in text and "1e5 m" in text, text
    assert "\n" not in text and len(text) <= 300


def test_obstacles_yaml_is_read_as_a_scenario_file_is():
    """A node's obstacles_yaml: 1e1 is a number (YAML 1.1 alone reads a string), hostile text one line."""
    obs = obstacles_from_yaml("[{kind: rock, center: [1e1, 0], radius: 2e0}]")
    assert obs.rocks[0] == Rock(Circle(10.0, 0.0, 2.0))
    assert obstacles_from_yaml("") == Obstacles()
    laughs = "a: &a [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{c}: &{c} [{', '.join(['*' + p] * 10)}]\n" for p, c in zip("abcdefgh", "bcdefghi", strict=True))
    for text, msg in (("[{kind: rock", "not valid YAML"), (laughs, "refused, more than"),
                      ("[" * 100 + "]" * 100, "refused, nested deeper")):
        with pytest.raises(ValueError, match=msg) as exc:
            obstacles_from_yaml(text)
        assert "\n" not in str(exc.value)


def test_the_simulator_nodes_obstacles_parameter_refuses_a_huge_rock_in_one_line():
    """-p obstacles_yaml:=... says what a scenario file says for it (cpt_bringup's test_scenario.py, through the CLI)."""
    from cpt_sim.nodes.sim_node import _parse_obstacles

    with pytest.raises(SystemExit) as e:
        _parse_obstacles("[{kind: rock, center: [10, 10], radius: 1e200}]")
    assert str(e.value.code) == ("cpt_sim: obstacles_yaml: obstacles[0].radius: 1e+200 is out of range; "
                                 "allowed 0 (exclusive) .. 1e5 m")


def test_the_largest_allowed_geometry_computes_without_overflow():
    obs = parse_obstacles([{"kind": "rock", "center": [1e5, -1e5], "radius": 1e5},
                           {"kind": "rock", "vertices": [[-1e5, -1e5], [1e5, -1e5], [1e5, 1e5]]}])
    with np.errstate(all="raise"):
        assert bool(contains(obs.rocks[0].shape, 0.0, 0.0)) is False
        assert bool(contains(obs.rocks[1].shape, 5e4, -5e4)) is True


def test_builtin_obstacles_scenario_parses_and_keeps_home_and_source_clear():
    text = (resources.files("cpt_mission") / "scenarios" / "obstacles.yaml").read_text()
    sc = yaml.safe_load(text)
    obs = parse_obstacles(sc["obstacles"])
    assert obs.rocks and obs.kelp
    home, src = (80.0, -30.0), (20.0, 0.0)
    for o in (*obs.rocks, *obs.kelp):
        for px, py in (home, src):  # the vehicle starts free and the source neighbourhood is open
            for ang in np.linspace(0, 2 * np.pi, 16, endpoint=False):
                assert not contains(o.shape, px + 6 * np.cos(ang), py + 6 * np.sin(ang))


# ---- the fast paths (bounding-box prefilters, cached arrays) against straightforward references ----
def _scenario_obstacles() -> Obstacles:
    text = (resources.files("cpt_mission") / "scenarios" / "obstacles.yaml").read_text()
    return parse_obstacles(yaml.safe_load(text)["obstacles"])


def _mixed_obstacles() -> Obstacles:
    """The scenario's shapes plus a rock and kelp overlapping (a rock inside a kelp bed)."""
    sc = _scenario_obstacles()
    tri = Polygon(((0.0, 0.0), (6.0, 1.0), (2.0, 5.0)))
    return Obstacles(rocks=(*sc.rocks, Rock(tri), Rock(Circle(-8.0, 3.0, 1.5))),
                     kelp=(*sc.kelp, Kelp(Circle(-6.0, 2.0, 5.0), speed_factor=0.5, trap_rate=2.0,
                                          trap_duration=0.5, release_grace=0.3)))


def _reference_scan(obstacles, x, y, yaw, p):
    """Beam by beam against every rock's circles and edges (no prefilter)."""
    circ, edges = obstacles.rock_arrays
    out = []
    for a in yaw + p.angles():
        r = float(ray_hits(circ, edges, x, y, np.cos([a]), np.sin([a]))[0])
        out.append(p.range_min if r < p.range_min else (math.inf if r > p.range_max else r))
    return np.array(out)


def _poses_near(obstacles, rng, n, spread):
    shapes = [o.shape for o in (*obstacles.rocks, *obstacles.kelp)]
    pts = []
    for _ in range(n):
        s = shapes[rng.integers(len(shapes))]
        c = (s.x, s.y) if isinstance(s, Circle) else tuple(np.mean(s.vertices, axis=0))
        pts.append((c[0] + rng.uniform(-spread, spread), c[1] + rng.uniform(-spread, spread),
                    rng.uniform(-math.pi, math.pi)))
    return pts


@pytest.mark.parametrize("params", [SonarParams(), SonarParams(range_max=5.0, range_min=1.0),
                                    SonarParams(angle_min=-3.0, angle_max=3.0, angle_increment=0.05)])
def test_sonar_scan_equals_a_per_beam_reference_bit_for_bit(params):
    obs = _mixed_obstacles()
    rng = np.random.default_rng(11)
    poses = _poses_near(obs, rng, 100, 45.0)
    # poses just inside / outside range_max of a rock's boundary, and inside a rock
    for rock in obs.rocks[:1]:
        c = rock.shape
        for d in (c.r + params.range_max - 1e-9, c.r + params.range_max + 1e-9, c.r + params.range_max + 0.99,
                  c.r + params.range_max + 1.01, 0.5 * c.r):
            poses.append((c.x - d, c.y, 0.0))
    seen = inf_all = 0
    for x, y, yaw in poses:
        got = sonar_scan(obs, x, y, yaw, params)
        want = _reference_scan(obs, x, y, yaw, params)
        assert got.dtype == np.float64 and got.shape == want.shape
        np.testing.assert_array_equal(got, want)
        seen += bool(np.isfinite(got).any())
        inf_all += bool(np.isinf(got).all())
    assert seen > 5 and inf_all > 20  # both the ray-cast and the skipped path were exercised


class _ReferenceField:
    """ObstacleField.constrain written out plainly: every shape tested, every rock ray-cast."""

    def __init__(self, obstacles, rng):
        self.o, self.rng = obstacles, rng
        self.t, self.collisions, self.contact = 0.0, 0, False
        self.stuck_kelp, self.stuck_until, self.stuck_yaw, self.immune_until = None, -math.inf, 0.0, -math.inf

    def kelp(self, x, y):
        hits = [k for k in self.o.kelp if bool(contains(k.shape, x, y))]
        return min(hits, key=lambda k: k.speed_factor) if hits else None

    def constrain(self, x0, y0, x1, y1, yaw, dt):
        self.t += dt
        k = self.kelp(x0, y0)
        if self.stuck_kelp is not None:
            turned = abs((yaw - self.stuck_yaw + math.pi) % (2.0 * math.pi) - math.pi)
            if k is None or self.t >= self.stuck_until or turned > self.stuck_kelp.release_turn:
                self.immune_until, self.stuck_kelp = self.t + self.stuck_kelp.release_grace, None
            else:
                return (x0, y0, False, False, True, True)
        if (k is not None and (x1, y1) != (x0, y0) and self.t >= self.immune_until
                and self.rng.random() < -math.expm1(-k.trap_rate * dt)):
            self.stuck_kelp, self.stuck_until, self.stuck_yaw = k, self.t + k.trap_duration, yaw
            return (x0, y0, False, False, True, True)
        if k is not None:
            x1, y1 = x0 + k.speed_factor * (x1 - x0), y0 + k.speed_factor * (y1 - y0)
        dx, dy = x1 - x0, y1 - y0
        dist = math.hypot(dx, dy)
        blocked = False
        if dist > 0.0 and self.o.rocks and not any(bool(contains(r.shape, x0, y0)) for r in self.o.rocks):
            s = float(ray_hits(*self.o.rock_arrays, x0, y0, dx, dy)[0])
            if s <= 1.0:
                s = max(0.0, s - 1e-3 / dist)
                x1, y1, blocked = x0 + s * dx, y0 + s * dy, True
        collided = blocked and not self.contact
        self.contact = blocked
        self.collisions += int(collided)
        return (x1, y1, collided, blocked, k is not None, False)


def test_constrain_equals_the_plain_reference_on_random_walks_through_rocks_and_kelp():
    obs = _mixed_obstacles()
    rng = np.random.default_rng(5)
    field = ObstacleField(obs, np.random.default_rng(42))
    ref = _ReferenceField(obs, np.random.default_rng(42))
    counts = dict(blocked=0, kelp=0, stuck=0, free=0)
    for x, y, yaw in _poses_near(obs, rng, 40, 12.0):
        for _ in range(100):  # a wandering vehicle, 2 m/s for 0.1 s, sometimes a long jump
            step = 0.2 if rng.random() < 0.9 else rng.uniform(1.0, 15.0)
            yaw += rng.normal(0.0, 0.5)
            x1, y1 = x + step * math.cos(yaw), y + step * math.sin(yaw)
            if rng.random() < 0.05:
                x1, y1 = x, y  # holding still
            m = field.constrain(x, y, x1, y1, yaw, 0.1)
            assert tuple(m) == ref.constrain(x, y, x1, y1, yaw, 0.1)
            counts["blocked"] += m.blocked
            counts["kelp"] += m.in_kelp
            counts["stuck"] += m.stuck
            counts["free"] += not (m.blocked or m.in_kelp)
            x, y = m.x, m.y
    assert field.collisions == ref.collisions > 0
    assert field.rng.bit_generator.state == ref.rng.bit_generator.state  # the same draws, in order
    assert min(counts.values()) > 20, counts


def test_constrain_far_from_all_obstacles_is_the_unconstrained_move_without_draws():
    obs = _mixed_obstacles()
    field = ObstacleField(obs, np.random.default_rng(1))
    state = field.rng.bit_generator.state
    rng = np.random.default_rng(2)
    for _ in range(300):
        x0, y0 = rng.uniform(-500.0, 500.0), rng.uniform(200.0, 500.0)  # all shapes lie within |y| < 40
        x1, y1 = x0 + rng.normal(0.0, 3.0), y0 + rng.normal(0.0, 3.0)
        m = field.constrain(x0, y0, x1, y1, 0.0, 0.1)
        assert (m.x, m.y) == (x1, y1) and not (m.collided or m.blocked or m.in_kelp or m.stuck)
        assert constrain_motion(obs, x0, y0, x1, y1) == (x1, y1, False, False)
    assert field.rng.bit_generator.state == state and field.collisions == 0


def test_a_move_ending_just_short_of_a_rock_far_beyond_the_prefilter_box_is_still_blocked():
    # a long move (15 m) from well outside the rock's box to inside it: the box test must not skip it
    obs = Obstacles(rocks=(Rock(Circle(0.0, 0.0, 1.0)),))
    x, y, blocked, _ = constrain_motion(obs, -16.0, 0.0, -1.0 + 1e-12, 0.0)
    assert blocked and x == pytest.approx(-1.0, abs=2e-3) and x < -1.0
    x, y, blocked, _ = constrain_motion(obs, -16.0, 0.0, -1.0 - 1e-6, 0.0)
    assert not blocked and x == -1.0 - 1e-6
