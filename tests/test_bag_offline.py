"""cpt declare-offline: the declarator core rerun on a recorded mission, from LCDPs or raw sensors."""

from __future__ import annotations

import json
import math

import pytest
import yaml

from cpt_bag import BagWriter
from cpt_bag.offline import declare_offline
from cpt_bag.writer import SCENARIO_METADATA
from cpt_bringup.cli.main import main as cpt_main


def _lcdp_points() -> list[tuple[float, float, float]]:
    """(T_last, x, y): four far-apart LCDPs, then a cluster near (22, 0) that tightens with time."""
    pts = [(10.0 * k, 70.0 - 10.0 * k, 5.0 * (-1) ** k) for k in range(4)]
    for k in range(12):
        r = 4.0 * 0.8 ** k
        pts.append((40.0 + 10.0 * k, 22.0 + r * math.cos(2.1 * k), r * math.sin(1.7 * k)))
    return pts


def _expected(eps_t: float, n_dec: int = 6):
    from cpt_behaviors.core.types import Lcdp
    from cpt_declare.core.methods import DeclareParams, make_declarator

    d = make_declarator("siz_t", DeclareParams(eps_t=eps_t, n_dec=n_dec))
    for t, x, y in _lcdp_points():
        if (res := d.add_lcdp(Lcdp(t, x, y), t + 0.5)) is not None:
            return res
    return None


def write_mission(path, eps_t_recorded: float = 6.0, scenario_sets: list[str] | None = None):
    from geometry_msgs.msg import PointStamped

    from cpt_interfaces.msg import Lcdp
    from cpt_mission.scenario import load_scenario

    dec = _expected(eps_t_recorded)
    with BagWriter(path) as w:
        if scenario_sets is not None:
            w.add_metadata(SCENARIO_METADATA, {"yaml": yaml.safe_dump(load_scenario(None, scenario_sets))})
        for t, x, y in _lcdp_points():
            m = Lcdp()
            m.header.frame_id = "map"
            m.header.stamp.sec, m.header.stamp.nanosec = int(t), int(round((t % 1) * 1e9))
            m.point.x, m.point.y = x, y
            m.emitted.sec, m.emitted.nanosec = divmod(int(round((t + 0.5) * 1e9)), 10**9)
            m.flow.x, m.flow.y = 2.0, 0.1
            w.write_message("/cpt/lcdp", m, int((t + 0.5) * 1e9) + 3_000_000)
            if dec is not None and abs(t + 0.5 - dec.t) < 1e-9:
                p = PointStamped()
                p.header.frame_id = "map"
                p.point.x, p.point.y = dec.x, dec.y
                w.write_message("/cpt/declared_source", p, int((t + 0.5) * 1e9) + 1)
    return dec


