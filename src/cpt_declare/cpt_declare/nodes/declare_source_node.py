"""cpt_declare_source_node: Declare-Source — the declarator over /cpt/lcdp and the go-home layer.

LCDPs (/cpt/lcdp) feed the configured declarator (``method``: siz_t | joe2005 | refined); every
LCDP updates /cpt/siz; the first declaration is published once on /cpt/declared_source
(geometry_msgs/PointStamped, reliable + transient_local, stamp = the declaration time). The
Declare-Source behavior then drives home (optionally via the declared point) on
/cpt/cmd/declare_source, answering every tick like the other behaviors; on arrival it publishes
/cpt/mission_complete (std_msgs/Header, stamp = the tick, transient_local).

In lockstep an LCDP is applied after this node has stepped the tick that emitted it (its
``emitted`` stamp), so the declaration reaches the behavior on the next tick — the in-process
order; free-running (a vehicle, a replay) it is applied on arrival.
"""

from __future__ import annotations

import math
import sys

from geometry_msgs.msg import Point, PointStamped
from std_msgs.msg import Header

from cpt_behaviors.core.declare_source import DeclareSource, DeclareSourceParams
from cpt_behaviors.core.types import Lcdp as LcdpCore
from cpt_behaviors.core.types import Sensing
from cpt_behaviors.core.wire import from_ns, ns_to_stamp, stamp_to_ns, to_ns
from cpt_behaviors.nodes.behavior_node import BehaviorNode
from cpt_behaviors.nodes.common import LATCHED, RELIABLE, declare_dataclass, run_node
from cpt_declare.core.methods import make_declarator
from cpt_declare.core.types import DeclareParams
from cpt_interfaces.msg import Lcdp, SourceIdentificationZone

RANGES = {"home_x": (-1e6, 1e6), "home_y": (-1e6, 1e6), "home_radius": (0.01, 1000.0),
          "declared_radius": (0.01, 1000.0), "speed": (0.0, 20.0)}
DECLARE_RANGES = {"eps_t": (0.01, 1000.0), "n_dec": (1, 1000), "flow_heading": (-10.0, 10.0),
                  "refined_along_offset": (-100.0, 100.0), "refined_along_quantile": (0.0, 1.0)}


class DeclareSourceNode(BehaviorNode):
    def __init__(self):
        super().__init__("declare_source", DeclareSource, DeclareSourceParams(), RANGES)
        self.declare_params = declare_dataclass(self, DeclareParams(), "declare.", DECLARE_RANGES)
        try:
            self.declarator = make_declarator(None, self.declare_params)
        except ValueError as exc:
            raise SystemExit(f"cpt_declare_source: invalid parameters: {exc}") from None
        self.tick_ns = -1
        self.queue: list[tuple[int, LcdpCore]] = []
        self.completed = False
        self.siz_pub = self.create_publisher(SourceIdentificationZone, "/cpt/siz", LATCHED)
        self.declared_pub = self.create_publisher(PointStamped, "/cpt/declared_source", LATCHED)
        self.complete_pub = self.create_publisher(Header, "/cpt/mission_complete", LATCHED)
        self.create_subscription(Lcdp, "/cpt/lcdp", self.on_lcdp, RELIABLE)
        self.get_logger().info(f"declarator {self.declarator.method} (eps_t={self.declare_params.eps_t} m, "
                               f"n_dec={self.declare_params.n_dec})")

    def after_step(self, s: Sensing, stamp_ns: int) -> None:
        if self.core.mission_complete and not self.completed:
            self.completed = True
            h = Header(frame_id="map")
            h.stamp.sec, h.stamp.nanosec = ns_to_stamp(stamp_ns)
            self.complete_pub.publish(h)
            self.get_logger().info(f"home: mission complete at t={from_ns(stamp_ns):.1f} s")
        self.tick_ns = stamp_ns
        # LCDPs of this tick that arrived before its sensors are applied now, after the step
        ready = [q for q in self.queue if q[0] <= stamp_ns]
        self.queue = [q for q in self.queue if q[0] > stamp_ns]
        for emitted, lcdp in ready:
            self.apply(emitted, lcdp)

    def on_lcdp(self, msg: Lcdp) -> None:
        vals = (msg.point.x, msg.point.y)
        if not all(math.isfinite(v) for v in vals):
            self.diag.count("rejected /cpt/lcdp: non-finite point")
            self.get_logger().warning("rejected LCDP with a non-finite point", throttle_duration_sec=2.0)
            return
        t_last = from_ns(stamp_to_ns(msg.header.stamp.sec, msg.header.stamp.nanosec))
        emitted = stamp_to_ns(msg.emitted.sec, msg.emitted.nanosec) or to_ns(t_last)
        first_ns = stamp_to_ns(msg.first_detection.sec, msg.first_detection.nanosec)
        t_first = from_ns(first_ns) if 0 < first_ns <= to_ns(t_last) else math.nan
        lcdp = LcdpCore(t_last, float(msg.point.x), float(msg.point.y), float(msg.flow.x), float(msg.flow.y), t_first)
        if not self.lockstep or emitted <= self.tick_ns:
            self.apply(emitted, lcdp)  # free-running (vehicle, replay): as soon as it arrives
        else:
            self.queue.append((emitted, lcdp))

    def apply(self, emitted_ns: int, lcdp: LcdpCore) -> None:
        try:
            decl = self.declarator.add_lcdp(lcdp, t=from_ns(emitted_ns))
        except ValueError as exc:
            self.diag.count("rejected LCDPs")
            self.get_logger().warning(f"rejected LCDP: {exc}", throttle_duration_sec=2.0)
            return
        self.diag.count("lcdps")
        self.publish_zone(emitted_ns)
        if decl is not None:
            msg = PointStamped()
            msg.header.frame_id = "map"
            msg.header.stamp.sec, msg.header.stamp.nanosec = ns_to_stamp(emitted_ns)
            msg.point.x, msg.point.y = float(decl.x), float(decl.y)
            self.declared_pub.publish(msg)
            self.core.on_declared(decl.x, decl.y)
            self.diag.values["declared"] = f"({decl.x:.3f}, {decl.y:.3f}) at t={decl.t:.2f} s"
            self.get_logger().info(f"source declared at ({decl.x:.3f}, {decl.y:.3f}) m by {decl.method}, "
                                   f"t={decl.t:.2f} s")

    def publish_zone(self, stamp_ns: int) -> None:
        z = self.declarator.zone()
        m = SourceIdentificationZone(x_min=z.x_min, x_max=z.x_max, y_min=z.y_min, y_max=z.y_max,
                                     diameter=z.diameter, eps_t=float(z.eps_t), declared=bool(z.declared))
        m.header.frame_id = "map"
        m.header.stamp.sec, m.header.stamp.nanosec = ns_to_stamp(stamp_ns)
        m.lcdps = [Point(x=p.x, y=p.y) for p in z.lcdps]
        if z.source is not None:
            m.source.x, m.source.y = z.source
        self.siz_pub.publish(m)


def main(args=None) -> int:
    return run_node(DeclareSourceNode, args)


if __name__ == "__main__":
    sys.exit(main())
