"""Avoid-Obstacle: steering around sonar contacts on the path the vehicle really flies (zero collisions
in a closed loop with the simulator's obstacle model, from every side, next to a waypoint, in a
U-turn beside a rock), activation only for contacts on the wanted path, and the stuck detector
(fires in kelp, not in open water, not under strong current drift) with its escape out of the bed."""

import math

import numpy as np
import pytest

from cpt_behaviors.core.avoid_obstacle import (
    AvoidObstacle,
    AvoidObstacleParams,
    SonarScan,
    StuckDetector,
    predict_paths,
)
from cpt_behaviors.core.geometry import heading_to, wrap_angle
from cpt_behaviors.core.types import Command, Sensing
from cpt_sim.core.obstacles import (
    Circle,
    Kelp,
    ObstacleField,
    Obstacles,
    Polygon,
    Rock,
    SonarParams,
    contains,
    sonar_scan,
)

DT = 0.1
SONAR = SonarParams()


def _scan(obstacles, x, y, yaw):
    return SonarScan(SONAR.angle_min, SONAR.angle_increment,
                     tuple(sonar_scan(obstacles, x, y, yaw, SONAR).tolist()), SONAR.range_max)


def _closed_loop(obstacles, start, goal, t_end=120.0, current=(0.0, 0.0), through_water=False, params=None,
                 seed=0, waypoints=None, accept=1.0, yaw=None, speed=2.0):
    """Point vehicle (1 rad/s turn limit, as the simulator's kernel) seeking ``goal`` (or each of
    ``waypoints`` in turn, reached within ``accept`` m) at ``speed``; Avoid-Obstacle above it, told the
    wish and the command as the mission runner does; the simulator's ObstacleField corrects each
    tick's move. Returns (field, avoid, track, reached) with track rows (t, x, y, yaw, phase)."""
    field = ObstacleField(obstacles, np.random.default_rng(seed))
    avoid = AvoidObstacle(params or AvoidObstacleParams(speed_over_ground=not through_water))
    goals = list(waypoints) if waypoints is not None else [goal]
    x, y = start
    yaw = heading_to(x, y, *goals[0]) if yaw is None else yaw
    track = []
    for k in range(int(t_end / DT)):
        t = k * DT
        s = Sensing(t, x, y, yaw, current[0], current[1], 0.0)
        want = Command("find_plume", True, heading_to(x, y, *goals[0]), speed)
        a = avoid.step(s, _scan(obstacles, x, y, yaw))
        cmd = a if a.active else want
        avoid.notify_wanted(want)
        avoid.notify_command(cmd)
        yaw = wrap_angle(yaw + max(-DT, min(DT, wrap_angle(cmd.heading - yaw))))
        vx, vy = cmd.speed * math.cos(yaw), cmd.speed * math.sin(yaw)
        if through_water:
            vx, vy = vx + current[0], vy + current[1]
        m = field.constrain(x, y, x + vx * DT, y + vy * DT, yaw, DT)
        x, y = m.x, m.y
        track.append((t, x, y, yaw, avoid.phase))
        if math.hypot(goals[0][0] - x, goals[0][1] - y) < accept:
            goals.pop(0)
            if not goals:
                return field, avoid, track, True
    return field, avoid, track, False


def _min_distance(shape, track):
    if isinstance(shape, Circle):
        return min(math.hypot(x - shape.x, y - shape.y) - shape.r for _, x, y, *_ in track)
    v = np.asarray(shape.vertices)
    w = np.roll(v, -1, axis=0)
    best = math.inf
    for _, x, y, *_ in track:
        e = w - v
        u = np.clip(((x - v[:, 0]) * e[:, 0] + (y - v[:, 1]) * e[:, 1]) / (e ** 2).sum(1), 0.0, 1.0)
        best = min(best, float(np.min(np.hypot(v[:, 0] + u * e[:, 0] - x, v[:, 1] + u * e[:, 1] - y))))
    return best


