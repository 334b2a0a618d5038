"""One source of bounds: a bad value is rejected alike by the scenario, the CLI and the core dataclass.

``BAD_VALUES`` is reused by the graph tests (``cpt launch``, nodes started with ``-p``): each row is
(scenario key, the value as typed after ``--set key=`` or ``-p name:=``, the ROS parameter name on
the node that takes it, or None when no node parameter does). The sim node takes the world as
``world.*``, the sonar as ``sonar.*``, the camera as ``camera.*``; the behavior nodes their own
fields (Maintain-/Reacquire-Plume and the map ``detection.*``, the map node ``map.*``); the
declare node the Declare-Source fields and ``declare.*``.
"""

import pytest

from cpt_bringup.cli.main import main
from cpt_mission import params as P
from cpt_mission.scenario import ScenarioError, load_scenario, parse_set
from cpt_ros.fields import FieldError, bad_value_message

BAD_VALUES: list[tuple[str, str, str | None]] = [
    # area, source, home, t_max
    ("area.x", "[0, 0]", "world.area.x"),
    ("area.y", "[-50, .inf]", "world.area.y"),
    ("source", "[.nan, 0]", "world.plume.source"),
    ("home", "[80]", "world.start"),
    ("t_max", "0", "t_max"),
    ("t_max", "-.inf", "t_max"),
    # flow
    ("flow.mean", "[1]", "world.flow.mean"),
    ("flow.mean", "[50, 0]", "world.flow.mean"),
    ("flow.K", ".nan", "world.flow.K_x"),
    ("flow.grid_spacing", "0", "world.flow.grid_spacing"),
    ("flow.update_period", "-0.1", "world.flow.update_period"),
    ("flow.meander", "huge", "world.flow.meander"),
    # plume
    ("plume.release_rate", "-1", "world.plume.release_rate"),
    ("plume.r0_sq", "0", "world.plume.r0_sq"),
    ("plume.q", ".inf", "world.plume.q"),
    ("plume.sigma", "abc", "world.plume.sigma"),
    ("plume.spin_up_s", "-1", "world.spin_up_s"),
    # vehicle
    ("vehicle.speed_mode", "air", "world.vehicle.speed_mode"),
    ("vehicle.max_speed", "-2", "world.vehicle.max_speed"),
    ("vehicle.max_turn_rate", "0", "world.vehicle.max_turn_rate"),
    # sensors, sonar
    ("sensors.fluorometer.rate", "-1", "world.sensors.fluorometer_rate"),
    ("sensors.fluorometer.rate", "0", "world.sensors.fluorometer_rate"),
    ("sensors.current.rate", ".inf", "world.sensors.current_rate"),
    ("sensors.current.noise_std", ".nan", "world.sensors.current_noise_std"),
    ("sensors.nav.noise_std", "-0.1", "world.sensors.nav_noise_std"),
    ("sensors.fluorometer.msg_type", "std_msgs/String", "fluorometer_type"),
    ("sensors.fluorometer.offset", ".nan", "fluorometer_offset"),
    ("sensors.fluorometer.gain", "0", "fluorometer_gain"),
    ("sensors.current.msg_type", "marine_acoustic_msgs/Dvl", "current_type"),
    ("sensors.nav.msg_type", "tf2_msgs/TFMessage", "nav_type"),
    ("sensors.max_age.odom", "0", "odom_max_age"),
    ("sensors.max_age.current", "-1", "current_max_age"),
    ("sensors.max_age.fluorometer", ".inf", "fluorometer_max_age"),
    ("sensors.sonar.angle_increment", "0", "sonar.angle_increment"),
    ("sensors.sonar.range_max", "-1", "sonar.range_max"),
    ("sensors.sonar.range_max", "0.2", "sonar.range_max"),  # below range_min 0.5: a cross-field check
    # behaviors
    ("behaviors.threshold", "-1", "detection.threshold"),
    ("behaviors.lambda_s", ".inf", "detection.lambda_s"),
    ("behaviors.find_plume.speed", "-2.5", "speed"),
    ("behaviors.find_plume.sweep_angle", "2", "sweep_angle"),
    ("behaviors.find_plume.flow_tau", "-1", "flow_tau"),
    ("behaviors.maintain_plume.beta", ".nan", "beta"),
    ("behaviors.maintain_plume.speed", "-1", "speed"),
    ("behaviors.reacquire_plume.n_segments", "0", "n_segments"),
    ("behaviors.reacquire_plume.n_segments", "2.5", "n_segments"),
    ("behaviors.reacquire_plume.leaf_angles", "[]", "leaf_angles"),
    ("behaviors.reacquire_plume.accept_radius", "0", "accept_radius"),
    ("behaviors.plume_map.enabled", "3", None),
    ("behaviors.plume_map.cell", "0", "map.cell"),
    ("behaviors.plume_map.cell", "0.01", "map.cell"),
    ("behaviors.plume_map.p_detect", "1.5", "map.p_detect"),
    ("behaviors.plume_map.p_false", "0.5", "map.p_false"),
    ("behaviors.plume_map.evidence_weight", "0", "map.evidence_weight"),
    ("behaviors.plume_map.speed", "-1", "speed"),
    ("behaviors.avoid_obstacle.heading_step", "0", "heading_step"),
    ("behaviors.avoid_obstacle.path_step", "0", "path_step"),
    ("behaviors.avoid_obstacle.speed", "-1", "speed"),
    ("behaviors.avoid_obstacle.max_contacts", "0", "max_contacts"),
    ("behaviors.avoid_obstacle.contact_cell", "0", "contact_cell"),
    ("behaviors.avoid_obstacle.escape_speed", "-2", "escape_speed"),
    ("behaviors.declare_source.speed", "-3", "speed"),
    ("behaviors.declare_source.declared_radius", "0", "declared_radius"),
    ("behaviors.geofence.enabled", "3", None),
    ("behaviors.geofence.margin", "-1", "margin"),
    ("behaviors.geofence.speed", "0", "speed"),
    ("behaviors.geofence.abort_after", "0", "abort_after"),
    # declare
    ("declare.method", "nope", "declare.method"),
    ("declare.eps_t", "0", "declare.eps_t"),
    ("declare.n_dec", "0", "declare.n_dec"),
    ("declare.refined_eps", "abc", "declare.refined_eps"),
    ("declare.refined_along_quantile", "1.5", "declare.refined_along_quantile"),
    ("declare.refined_max_outliers", "7", "declare.refined_max_outliers"),
    # mission, camera
    ("mission.control_period", "0", "control_period"),
    ("mission.control_period", "-0.1", "control_period"),
    ("mission.success_radius", "-1", "success_radius"),
    ("mission.home_radius", "0", "home_radius"),
    ("mission.command_timeout", "0", None),
    ("mission.visit_declared", "3", "visit_declared"),
    ("camera.trigger_radius", "-1", "camera.trigger_radius"),
    ("camera.turbidity", ".nan", "camera.turbidity"),
    ("camera.settle_s", "-1", "camera.settle_s"),
]

