"""Bag benchmark: read + deserialise a synthetic mission bag (``bag_read_msgs_per_s``).

``record_overhead`` needs a running graph, so it is measured by whoever runs one: pass a function
that runs the same mission without and with recording to ``measure_record_overhead``.
"""

from __future__ import annotations

import math
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

KEYS = ["bag_read_msgs_per_s"]


def write_synthetic_bag(path: str | Path, n: int = 50_000) -> int:
    """A 10 Hz mission mix (odometry, current, fluorometer, guidance, behavior commands, some LCDPs,
    diagnostics, /clock) of ``n`` messages; returns the count written."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from geometry_msgs.msg import TwistStamped
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock

    from cpt_bag import BagWriter
    from cpt_bag import qos as bag_qos
    from cpt_bag.msgtypes import type_name
    from cpt_interfaces.msg import Concentration, GuidanceCommand, Lcdp

    topics = {"/clock": Clock, "/nav/odom": Odometry, "/sensors/current": TwistStamped,
              "/sensors/fluorometer": Concentration, "/cpt/guidance": GuidanceCommand,
              "/cpt/cmd/maintain_plume": GuidanceCommand, "/cpt/cmd/find_plume": GuidanceCommand,
              "/diagnostics": DiagnosticArray, "/cpt/lcdp": Lcdp}
    written = 0
    with BagWriter(path) as w:
        for t, cls in topics.items():
            w.add_topic(t, type_name(cls), [bag_qos.profile()])
        k = 0
        while written < n:
            t = 0.1 * k
            ns = int(round(t * 1e9))
            sec, nsec = divmod(ns, 1_000_000_000)
            clock = Clock()
            clock.clock.sec, clock.clock.nanosec = sec, nsec
            odom = Odometry()
            odom.header.stamp.sec, odom.header.stamp.nanosec = sec, nsec
            odom.pose.pose.position.x, odom.pose.pose.position.y = 80 - 0.2 * t, 10 * math.sin(0.05 * t)
            cur = TwistStamped()
            cur.header.stamp.sec, cur.header.stamp.nanosec = sec, nsec
            cur.twist.linear.x = 2.0
            conc = Concentration(concentration=float(k % 7))
            conc.header.stamp.sec, conc.header.stamp.nanosec = sec, nsec
            g = GuidanceCommand(behavior="maintain_plume", active=True, heading=3.1, speed=2.0)
            g.header.stamp.sec, g.header.stamp.nanosec = sec, nsec
            batch = [("/clock", clock), ("/nav/odom", odom), ("/sensors/current", cur),
                     ("/sensors/fluorometer", conc), ("/cpt/guidance", g), ("/cpt/cmd/maintain_plume", g),
                     ("/cpt/cmd/find_plume", GuidanceCommand(behavior="find_plume"))]
            if k % 10 == 0:
                batch.append(("/diagnostics", DiagnosticArray(status=[DiagnosticStatus(name="sim", message="ok")])))
            if k % 100 == 0:
                batch.append(("/cpt/lcdp", Lcdp()))
            for topic, msg in batch:
                if written < n:
                    w.write(topic, serialize_message(msg), ns)
                    written += 1
            k += 1
    return written


def read_all(path: str | Path) -> int:
    """Open, index and deserialise every message; returns the count."""
    from cpt_bag import BagReader

    return sum(1 for _ in BagReader(path).deserialized())


def run(quick: bool = False) -> dict:
    n = 50_000
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.mcap"
        t0 = time.perf_counter()
        written = write_synthetic_bag(path, n)
        t_write = time.perf_counter() - t0
        best = math.inf
        for _ in range(1 if quick else 3):
            t0 = time.perf_counter()
            count = read_all(path)
            best = min(best, time.perf_counter() - t0)
        size = path.stat().st_size
    assert count == written
    return {"bag_read_msgs_per_s": count / best, "bag_messages": count, "bag_read_s": best,
            "bag_write_msgs_per_s": written / t_write, "bag_size_bytes": size}


def measure_record_overhead(run_graph: Callable[[bool], float], repeats: int = 1) -> float:
    """``record_overhead``: relative slow-down of a graph mission when it is recorded.

    ``run_graph(record)`` runs the same mission (same scenario and seed) and returns its wall time in
    seconds, recording all topics when ``record`` is True. Returns (t_record − t_plain) / t_plain,
    each the best of ``repeats`` runs (e.g. 0.05 = 5 % slower).
    """
    plain = min(run_graph(False) for _ in range(repeats))
    recorded = min(run_graph(True) for _ in range(repeats))
    return (recorded - plain) / plain
