"""Avoid-Obstacle: steering around sonar contacts (zero collisions in a closed loop with the simulator's
obstacle model) and the stuck detector (fires in kelp, not in open water, not under strong current drift)."""

import math

import numpy as np
import pytest

from cpt_behaviors.core.avoid_obstacle import AvoidObstacle, AvoidObstacleParams, SonarScan, StuckDetector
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


def _closed_loop(obstacles, start, goal, t_end=120.0, current=(0.0, 0.0), through_water=False, params=None, seed=0):
    """Point vehicle (1 rad/s turn limit) seeking ``goal`` at 2 m/s; Avoid-Obstacle above it; the
    simulator's ObstacleField corrects each tick's move. Returns (field, avoid, track, reached)."""
    sonar = SonarParams()
    field = ObstacleField(obstacles, np.random.default_rng(seed))
    avoid = AvoidObstacle(params or AvoidObstacleParams(speed_over_ground=not through_water))
    x, y = start
    yaw = heading_to(x, y, *goal)
    track = []
    for k in range(int(t_end / DT)):
        t = k * DT
        s = Sensing(t, x, y, yaw, current[0], current[1], 0.0)
        scan = SonarScan(sonar.angle_min, sonar.angle_increment, tuple(sonar_scan(obstacles, x, y, yaw, sonar)),
                         sonar.range_max)
        want = Command("find_plume", True, heading_to(x, y, *goal), 2.0)
        a = avoid.step(s, scan)
        cmd = a if a.active else want
        avoid.notify_command(cmd)
        err = wrap_angle(cmd.heading - yaw)
        yaw = wrap_angle(yaw + max(-DT, min(DT, err)))
        vx, vy = cmd.speed * math.cos(yaw), cmd.speed * math.sin(yaw)
        if through_water:
            vx, vy = vx + current[0], vy + current[1]
        m = field.constrain(x, y, x + vx * DT, y + vy * DT, yaw, DT)
        x, y = m.x, m.y
        track.append((t, x, y, avoid.phase))
        if math.hypot(goal[0] - x, goal[1] - y) < 1.0:
            return field, avoid, track, True
    return field, avoid, track, False


@pytest.mark.parametrize("shape", [Circle(50.0, 0.0, 5.0), Polygon(((46.0, -6.0), (54.0, -4.0), (52.0, 7.0), (47.0, 5.0)))])
def test_steers_around_a_rock_on_the_way_to_the_goal_with_zero_collisions(shape):
    obs = Obstacles(rocks=(Rock(shape),))
    field, avoid, track, reached = _closed_loop(obs, (20.0, 0.3), (80.0, 0.0))
    assert reached
    assert field.collisions == 0
    assert any(p == "avoid" for *_, p in track)
    clearance = min(math.hypot(x - 50.0, y) for _, x, y, _ in track)
    assert clearance > 4.0  # passed with room (the rock's edge is ≤ 7.3 m from (50, 0))
    assert not any(contains(shape, x, y) for _, x, y, _ in track)


def test_idle_in_open_water():
    _, avoid, track, reached = _closed_loop(Obstacles(), (20.0, 0.0), (80.0, 0.0))
    assert reached and all(p == "idle" for *_, p in track) and avoid.stuck_events == 0


def test_stuck_detector_fires_in_kelp_and_the_vehicle_backs_out_and_goes_around():
    kelp = Kelp(Circle(50.0, 0.0, 6.0), speed_factor=0.3, trap_rate=0.5, trap_duration=60.0)
    field, avoid, track, reached = _closed_loop(Obstacles(kelp=(kelp,)), (20.0, 0.0), (80.0, 0.0), t_end=200.0)
    assert avoid.stuck_events >= 1
    assert any(p == "escape" for *_, p in track)
    assert reached  # around the remembered bed after backing out
    stuck_time = sum(DT for _, x, y, _ in track if contains(kelp.shape, x, y))
    assert stuck_time < 40.0  # escaped well before the 60 s entanglement would have ended


@pytest.mark.parametrize("current", [(-1.6, 0.0), (0.0, 1.8), (1.5, 1.5)])
def test_stuck_detector_silent_in_open_water_with_strong_current_drift_through_water(current):
    # Through water, heading east at 2 m/s against 1.6 m/s makes 0.4 m/s over ground: drift, not blockage.
    _, avoid, track, _ = _closed_loop(Obstacles(), (20.0, 0.0), (80.0, 0.0), t_end=60.0, current=current,
                                      through_water=True)
    assert avoid.stuck_events == 0 and all(p == "idle" for *_, p in track)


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


def test_scan_points_are_in_the_map_frame_and_skip_no_returns():
    scan = SonarScan(-math.pi / 2, math.pi / 2, (1.0, math.inf, 2.0), 30.0)
    pts = scan.points(10.0, 5.0, math.pi / 2)
    np.testing.assert_allclose(pts, [[11.0, 5.0], [8.0, 5.0]], atol=1e-12)


def test_activates_only_for_contacts_in_the_direction_of_travel():
    avoid = AvoidObstacle()
    avoid.notify_command(Command("find_plume", True, 0.0, 2.0))
    side = SonarScan(math.pi / 2, 0.1, (4.0,), 30.0)  # a contact 4 m to the left, heading east
    assert not avoid.step(Sensing(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0), side).active
    ahead = SonarScan(0.0, 0.1, (6.0,), 30.0)
    cmd = avoid.step(Sensing(0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0), ahead)
    assert cmd.active and cmd.behavior == "avoid_obstacle" and abs(wrap_angle(cmd.heading)) > 0.2