SECTIONS = {k.split(".")[0] for k, _, _ in BAD_VALUES}


def test_the_table_covers_every_section():
    assert len(BAD_VALUES) >= 20
    assert SECTIONS >= {"area", "source", "home", "t_max", "flow", "plume", "vehicle", "sensors", "behaviors",
                        "declare", "mission", "camera"}
    assert {k.split(".")[1] for k, _, _ in BAD_VALUES if k.startswith("behaviors.") and k.count(".") == 2} >= {
        "find_plume", "maintain_plume", "reacquire_plume", "plume_map", "avoid_obstacle", "declare_source", "geofence"}


def _scenario_error(key: str, text: str) -> str:
    with pytest.raises(ScenarioError) as e:
        load_scenario("paper", [f"{key}={text}"])
    return str(e.value)


@pytest.mark.parametrize("key, text, ros_name", BAD_VALUES)
def test_scenario_rejects_the_bad_value_in_one_line_naming_the_key(key, text, ros_name):
    msg = _scenario_error(key, text)
    assert "\n" not in msg
    assert msg.startswith(f"{key}: "), msg
    body = msg[len(key) + 2:]
    assert body and ("allowed" in body or "is not one of" in body or "lies outside" in body), msg
    fs = P.spec_of(key)
    if "is not below" not in body and "is not above" not in body and "empty area" not in body:
        # a single-value fault: the shared message function words it the same
        assert msg == bad_value_message(key, parse_set(f"{key}={text}")[1], fs)


