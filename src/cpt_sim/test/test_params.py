"""Parameter validation: bad values raise ValueError naming the field."""

import math

import numpy as np
import pytest

from cpt_sim.core.params import AreaParams, FlowParams, PlumeParams, SensorParams, VehicleParams, WorldParams
from cpt_sim.core.world import World


@pytest.mark.parametrize("make,match", [
    (lambda: WorldParams(dt=-0.01), r"^dt: -0.01 is out of range; allowed 0.0001 .. 0.1 s$"),
    (lambda: WorldParams(dt=0.0), r"^dt: 0.0 is out of range"),
    (lambda: FlowParams(mean=(math.nan, 0.0)), r"^mean: \[nan, 0.0\] holds nan, not finite"),
    (lambda: FlowParams(mean=(1.0,)), r"^mean: \[1.0\] has 1 element; allowed a list of 2 finite numbers"),
    (lambda: AreaParams(x=(0.0, 0.0)), r"^x: \[0.0, 0.0\] is an empty area; allowed \[min, max\] with min < max"),
    (lambda: AreaParams(y=(10.0, -10.0)), r"^y: .*min < max"),
    (lambda: FlowParams(meander="huge"), r"^meander: 'huge' is not one of large, small, none$"),
    (lambda: FlowParams(K_x=-1.0), r"^K_x: -1.0 is out of range; allowed 0 .. 100 m\^2/s$"),
    (lambda: FlowParams(grid_spacing=0.0), r"^grid_spacing: 0.0 is out of range"),
    (lambda: FlowParams(grid_substeps=0), r"^grid_substeps: 0 is out of range; allowed 1 .. 1000$"),
    (lambda: FlowParams(grid_substeps=1.5), r"^grid_substeps: 1.5 is not an integer"),
    (lambda: PlumeParams(release_rate=-1.0), r"^release_rate: -1.0 is out of range"),
    (lambda: PlumeParams(concentration_form="x"), r"^concentration_form: 'x' is not one of normalised, original"),
    (lambda: PlumeParams(advection_period=0.0), r"^advection_period: 0.0 is out of range; allowed null or 0 \(exclusive\)"),
    (lambda: VehicleParams(speed_mode="air"), r"^speed_mode: 'air'"),
    (lambda: VehicleParams(max_turn_rate=0.0), r"^max_turn_rate: 0.0 is out of range"),
    (lambda: VehicleParams(max_accel=0.0), r"^max_accel: 0.0 is out of range; allowed > 0 m/s\^2 or inf$"),
    (lambda: VehicleParams(max_speed=-1.0), r"^max_speed: -1.0 is out of range"),
    (lambda: SensorParams(current_rate=0.0), r"^current_rate: 0.0 is out of range; allowed 0.1 .. 1000 Hz$"),
    (lambda: SensorParams(fluorometer_rate=-1.0), r"^fluorometer_rate: -1.0 is out of range"),
    (lambda: SensorParams(current_noise_std=-0.1), r"^current_noise_std: -0.1 is out of range"),
    (lambda: WorldParams(plume=PlumeParams(source=(200.0, 0.0))), r"^source: \[200.0, 0.0\] lies outside the area"),
    (lambda: WorldParams(spin_up_s=math.inf), r"^spin_up_s: inf is not finite"),
    (lambda: WorldParams(area=AreaParams(x=(0.0, 5000.0), y=(0.0, 5000.0)), flow=FlowParams(grid_spacing=1.0)),
     r"^grid_spacing: 1.0 gives a 5001 x 5001 flow grid over the area; allowed at most"),
    (lambda: WorldParams(area=(0.0, 1.0)), r"^area: tuple is not a AreaParams"),
    (lambda: World(WorldParams(flow=FlowParams(K_x=100.0, K_y=100.0, update_period=1.0)), np.random.default_rng(0)),
     r"unstable"),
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
