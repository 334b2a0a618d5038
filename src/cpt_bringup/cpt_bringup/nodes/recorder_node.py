"""cpt_recorder_node: record topics to a rosbag2-compatible MCAP bag (like `ros2 bag record`).

A thin rclpy wrapper over ``cpt_bag``: parameters, a discovery timer, a chunk-flush timer,
and a clean close (summary + Statistics) on SIGINT/SIGTERM. A ``kill -9`` loses at most the open
chunk, ≤ ``chunk_interval`` s of log time.
"""

from __future__ import annotations

import signal
import sys

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

from cpt_bag.recorder import DEPTH, Recorder
from cpt_bag.writer import SCENARIO_METADATA, BagWriter
from cpt_ros.matched import attach
from cpt_ros.node import end_command, ros_session


class RecorderNode(Node):
    def __init__(self, **kwargs):
        super().__init__("cpt_recorder", **kwargs)

        def param(name, default, description):
            return self.declare_parameter(name, default, ParameterDescriptor(description=description)).value

        path = param("bag", "cpt.mcap", "Output bag file (.mcap).")
        topics = param("topics", [""], "Topics to record; empty: every topic discovered.")
        exclude = param("exclude", [""], "Topics never recorded.")
        discovery_period = param("discovery_period", 0.5, "s between graph discoveries of new topics.")
        chunk_interval = param("chunk_interval", 1.0,
                               "s of log (and wall) time after which the open chunk is closed: the crash-loss bound.")
        chunk_size = param("chunk_size", 1 << 20, "Bytes of uncompressed records after which a chunk is closed.")
        compression = param("compression", "zstd", "Chunk compression: zstd | lz4 | none.")
        depth = param("depth", DEPTH, "Subscription history depth (messages): how far the recorder, at a low CPU "
                      "priority, may lag a stream without losing a message (the simulator keeps as many).")
        scenario_yaml = param("scenario_yaml", "", "Scenario YAML stored as MCAP metadata 'cpt_scenario'.")
        scenario_file = param("scenario_file", "", "Scenario name or file stored as 'cpt_scenario' (if no scenario_yaml).")
        if scenario_file and not scenario_yaml:
            import yaml

            from cpt_mission.scenario import ScenarioError, load_scenario

            try:
                scenario_yaml = yaml.safe_dump(load_scenario(scenario_file), sort_keys=False)
            except ScenarioError as exc:
                raise SystemExit(f"cpt_recorder_node: error: {exc}") from None

        topics = [t for t in topics if t] or None
        self.writer = BagWriter(path, chunk_size=int(chunk_size), chunk_interval=float(chunk_interval),
                                compression=compression)
        if scenario_yaml:
            self.writer.add_metadata(SCENARIO_METADATA, {"yaml": scenario_yaml})
        self.recorder = Recorder(self, self.writer, topics, [t for t in exclude if t], int(depth))
        self.recorder.discover()
        # wall-clock timers: with use_sim_time the ROS clock stands still until /clock runs, and
        # the recorder must already be subscribed before a simulated mission starts
        wall = rclpy.clock.Clock(clock_type=rclpy.clock.ClockType.STEADY_TIME)
        self.create_timer(float(discovery_period), self.recorder.discover, clock=wall)
        self.create_timer(max(0.05, float(chunk_interval) / 4), self.writer.flush_if_due, clock=wall)
        self.get_logger().info(f"recording to {path} ({'all topics' if topics is None else ', '.join(topics)})")
        # under cpt launch: subscribed to, and matched with, every writer of the graph before it starts
        self.ready_report = attach(self, require_readers=True)

    def close(self) -> None:
        self.recorder.close()
        self.get_logger().info(f"closed {self.writer.path}: {self.writer.message_count} messages")


def spin_until_signal(node: Node, duration: float | None = None, on_spin=None) -> None:
    """Spin until SIGINT/SIGTERM (or ``duration`` s of wall time), leaving the node to close cleanly.

    The signal is only noted (``cpt_ros.node.STOP``, as in every node process) and the loop ends at
    its next check, at most one 0.1 s spin later: an exception raised from the handler would stop a
    callback half-way through writing a record to the bag.
    ``on_spin(elapsed_s)`` is called after every spin (a progress report)."""
    import threading
    import time

    from rclpy.executors import SingleThreadedExecutor

    from cpt_ros.node import STOP, STOP_SIGNALS, stop_signals_noted

    main = threading.current_thread() is threading.main_thread()
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    t0 = time.monotonic()
    t_end = None if duration is None else t0 + duration
    try:
        with stop_signals_noted(raise_after=False):
            # cpt launch starts its nodes with both blocked (cpt_bringup.procs.popen_node): one pending
            # since start-up lands here, where it closes the bag cleanly
            if main:
                signal.pthread_sigmask(signal.SIG_UNBLOCK, set(STOP_SIGNALS))
            while (STOP.signum is None and rclpy.ok(context=node.context)
                   and (t_end is None or time.monotonic() < t_end)):
                executor.spin_once(timeout_sec=0.1)
                if on_spin is not None:
                    on_spin(time.monotonic() - t0)
    except KeyboardInterrupt:  # in-process, a ^C before the handler was in place
        pass
    finally:
        executor.remove_node(node)


def main(args=None, parameter_overrides: list[Parameter] | None = None, duration: float | None = None) -> int:
    """The recorder's process: on its own command line it ends as every node process does
    (``cpt_ros.node.ros_session``)."""
    with ros_session(own=args is None, args=args, signal_handler_options=SignalHandlerOptions.NO) as nodes:
        node = RecorderNode(parameter_overrides=parameter_overrides or [])
        nodes.append(node)
        try:
            spin_until_signal(node, duration)
        finally:
            node.close()
    return end_command(0)


if __name__ == "__main__":
    sys.exit(main())