@pytest.mark.parametrize("key, text, ros_name", BAD_VALUES)
def test_cpt_mission_exits_2_with_the_same_line_and_no_traceback(key, text, ros_name, capsys):
    msg = _scenario_error(key, text)
    assert main(["mission", "--set", f"{key}={text}"]) == 2
    out, err = capsys.readouterr()
    assert err == f"cpt mission: error: {msg}\n"
    assert "Traceback" not in err and out == ""


@pytest.mark.parametrize("key, text, ros_name", [row for row in BAD_VALUES if P.targets(row[0])])
def test_the_core_dataclass_rejects_it_with_the_same_body(key, text, ros_name):
    """The dataclass the value lands in raises ValueError "{field}: {body}" with the scenario's body."""
    body = _scenario_error(key, text)[len(key) + 2:]
    cls, name = P.targets(key)[0]
    value = parse_set(f"{key}={text}")[1]
    with pytest.raises(ValueError) as e:
        cls(**{name: value})
    assert isinstance(e.value, FieldError)
    assert str(e.value) == f"{e.value.name}: {body}"
    if ros_name is not None:  # the node parameter is the field (possibly under a prefix)
        assert ros_name.split(".")[-1] == e.value.name


def test_the_issue_examples_read_as_documented():
    assert _scenario_error("behaviors.avoid_obstacle.heading_step", "0") == (
        "behaviors.avoid_obstacle.heading_step: 0.0 is out of range; allowed 0.001 .. 3.1416 rad")
    assert _scenario_error("declare.method", "nope") == "declare.method: 'nope' is not one of siz_t, joe2005, refined"
    assert _scenario_error("sensors.fluorometer.rate", "-1") == (
        "sensors.fluorometer.rate: -1.0 is out of range; allowed 0.1 .. 1000 Hz")
    assert _scenario_error("flow.K", ".nan") == "flow.K: nan is not finite; allowed 0 .. 100 m^2/s"
    assert _scenario_error("behaviors.plume_map.cell", "0") == (
        "behaviors.plume_map.cell: 0.0 is out of range; allowed 0.1 .. 10000 m")


def test_a_bad_value_in_a_file_reads_as_with_set(tmp_path):
    f = tmp_path / "bad.yaml"
    f.write_text("behaviors:\n  avoid_obstacle: {heading_step: 0}\n")
    with pytest.raises(ScenarioError) as e:
        load_scenario(str(f))
    assert str(e.value) == _scenario_error("behaviors.avoid_obstacle.heading_step", "0")


@pytest.mark.parametrize("sets", [
    ["area.x=[0, 100000]", "area.y=[0, 100000]", "flow.grid_spacing=0.5"],  # 2e5 x 2e5 flow nodes
    ["area.x=[-50000, 50000]", "behaviors.plume_map.cell=0.1", "source=[0, 0]", "home=[1, 0]"],
])
def test_grids_that_would_not_fit_in_memory_are_rejected(sets):
    with pytest.raises(ScenarioError, match=r"(flow\.grid_spacing|behaviors\.plume_map\.cell): .* allowed at most"):
        load_scenario("paper", sets)