# -- path prediction ------------------------------------------------------------------------------
def test_predicted_path_is_the_kernels_turn_then_straight_leg():
    # integrate the guidance as the simulator's kernel does (yaw slews at 1 rad/s, dt = 0.01 s)
    x, y, yaw, h, v = 3.0, -2.0, 0.3, 0.3 + 2.0, 2.0
    pts = []
    for _ in range(800):
        yaw += max(-0.01, min(0.01, wrap_angle(h - yaw)))
        x, y = x + v * math.cos(yaw) * 0.01, y + v * math.sin(yaw) * 0.01
        pts.append((x, y))
    pts = np.array(pts)
    px, py, s, valid = predict_paths(3.0, -2.0, 0.3, [h], v, 1.0, straight=10.0, step=0.5)
    assert valid[0].sum() == int((2.0 * 2.0 + 10.0) / 0.5)  # 2 m radius x 2 rad of arc + 10 m
    along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
    for k in np.flatnonzero(valid[0]):
        j = int(np.argmin(np.abs(along - s[k])))
        assert math.hypot(px[0, k] - pts[j, 0], py[0, k] - pts[j, 1]) < 0.05


def test_a_u_turn_beside_a_rock_is_blocked_although_the_straight_ray_is_clear():
    # heading north 3 m east of a wall of returns; the wish (south-south-west) turns left through the wall
    avoid = AvoidObstacle()
    wall = SonarScan(0.0, 0.0, (), 30.0)
    avoid.step(Sensing(0.0, 0.0, 0.0, math.pi / 2, 0.0, 0.0, 0.0), wall)
    avoid._cxy = np.array([(-3.0, yy) for yy in np.arange(-12.0, 12.0, 0.5)])
    avoid._ct = np.zeros(len(avoid._cxy))
    s = Sensing(0.1, 0.0, 0.0, math.pi / 2, 0.0, 0.0, 0.0)
    want = math.radians(-100.0)
    px, py, _, valid = predict_paths(0.0, 0.0, math.pi / 2, [want], 2.0, 1.0, 8.0, 1.0)
    assert px[valid].min() < -3.0  # the arc (2 m radius, to the left) crosses the wall
    assert not avoid.path_free(s, want, 2.0, 8.0)
    assert avoid.path_free(s, math.radians(-80.0), 2.0, 8.0)  # turning right, away from the wall
    avoid.notify_wanted(Command("find_plume", True, want, 2.0))
    cmd = avoid.step(s, None)
    assert cmd.active and wrap_angle(cmd.heading - math.pi / 2) < 0.0  # it turns right


# -- activation -----------------------------------------------------------------------------------
@pytest.mark.parametrize("angle, rng", [(math.pi / 2, 4.0), (-math.pi / 2, 3.0), (math.pi, 3.0),
                                        (math.radians(60.0), 5.0), (0.0, 25.0)])
