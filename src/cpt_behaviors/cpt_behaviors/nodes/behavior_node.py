"""A behavior as a node: sensors in, one GuidanceCommand per control tick on /cpt/cmd/<behavior>.

The node holds parameters (from the core's params dataclass), converts messages to ``Sensing``,
calls the core's ``step`` and publishes; it answers every tick (a command or an explicit
inactive), so the arbiter can arbitrate deterministically in lockstep.
"""

from __future__ import annotations

from rclpy.node import Node

from cpt_behaviors.core.types import Command, Sensing
from cpt_behaviors.nodes.common import (
    RELIABLE,
    Diagnostics,
    SensorInput,
    command_msg,
    declare_dataclass,
    declare_io_parameters,
    freeze_parameters,
    msg_ns,
)
from cpt_interfaces.msg import GuidanceCommand


class BehaviorNode(Node):
    """Generic wrapper: ``core_factory(params)`` must give an object with ``step(Sensing) -> Command``."""

    def __init__(self, behavior: str, core_factory, default_params, ranges: dict | None = None):
        super().__init__(f"cpt_{behavior}")
        self.behavior = behavior
        io = declare_io_parameters(self)
        self.lockstep = bool(io["lockstep"])
        self.params = declare_dataclass(self, default_params, "", ranges)
        freeze_parameters(self)
        self.core = core_factory(self.params)
        self.diag = Diagnostics(self)
        self.cmd_pub = self.create_publisher(GuidanceCommand, f"/cpt/cmd/{behavior}", RELIABLE)
        self.inputs = SensorInput(self, self.diag, self.on_tick, io["lockstep"], io["control_period"],
                                  io["sensor_max_age"], io["reliable_sensors"] or io["lockstep"],
                                  on_stale=self.on_stale, on_repeat=self.on_repeat)
        self.last_cmd: GuidanceCommand | None = None
        self.get_logger().info(f"{behavior} ready ({'lockstep' if io['lockstep'] else 'timer'} mode)")

    def on_tick(self, s: Sensing, stamp_ns: int) -> None:
        cmd = self.core.step(s)
        self.after_step(s, stamp_ns)
        self.diag.count("active ticks" if cmd.active else "inactive ticks")
        self.last_cmd = command_msg(cmd, stamp_ns)
        self.cmd_pub.publish(self.last_cmd)

    def on_repeat(self, stamp_ns: int) -> None:
        """The simulator re-sent a tick (its answer may have been lost): answer it again."""
        if self.last_cmd is not None and msg_ns(self.last_cmd) == stamp_ns:
            self.cmd_pub.publish(self.last_cmd)

    def after_step(self, s: Sensing, stamp_ns: int) -> None:
        """Hook for extra outputs of the tick, published before the command (e.g. an LCDP)."""

    def on_stale(self, stamp_ns: int, missing: str) -> None:
        self.get_logger().warning(f"no fresh sensor data ({missing}): inactive", throttle_duration_sec=5.0)
        self.cmd_pub.publish(command_msg(Command(self.behavior, False), stamp_ns))
