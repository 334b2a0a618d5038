"""The ROS 2 toolchain works here: cpt_interfaces, serialisation, Fast DDS between processes, --ros-args."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
from rclpy import create_node
from rclpy.serialization import deserialize_message, serialize_message

sys.path.insert(0, str(Path(__file__).parent))
from ros_publisher_child import sample_messages  # noqa: E402

from cpt_bringup import procs  # noqa: E402
from cpt_bringup.cli.main import main as cpt_main  # noqa: E402
from cpt_ros.waits import wait_until  # noqa: E402


@pytest.mark.parametrize("msg", sample_messages(), ids=lambda m: type(m).__name__)
def test_every_cpt_message_round_trips_through_rclpy_serialization(msg):
    data = serialize_message(msg)
    back = deserialize_message(data, type(msg))
    assert back == msg
    assert back is not msg


def _spin_until(node, context, cond, what: str, procs=()):
    """Spin ``node`` until ``cond()`` (``cpt_ros.waits.wait_until``: a deadline, failing with ``what``)."""
    from rclpy.executors import SingleThreadedExecutor

    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        return wait_until(cond, what, lambda: executor.spin_once(timeout_sec=0.05), procs=procs)
    finally:
        executor.remove_node(node)


def test_each_message_type_crosses_processes_through_fast_dds(ros_context, spawn):
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    child = spawn([sys.executable, str(Path(__file__).parent / "ros_publisher_child.py")])
    node = create_node("cpt_test_subscriber", context=ros_context)
    expected = {type(m).__name__: m for m in sample_messages()}
    got: dict[str, object] = {}
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    for name, msg in expected.items():
        node.create_subscription(type(msg), f"/cpt_test/{name}", lambda m, n=name: got.setdefault(n, m), qos)
    try:
        _spin_until(node, ros_context, lambda: len(got) == len(expected), "every message type", procs=[child])
    finally:
        node.destroy_node()
    assert child.poll() is None, child.stderr.read() if child.stderr else ""
    assert set(got) == set(expected)
    for name, msg in expected.items():
        assert got[name] == msg, name


def test_console_script_node_accepts_ros_args_remaps_and_params(ros_context, spawn):
    """cpt_relay_node under `--ros-args -r ... -p ...` behaves exactly as `ros2 run` would make it."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from cpt_interfaces.msg import Lcdp
    from cpt_ros.matched import ReadyLog, expect_argv

    # the relay's own names, resolved by it through the remaps: its report says its reader matched
    spawn([procs.executable("cpt_relay_node"), "--ros-args", "-r", "__node:=renamed_relay",
           "-r", "in:=/remapped/a", "-r", "out:=/remapped/b",
           "-p", "message_type:=cpt_interfaces/msg/Lcdp", "-p", "depth:=1", *expect_argv({"in": (1, 0)})])
    node = create_node("cpt_test_probe", context=ros_context)
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    pub = node.create_publisher(Lcdp, "/remapped/a", qos)
    got = []
    relay = node.create_subscription(Lcdp, "/remapped/b", got.append, qos)
    ready = ReadyLog.subscribe(node)
    _spin_until(node, ros_context, lambda: "renamed_relay" in node.get_node_names()
                and pub.get_subscription_count() > 0 and relay.get_publisher_count() > 0
                and ready.ready("renamed_relay"), "the renamed relay matched")
    msg = Lcdp()
    msg.point.x = 7.5
    pub.publish(msg)
    _spin_until(node, ros_context, lambda: bool(got), "the relayed message")
    topics = dict(node.get_topic_names_and_types())
    node.destroy_node()
    assert got and got[0].point.x == 7.5
    # the -p message_type took effect: the relay's output topic carries Lcdp
    assert topics["/remapped/b"] == ["cpt_interfaces/msg/Lcdp"]


def test_relay_rejects_unknown_message_type_with_one_line(spawn):
    p = spawn([procs.executable("cpt_relay_node"), "--ros-args", "-p", "message_type:=nope_msgs/msg/X"])
    _, err = p.communicate(timeout=30)
    assert p.returncode != 0
    assert "nope_msgs" in err and "Traceback" not in err


def test_cpt_version_and_help(capsys):
    with pytest.raises(SystemExit) as e:
        cpt_main(["--version"])
    assert e.value.code == 0
    assert capsys.readouterr().out.startswith("cpt ")
    assert cpt_main([]) == 0
    assert "doctor" in capsys.readouterr().out


def test_cpt_doctor_reports_a_real_exchange(ros_domain, capsys):
    assert cpt_main(["doctor", "--json"]) == 0

    report = json.loads(capsys.readouterr().out)
    assert report["ok"] is True
    assert report["exchange"]["received"] == report["exchange"]["sent"] == 5
    assert report["exchange"]["probes"] >= 1 and report["exchange"]["matched_s"] >= report["exchange"]["discovery_s"]


def test_cpt_doctor_names_what_failed_in_one_line(monkeypatch, capsys):
    from cpt_bringup.cli import doctor

    monkeypatch.setattr(doctor, "relay_exchange", lambda count, timeout: {
        "sent": count, "received": 3, "in_order": False, "discovery_s": 0.1, "matched_s": 0.2, "probes": 1,
        "relay_pid": 0})
    assert cpt_main(["doctor", "--json"]) == 1
    out = capsys.readouterr()
    assert json.loads(out.out)["ok"] is False
    assert out.err.strip().splitlines() == ["cpt doctor: error: 3 of 5 messages came back from the relay"]


def test_cpt_doctor_blames_serialisation_alone_when_the_exchange_was_fine(monkeypatch, capsys):
    from cpt_bringup.cli import doctor

    monkeypatch.setattr(doctor, "serialisation_roundtrip", lambda: {"Odometry": True, "GuidanceCommand": False})
    monkeypatch.setattr(doctor, "relay_exchange", lambda count, timeout: {
        "sent": count, "received": count, "in_order": True, "discovery_s": 0.1, "matched_s": 0.2, "probes": 1,
        "relay_pid": 0})
    assert cpt_main(["doctor", "--json"]) == 1
    assert capsys.readouterr().err.strip().splitlines() == [
        "cpt doctor: error: serialisation failed for GuidanceCommand"]
