"""Parameter validation: bad values raise ValueError naming the field."""

import math

import numpy as np
import pytest

from cpt_sim.core.params import AreaParams, FlowParams, PlumeParams, SensorParams, VehicleParams, WorldParams
from cpt_sim.core.world import World


@pytest.mark.parametrize("make,match", [
    (lambda: WorldParams(dt=-0.01), r"dt must be > 0"),
    (lambda: WorldParams(dt=0.0), r"dt must be > 0"),
    (lambda: FlowParams(mean=(math.nan, 0.0)), r"flow.mean must be finite"),
    (lambda: FlowParams(mean=(1.0,)), r"flow.mean must be a pair"),
    (lambda: AreaParams(x=(0.0, 0.0)), r"area.x .*empty area"),
    (lambda: AreaParams(y=(10.0, -10.0)), r"area.y .*min < max"),
    (lambda: FlowParams(meander="huge"), r"flow.meander must be one of"),
    (lambda: FlowParams(K_x=-1.0), r"flow.K_x must be >= 0"),
    (lambda: PlumeParams(release_rate=-1.0), r"plume.release_rate"),
    (lambda: PlumeParams(concentration_form="x"), r"concentration_form"),
    (lambda: VehicleParams(speed_mode="air"), r"speed_mode"),
    (lambda: VehicleParams(max_turn_rate=0.0), r"max_turn_rate must be > 0"),
    (lambda: SensorParams(current_rate=0.0), r"sensors.current_rate must be > 0"),
    (lambda: SensorParams(current_noise_std=-0.1), r"current_noise_std"),
    (lambda: WorldParams(plume=PlumeParams(source=(200.0, 0.0))), r"outside the area"),
    (lambda: WorldParams(spin_up_s=math.inf), r"spin_up_s must be finite"),
    (lambda: World(WorldParams(flow=FlowParams(update_period=5.0)), np.random.default_rng(0)), r"unstable"),
    (lambda: World(WorldParams(), 42), r"numpy.random.Generator"),
])
def test_bad_parameters_raise_value_error_with_a_clear_message(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_defaults_are_the_papers_values():
    p = WorldParams()
    assert (p.area.x, p.area.y, p.dt, p.start) == ((0.0, 100.0), (-50.0, 50.0), 0.01, (80.0, -30.0))
    assert (p.plume.source, p.plume.release_rate, p.flow.mean) == ((20.0, 0.0), 10.0, (2.0, 0.0))
    assert (p.flow.noise_gain, p.flow.noise_damping, p.flow.noise_bandwidth) == (20.0, 0.1, 0.2)
    assert p.vehicle.speed_mode == "ground"


def test_lists_from_yaml_become_tuples():
    f = FlowParams(mean=[1, 2])
    assert f.mean == (1.0, 2.0) and isinstance(f.mean, tuple)
    assert hash(WorldParams(start=[80, -30])) == hash(WorldParams())


def test_advance_rejects_negative_duration_and_command_rejects_nan():
    w = World(WorldParams(spin_up_s=0.0), np.random.default_rng(0))
    with pytest.raises(ValueError, match="duration_s"):
        w.advance(-1.0)
    with pytest.raises(ValueError, match="finite"):
        w.set_command(math.nan, 1.0)