def test_no_activation_for_contacts_beside_behind_or_far_ahead(angle, rng):
    avoid = AvoidObstacle()
    avoid.notify_wanted(Command("find_plume", True, 0.0, 2.0))
    s = Sensing(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert not avoid.step(s, SonarScan(angle, 0.1, (rng,), 30.0)).active
    assert avoid.phase == "idle"


def test_activates_for_a_contact_on_the_wanted_path_and_steers_off_it():
    avoid = AvoidObstacle()
    avoid.notify_wanted(Command("find_plume", True, 0.0, 2.0))
    ahead = SonarScan(0.0, 0.1, (6.0,), 30.0)
    cmd = avoid.step(Sensing(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0), ahead)
    assert cmd.active and cmd.behavior == "avoid_obstacle" and abs(wrap_angle(cmd.heading)) > 0.2
    # the wish turning away from the contact: free, released
    avoid.notify_wanted(Command("find_plume", True, math.pi / 2, 2.0))
    assert not avoid.step(Sensing(0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0), None).active


def test_idle_in_open_water():
    _, avoid, track, reached = _closed_loop(Obstacles(), (20.0, 0.0), (80.0, 0.0))
    assert reached and all(p == "idle" for *_, p in track) and avoid.stuck_events == 0


# -- closed loop around rocks ---------------------------------------------------------------------
@pytest.mark.parametrize("shape", [Circle(50.0, 0.0, 5.0), Polygon(((46.0, -6.0), (54.0, -4.0), (52.0, 7.0), (47.0, 5.0)))])
def test_steers_around_a_rock_on_the_way_to_the_goal_with_zero_collisions(shape):
    obs = Obstacles(rocks=(Rock(shape),))
    field, avoid, track, reached = _closed_loop(obs, (20.0, 0.3), (80.0, 0.0))
    assert reached
    assert field.collisions == 0
    assert any(p == "avoid" for *_, p in track)
    assert _min_distance(shape, track) > 1.5  # kept (about) the 2 m clearance
    assert not any(contains(shape, x, y) for _, x, y, *_ in track)
    # it only took over near the rock
    assert all(abs(x - 50.0) < 25.0 for _, x, _, _, p in track if p != "idle")


@pytest.mark.parametrize("approach", range(0, 360, 45))
@pytest.mark.parametrize("offset", [0.0, 4.0])
def test_zero_collisions_from_every_approach_angle(approach, offset):
    rock = Circle(0.0, 0.0, 4.0)
    a = math.radians(approach)
    n = (-math.sin(a), math.cos(a))  # the line through the rock, shifted sideways by offset
    start = (-30.0 * math.cos(a) + offset * n[0], -30.0 * math.sin(a) + offset * n[1])
    goal = (30.0 * math.cos(a) + offset * n[0], 30.0 * math.sin(a) + offset * n[1])
    field, _, track, reached = _closed_loop(Obstacles(rocks=(Rock(rock),)), start, goal, t_end=80.0)
    assert reached and field.collisions == 0
    assert _min_distance(rock, track) > 1.5


@pytest.mark.parametrize("speed", [2.0, 3.0])
def test_zero_collisions_with_a_rock_next_to_a_waypoint(speed):
    # the lower layer steers to waypoints; one lies 3.5 m from the rock's edge; another 0.3 m off the
    # edge, inside the clearance: the lower layer keeps pulling the vehicle at the rock for 90 s
    rock = Circle(50.0, 0.0, 4.0)
    obs = Obstacles(rocks=(Rock(rock),))
    field, _, track, reached = _closed_loop(obs, (20.0, 0.0), None, t_end=150.0, speed=speed, accept=1.5,
                                            waypoints=[(50.0, 7.5), (70.0, 0.0), (40.0, -3.0)])
    assert reached and field.collisions == 0 and _min_distance(rock, track) > 1.0
    field, _, track, reached = _closed_loop(obs, (20.0, 0.0), None, t_end=90.0, speed=speed,
                                            waypoints=[(50.0, -4.3)])
    assert not reached and field.collisions == 0 and _min_distance(rock, track) > 1.0


def test_reversing_course_right_beside_a_rock_does_not_turn_into_it():
    # heading north 4 m east of a rock's edge when the lower layer wants to go back south-west
    rock = Circle(0.0, 0.0, 4.0)
    for goal in [(-10.0, -40.0), (10.0, -40.0), (-30.0, -5.0)]:
        field, _, track, reached = _closed_loop(Obstacles(rocks=(Rock(rock),)), (8.0, -6.0), goal,
                                                yaw=math.pi / 2, t_end=90.0)
        assert reached and field.collisions == 0 and _min_distance(rock, track) > 1.0, goal


def test_gap_between_two_rocks_narrower_than_the_clearance_is_not_taken():
    rocks = (Rock(Circle(50.0, 4.5, 3.0)), Rock(Circle(50.0, -4.5, 3.0)))  # a 3 m gap: < 2 x 2 m clearance
    field, _, track, reached = _closed_loop(Obstacles(rocks=rocks), (20.0, 0.0), (80.0, 0.0), t_end=120.0)
    assert reached and field.collisions == 0
    assert all(abs(y) > 7.0 for _, x, y, *_ in track if abs(x - 50.0) < 0.5)  # went round, not through


# -- stuck detector and escape --------------------------------------------------------------------
def test_stuck_detector_fires_in_kelp_and_the_vehicle_backs_out_and_goes_around():
    kelp = Kelp(Circle(50.0, 0.0, 6.0), speed_factor=0.3, trap_rate=0.5, trap_duration=60.0)
    field, avoid, track, reached = _closed_loop(Obstacles(kelp=(kelp,)), (20.0, 0.0), (80.0, 0.0), t_end=200.0)
    assert avoid.stuck_events >= 1
    assert any(p == "escape" for *_, p in track)
    assert reached  # around the remembered bed after backing out
    in_kelp = sum(DT for _, x, y, *_ in track if contains(kelp.shape, x, y))
    assert in_kelp < 25.0  # escaped well before the 60 s entanglement would have ended


def test_escape_turns_back_frees_an_entangled_vehicle_and_leaves_the_bed():
    # heading into a bed that entangles at once; the escape must turn > 90° (the release turn) and
    # come out the way the vehicle went in
    kelp = Kelp(Circle(50.0, 0.0, 8.0), speed_factor=0.3, trap_rate=5.0, trap_duration=100.0)
    field, avoid, track, _ = _closed_loop(Obstacles(kelp=(kelp,)), (30.0, 0.0), (80.0, 0.0), t_end=60.0)
    first = next(i for i, r in enumerate(track) if r[4] == "escape")
    t0 = track[first][0]
    out = next((r for r in track[first:] if not contains(kelp.shape, r[1], r[2])), None)
    assert out is not None and out[0] - t0 < 12.0 and out[1] < 43.0  # out on the near side
    assert avoid.soft and all(math.hypot(cx - 50.0, cy) < 10.0 for cx, cy in avoid.soft)


@pytest.mark.parametrize("current", [(-1.6, 0.0), (0.0, 1.8), (0.0, 2.0), (0.0, -2.0), (1.5, 1.5)])
def test_stuck_detector_silent_in_open_water_with_strong_current_drift_through_water(current):
    # Through water, heading east at 2 m/s against 1.6 m/s makes 0.4 m/s over ground: drift, not blockage.
    _, avoid, track, _ = _closed_loop(Obstacles(), (20.0, 0.0), (80.0, 0.0), t_end=60.0, current=current,
                                      through_water=True)
    assert avoid.stuck_events == 0 and all(p == "idle" for *_, p in track)


@pytest.mark.parametrize("current", [(0.0, 2.0), (-2.0, 0.0)])
def test_stuck_detector_silent_in_open_water_with_a_2_m_s_current_over_ground(current):
    # the speed loop holds the commanded speed over ground: the measured current must not matter
    _, avoid, track, reached = _closed_loop(Obstacles(), (20.0, 0.0), (80.0, 0.0), current=current)
    assert reached and avoid.stuck_events == 0 and all(p == "idle" for *_, p in track)


def test_stuck_detector_fires_in_kelp_with_a_2_m_s_cross_current():
    kelp = Kelp(Circle(50.0, 0.0, 6.0), speed_factor=0.3, trap_rate=0.0)
    _, avoid, track, _ = _closed_loop(Obstacles(kelp=(kelp,)), (30.0, 0.0), (80.0, 0.0), t_end=40.0,
                                      current=(0.0, 2.0))
    assert avoid.stuck_events >= 1
    t_in = next(t for t, x, y, *_ in track if contains(kelp.shape, x, y))
    t_escape = next(t for t, *_, p in track if p == "escape")
    assert t_escape - t_in < 4.0  # caught within the 4 s window


def test_without_the_current_the_same_drift_would_look_like_blockage():
    p = AvoidObstacleParams(speed_over_ground=True)  # wrongly assumes a ground-speed loop
    det = StuckDetector(p)
    fired = False
    for k in range(100):  # heading east at 2 m/s through water against 1.6 m/s: 0.4 m/s over ground
        fired |= det.update(Sensing(k * DT, 0.04 * k, 0.0, 0.0, -1.6, 0.0, 0.0), 2.0)
    assert fired
    det = StuckDetector(AvoidObstacleParams(speed_over_ground=False))
    assert not any(det.update(Sensing(k * DT, 0.04 * k, 0.0, 0.0, -1.6, 0.0, 0.0), 2.0) for k in range(100))


def test_stuck_detector_fires_in_kelp_in_ground_mode_with_a_current_and_not_when_stopped():
    det = StuckDetector(AvoidObstacleParams())
    # kelp: 30 % of the commanded 2 m/s over ground, with a 1 m/s cross current (ground mode ignores it)
    hits = [det.update(Sensing(k * DT, 0.06 * k, 0.0, 0.0, 0.0, 1.0, 0.0), 2.0) for k in range(60)]
    assert any(hits) and not any(hits[:40])  # needs a full 4 s window
    det.reset()
    assert not any(det.update(Sensing(k * DT, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0), 0.0) for k in range(100))


def test_remembered_kelp_is_forgotten_after_soft_memory():
    p = AvoidObstacleParams(soft_memory=50.0)
    kelp = Kelp(Circle(50.0, 0.0, 6.0), speed_factor=0.3, trap_rate=0.0)
    _, avoid, track, _ = _closed_loop(Obstacles(kelp=(kelp,)), (30.0, 0.0), (80.0, 0.0), t_end=30.0, params=p)
    assert avoid.soft
    t, x, y, yaw, _ = track[-1]
    avoid.notify_command(Command("find_plume", False))
    avoid.step(Sensing(t + 10.0, x, y, yaw, 0.0, 0.0, 0.0), None)
    assert avoid.soft  # still remembered 10 s on
    avoid.step(Sensing(t + 51.0, x, y, yaw, 0.0, 0.0, 0.0), None)  # > 50 s after the last one
    assert not avoid.soft


# -- sonar memory ---------------------------------------------------------------------------------
def test_scan_points_are_in_the_map_frame_and_skip_no_returns():
    scan = SonarScan(-math.pi / 2, math.pi / 2, (1.0, math.inf, 2.0), 30.0)
    pts = scan.points(10.0, 5.0, math.pi / 2)
    np.testing.assert_allclose(pts, [[11.0, 5.0], [8.0, 5.0]], atol=1e-12)


def test_contacts_are_kept_one_per_cell_and_forgotten_after_contact_memory():
    avoid = AvoidObstacle(AvoidObstacleParams(contact_memory=5.0))
    rock = Obstacles(rocks=(Rock(Circle(10.0, 0.0, 3.0)),))
    for k in range(40):  # the same rock seen for 4 s: the memory does not grow with time
        avoid.step(Sensing(k * DT, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0), _scan(rock, 0.0, 0.0, 0.0))
    n = len(avoid.contacts)
    assert 5 < n < 40
    c = avoid.contacts
    assert np.all(np.abs(np.hypot(c[:, 0] - 10.0, c[:, 1]) - 3.0) < 1e-6)  # on the rock's surface
    avoid.step(Sensing(20.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0), None)
    assert len(avoid.contacts) == 0


def test_a_wish_to_hold_still_next_to_a_rock_is_not_overridden():
    avoid = AvoidObstacle()
    avoid.notify_wanted(Command("declare_source", True, 0.0, 0.0))  # e.g. holding over a point
    assert not avoid.step(Sensing(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0), SonarScan(0.0, 0.1, (3.0,), 30.0)).active
