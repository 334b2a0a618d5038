"""`cpt doctor`: prove the ROS 2 toolchain works here (messages, serialisation, Fast DDS between processes)."""

from __future__ import annotations

import json
import sys
import time

from cpt_bringup.cli._common import SECONDS, number
from cpt_mission.errors import CptError

COMMAND = "doctor"
HELP = "check the ROS 2 toolchain: cpt_interfaces, serialisation, a two-process exchange"
DESCRIPTION = (
    "Round-trips every cpt_interfaces message through rclpy.serialization, then publishes "
    "GuidanceCommand messages to a cpt_relay_node started as a separate process and checks "
    "they come back over Fast DDS. Prints what it did; exit 1 if anything failed."
)

CPT_MESSAGES = ("Concentration", "GuidanceCommand", "Lcdp", "SourceIdentificationZone", "SourceVerification")


def add_arguments(p):
    p.add_argument("--count", type=number(1, 10_000, integer=True), default=5, help="messages to exchange through the relay (default 5)")
    p.add_argument("--timeout", type=SECONDS, default=20.0, help="seconds to wait for the relay (default 20)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")


def serialisation_roundtrip() -> dict[str, bool]:
    from rclpy.serialization import deserialize_message, serialize_message

    import cpt_interfaces.msg as m

    results = {}
    for name in CPT_MESSAGES:
        cls = getattr(m, name)
        msg = cls()
        msg.header.frame_id = "map"
        msg.header.stamp.sec = 12
        results[name] = deserialize_message(serialize_message(msg), cls) == msg
    return results


def relay_exchange(count: int, timeout: float) -> dict:
    import subprocess

    from cpt_bringup import procs

    args = [procs.executable("cpt_relay_node"), "--ros-args", "-r", "__node:=cpt_doctor_relay",
            "-r", "in:=/cpt_doctor/out", "-r", "out:=/cpt_doctor/back",
            "-p", "message_type:=cpt_interfaces/msg/GuidanceCommand"]
    child = subprocess.Popen(args, env=procs.ros_env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    from cpt_ros.node import ros_session

    try:
        with ros_session() as nodes:
            return _exchange(nodes, child, count, timeout)
    finally:
        procs.stop(child)


def _check_alive(child) -> None:
    """A relay that died is said at once, with its last words, not after the full timeout."""
    if child.poll() is not None:
        raise CptError(f"cpt_relay_node exited with {child.returncode}: {child.stderr.read().strip()[-300:]}", 1)


PROBE = "doctor_probe"
PROBE_PERIOD_S = 0.25


def _exchange(nodes: list, child, count: int, timeout: float) -> dict:
    """Messages to the relay and back; the node goes in ``nodes`` for the session to destroy.

    Discovery seen from this side does not mean the relay's reader has matched this writer yet (a
    volatile reliable reader drops what came before its match), so a probe is re-sent until one
    comes back: then both hops are matched and the ``count`` messages must all return, in order."""
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from cpt_interfaces.msg import GuidanceCommand
    from cpt_ros.node import stop_signals_noted

    node = rclpy.create_node("cpt_doctor")
    nodes.append(node)
    got: list[GuidanceCommand] = []
    probes: list[GuidanceCommand] = []
    qos = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
    pub = node.create_publisher(GuidanceCommand, "/cpt_doctor/out", qos)
    node.create_subscription(GuidanceCommand, "/cpt_doctor/back",
                             lambda m: (probes if m.behavior == PROBE else got).append(m), qos)
    def _spin(node) -> None:  # a Ctrl-C is raised after the spin, never inside a message's conversion
        with stop_signals_noted():
            rclpy.spin_once(node, timeout_sec=0.05)

    t0 = time.monotonic()
    while pub.get_subscription_count() == 0 or node.count_publishers("/cpt_doctor/back") == 0:
        _check_alive(child)
        if time.monotonic() - t0 > timeout:
            raise CptError(f"cpt_relay_node not discovered within {timeout:.0f} s (DDS discovery)", 1)
        _spin(node)
    t_discover = time.monotonic() - t0
    sent_probes, t_probe = 0, 0.0
    while not probes:
        _check_alive(child)
        if time.monotonic() - t0 - t_discover > timeout:
            raise CptError(f"cpt_relay_node was discovered but none of {sent_probes} probes came back "
                           f"within {timeout:.0f} s (DDS matching)", 1)
        if time.monotonic() >= t_probe:
            pub.publish(GuidanceCommand(behavior=PROBE))
            sent_probes, t_probe = sent_probes + 1, time.monotonic() + PROBE_PERIOD_S
        _spin(node)
    t_matched = time.monotonic() - t0
    for i in range(count):
        pub.publish(GuidanceCommand(behavior="doctor", active=True, heading=0.1 * i, speed=1.0))
    t1 = time.monotonic()
    while len(got) < count and time.monotonic() - t1 < timeout:
        _spin(node)
    ok = [abs(g.heading - 0.1 * i) < 1e-12 for i, g in enumerate(got)]
    return {"sent": count, "received": len(got), "in_order": all(ok) and len(ok) == count,
            "discovery_s": round(t_discover, 3), "matched_s": round(t_matched, 3), "probes": sent_probes,
            "relay_pid": child.pid}


def run(args) -> int:
    import rclpy

    ser = serialisation_roundtrip()
    ex = relay_exchange(args.count, args.timeout)
    ok = all(ser.values()) and ex["in_order"]
    report = {"ok": ok, "rclpy": getattr(rclpy, "__version__", "jazzy"), "serialisation": ser, "exchange": ex}
    if args.json:
        print(json.dumps(report))
    else:
        print("cpt doctor")
        for name, good in ser.items():
            print(f"  serialise/deserialise cpt_interfaces/msg/{name}: {'ok' if good else 'FAILED'}")
        print(f"  two-process exchange via cpt_relay_node (pid {ex['relay_pid']}): sent {ex['sent']}, "
              f"received {ex['received']} in order={ex['in_order']}, discovery {ex['discovery_s']} s, "
              f"both hops matched at {ex['matched_s']} s after {ex['probes']} probe(s)")
        print("  result:", "ok" if ok else "FAILED")
    if not ok:
        bad = [n for n, good in ser.items() if not good]
        what = [f"serialisation failed for {', '.join(bad)}"] if bad else []
        if ex["received"] != ex["sent"]:
            what.append(f"{ex['received']} of {ex['sent']} messages came back from the relay")
        elif not ex["in_order"]:
            what.append(f"the {ex['sent']} messages came back from the relay out of order")
        print("cpt doctor: error: " + "; ".join(what), file=sys.stderr)
    return 0 if ok else 1
