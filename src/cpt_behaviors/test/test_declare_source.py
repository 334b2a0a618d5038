import math

import pytest

from cpt_behaviors.core.declare_source import DeclareSource, DeclareSourceParams


def _run(ds, vehicle_cls, start=(20.0, 0.0), t_end=100.0, dt=0.1):
    veh = vehicle_cls(*start, max_turn_rate=1.0)
    visited_declared = None
    for k in range(int(t_end / dt)):
        cmd = ds.step(veh.sense(k * dt, (2.0, 0.0)))
        assert cmd.active
        veh.apply(cmd, dt)
        if (
            ds.declared
            and math.hypot(veh.x - ds.declared[0], veh.y - ds.declared[1]) < 2.5
            and visited_declared is None
        ):
            visited_declared = k * dt
        if ds.mission_complete:
            return veh, k * dt, visited_declared
    return veh, None, visited_declared


def test_inactive_until_a_source_is_declared(vehicle_cls):
    ds = DeclareSource()
    veh = vehicle_cls(10.0, 0.0)
    for k in range(20):
        assert not ds.step(veh.sense(k * 0.1, (2.0, 0.0))).active
    assert ds.phase == "idle" and not ds.mission_complete


def test_goes_home_directly_after_declaration_by_default(vehicle_cls):
    ds = DeclareSource()
    ds.on_declared(40.0, 30.0)  # far from the straight line start → home
    veh, t_done, visited = _run(ds, vehicle_cls)
    assert t_done is not None and ds.phase == "complete"
    assert math.hypot(veh.x - 80.0, veh.y + 30.0) <= ds.params.home_radius
    assert visited is None
    assert t_done < 1.2 * math.hypot(60.0, 30.0) / ds.params.speed  # ~ straight line


def test_visits_declared_point_first_when_asked(vehicle_cls):
    ds = DeclareSource(DeclareSourceParams(visit_declared=True))
    ds.on_declared(40.0, 30.0)
    assert ds.phase == "to_declared"
    veh, t_done, visited = _run(ds, vehicle_cls)
    assert visited is not None and t_done is not None and visited < t_done
    assert math.hypot(veh.x - 80.0, veh.y + 30.0) <= ds.params.home_radius


def test_holds_position_at_home_once_complete(vehicle_cls):
    ds = DeclareSource(DeclareSourceParams(home_x=0.0, home_y=0.0))
    ds.on_declared(1.0, 1.0)
    veh = vehicle_cls(0.5, 0.0, yaw=0.7)
    cmd = ds.step(veh.sense(0.0, (2.0, 0.0)))
    assert ds.mission_complete and cmd.active and cmd.speed == 0.0 and cmd.heading == pytest.approx(0.7)


def test_later_declarations_are_ignored_and_nan_rejected():
    ds = DeclareSource()
    with pytest.raises(ValueError):
        ds.on_declared(math.nan, 0.0)
    ds.on_declared(1.0, 2.0)
    ds.on_declared(5.0, 5.0)
    assert ds.declared == (1.0, 2.0)
    ds.reset()
    assert ds.declared is None and ds.phase == "idle"


def test_visit_reaches_a_point_closer_than_the_turn_radius():
    """A vehicle with a 1 rad/s yaw-rate limit at 3 m/s turns on a 3 m radius; the layer slows down
    near the declared point so it still arrives within the 1 m radius instead of orbiting it."""
    import math

    from cpt_behaviors.core.declare_source import DeclareSource, DeclareSourceParams
    from cpt_behaviors.core.types import Sensing

    layer = DeclareSource(DeclareSourceParams(visit_declared=True, declared_radius=1.0, speed=3.0, dwell_s=1.0))
    layer.on_declared(0.0, 0.0)
    x, y, yaw, t, dt = 1.5, 0.0, math.pi / 2, 0.0, 0.1  # beside the point, heading past it
    phases = set()
    for _ in range(600):
        cmd = layer.step(Sensing(t, x, y, yaw, 0.0, 0.0, 0.0))
        phases.add(layer.phase)
        err = (cmd.heading - yaw + math.pi) % (2 * math.pi) - math.pi
        yaw += max(-1.0 * dt, min(1.0 * dt, err))
        x += cmd.speed * math.cos(yaw) * dt
        y += cmd.speed * math.sin(yaw) * dt
        t += dt
        if layer.phase == "to_home":
            break
    assert "at_declared" in phases and layer.phase == "to_home"