def test_unchanged_parameters_reproduce_the_recorded_declaration_exactly(tmp_path, capsys):
    dec = write_mission(tmp_path / "m.mcap")
    assert dec is not None
    assert cpt_main(["declare-offline", str(tmp_path / "m.mcap"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["declared"] == [dec.x, dec.y] and out["matches_recorded"] is True
    assert out["method"] == "siz_t" and out["lcdp_total"] == len(_lcdp_points())
    upto = 1 + next(i for i, (t, _, _) in enumerate(_lcdp_points()) if abs(t + 0.5 - dec.t) < 1e-9)
    assert out["lcdp_count"] == out["lcdps_used"] == upto < out["lcdp_total"]  # up to the declaration, as missions
    assert out["t_declare_stamp_s"] == dec.t and out["scenario"] == "paper"  # the emitted tick, not log_time
    # no /nav/odom in this bag: the mission starts at its first message
    assert out["t_declare_s"] == pytest.approx(dec.t - out["t_start_s"]) and out["t_start_s"] > 0


def test_up_flow_methods_use_the_flow_carried_by_each_lcdp(tmp_path):
    write_mission(tmp_path / "m.mcap")
    r = declare_offline(tmp_path / "m.mcap", ["declare.method=joe2005"])
    assert r.method == "joe2005" and r.declared is not None  # joe2005 refuses LCDPs without a flow


def test_changed_eps_t_changes_the_declaration(tmp_path, capsys):
    dec = write_mission(tmp_path / "m.mcap")
    assert cpt_main(["declare-offline", str(tmp_path / "m.mcap"), "--set", "declare.eps_t=2.0", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["eps_t"] == 2.0 and out["matches_recorded"] is False
    assert out["declared"] != [dec.x, dec.y] and out["lcdps_used"] > dec.n_used
    assert cpt_main(["declare-offline", str(tmp_path / "m.mcap"), "--set", "declare.n_dec=3"]) == 0
    assert "DIFFERENT" in capsys.readouterr().out


def test_scenario_stored_in_the_bag_sets_the_parameters(tmp_path):
    dec = write_mission(tmp_path / "m.mcap", eps_t_recorded=3.0, scenario_sets=["declare.eps_t=3.0"])
    r = declare_offline(tmp_path / "m.mcap")
    assert r.eps_t == 3.0 and r.matches_recorded is True and r.declared == [dec.x, dec.y]


def test_bad_parameters_and_missing_topics_are_one_line_errors(tmp_path, capsys):
    write_mission(tmp_path / "m.mcap")
    for args in (["--set", "declare.eps_t=-1"], ["--set", "declare.epst=3"], ["--from-sensors"]):
        assert cpt_main(["declare-offline", str(tmp_path / "m.mcap"), *args]) == 2
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


def write_sensor_track(path, threshold_inside: float = 1e3):
    """A vehicle zig-zagging across a plume band |y| < 2 (flow +x, 2 m/s), 10 Hz sensors."""
    from geometry_msgs.msg import TwistStamped
    from nav_msgs.msg import Odometry

    from cpt_interfaces.msg import Concentration

    with BagWriter(path) as w:
        x, y, heading = 80.0, -12.0, math.pi / 2
        for k in range(1200):  # 120 s
            t = 0.1 * k
            if abs(y) > 12.0 and math.sin(heading) * y > 0:
                heading = -heading  # turn back across the plume
            x -= 0.1 * 0.4
            y += 0.1 * 2.0 * math.sin(heading)
            stamp = (int(t), int(round((t - int(t)) * 1e9)))
            o = Odometry()
            o.header.stamp.sec, o.header.stamp.nanosec = stamp
            o.pose.pose.position.x, o.pose.pose.position.y = x, y
            o.pose.pose.orientation.z, o.pose.pose.orientation.w = math.sin(heading / 2), math.cos(heading / 2)
            c = TwistStamped()
            c.header.stamp.sec, c.header.stamp.nanosec = stamp
            c.twist.linear.x = 2.0
            f = Concentration(concentration=threshold_inside if abs(y) < 2.0 else 0.0)
            f.header.stamp.sec, f.header.stamp.nanosec = stamp
            ns = int(round(t * 1e9))
            w.write_message("/nav/odom", o, ns)
            w.write_message("/sensors/current", c, ns)
            w.write_message("/sensors/fluorometer", f, ns)


def test_from_sensors_rederives_lcdps_from_a_track_through_a_plume(tmp_path, capsys):
    write_sensor_track(tmp_path / "s.mcap")
    assert cpt_main(["declare-offline", str(tmp_path / "s.mcap"), "--from-sensors", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["lcdps_from"] == "sensors" and out["lcdp_total"] >= 5  # one per crossing
    assert out["recorded_declared"] is None and out["matches_recorded"] is None
    r = declare_offline(tmp_path / "s.mcap", ["behaviors.threshold=5000.0"], from_sensors=True)
    assert r.lcdp_count == 0 and r.declared is None  # nothing above a higher threshold


def test_bag_with_an_older_lcdp_definition_is_decoded_with_its_own_schema(tmp_path, capsys):
    """A bag recorded before Lcdp gained ``first_detection``: declare-offline reads it (with a note),
    replay refuses it with one line instead of publishing bytes subscribers cannot decode."""
    from rclpy.serialization import serialize_message

    from cpt_bag import schema
    from cpt_interfaces.msg import Lcdp

    new = tmp_path / "new.mcap"
    dec = write_mission(new)
    old_def = "\n".join(line for line in schema.definition("cpt_interfaces/msg/Lcdp").split("\n")
                        if "first_detection" not in line)
    old = tmp_path / "old.mcap"
    with BagWriter(old) as w:
        w.add_topic("/cpt/lcdp", "cpt_interfaces/msg/Lcdp", type_hash="RIHS01_" + "0" * 64, definition=old_def)
        for t, x, y in _lcdp_points():
            m = Lcdp()
            m.header.stamp.sec, m.header.stamp.nanosec = int(t), int(round((t % 1) * 1e9))
            m.point.x, m.point.y = x, y
            m.emitted.sec, m.emitted.nanosec = divmod(int(round((t + 0.5) * 1e9)), 10**9)
            m.flow.x, m.flow.y = 2.0, 0.1
            w.write("/cpt/lcdp", serialize_message(m)[:-8], int((t + 0.5) * 1e9))  # without the new Time
    r = declare_offline(str(old), [])
    assert r.declared == [dec.x, dec.y] and r.lcdp_total == len(_lcdp_points())
    assert any("another definition" in n for n in r.notes)
    assert declare_offline(str(new), []).notes == []
    assert cpt_main(["replay", str(old), "--rate", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "another definition of cpt_interfaces/msg/Lcdp" in err[0]


def test_the_shipped_bag_declares_the_recorded_point_with_the_mission_json_meanings(capsys):
    """bags/paper_seed1.mcap (cpt launch --seed 1 --record): the recorded point again, t_declare_s from the
    mission start and lcdp_count up to the declaration — the numbers `cpt mission --seed 1 --json` gives."""
    from pathlib import Path

    bag = Path(__file__).resolve().parents[1] / "bags" / "paper_seed1.mcap"
    assert cpt_main(["declare-offline", str(bag), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["matches_recorded"] is True and out["declared"] == out["recorded_declared"]
    assert cpt_main(["mission", "--seed", "1", "--json"]) == 0
    mission = json.loads(capsys.readouterr().out)
    assert out["declared"] == pytest.approx(mission["declared"], abs=1e-9)
    assert out["t_declare_s"] == pytest.approx(mission["t_declare_s"], abs=1e-6)
    assert out["lcdp_count"] == mission["lcdp_count"] and out["lcdp_total"] >= out["lcdp_count"]
