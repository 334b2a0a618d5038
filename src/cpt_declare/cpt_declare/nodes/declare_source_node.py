"""cpt_declare_source_node: Declare-Source — the declarator over cpt/lcdp and the go-home layer.

The core is ``cpt_declare.core.layer.DeclareSourceLayer`` (the same object the in-process runner
steps). LCDPs (cpt/lcdp) feed the configured declarator (``declare.method``: a key of the
declarator registry ``cpt_declare.core.methods.METHODS``); every LCDP updates cpt/siz; the first
declaration is published once on cpt/declared_source (geometry_msgs/PointStamped, reliable +
transient_local, stamp = the declaration time). The Declare-Source behavior then drives home
(optionally via the declared point) on cpt/cmd/declare_source, answering every tick like the
other layers; on arrival it publishes cpt/mission_complete (std_msgs/Header, stamp = the tick,
transient_local).

An LCDP is an event input: in lockstep it is applied once this node has stepped the tick that
emitted it (its ``emitted`` stamp), so the declaration reaches the behavior on the next tick — the
in-process order; free-running (a vehicle, a replay) it is applied on arrival.
"""

from __future__ import annotations

import sys

from geometry_msgs.msg import PointStamped
from std_msgs.msg import Header

from cpt_behaviors.core.types import Lcdp as LcdpCore
from cpt_behaviors.core.types import Sensing
from cpt_declare.core.layer import DeclareSourceLayer, DeclareSourceLayerParams
from cpt_interfaces.msg import SourceIdentificationZone
from cpt_ros import codec, topics
from cpt_ros.layer_node import LayerNode
from cpt_ros.node import run_node
from cpt_ros.qos import LATCHED
from cpt_ros.wire import from_ns


class DeclareSourceNode(LayerNode):
    def __init__(self):
        super().__init__("declare_source", DeclareSourceLayer, DeclareSourceLayerParams())
        self.siz_pub = self.create_publisher(SourceIdentificationZone, topics.SIZ, LATCHED)
        self.declared_pub = self.create_publisher(PointStamped, topics.DECLARED_SOURCE, LATCHED)
        self.complete_pub = self.create_publisher(Header, topics.MISSION_COMPLETE, LATCHED)
        d = self.params.declare
        self.get_logger().info(f"declarator {self.core.declarator.method} (eps_t={d.eps_t} m, n_dec={d.n_dec})")

    def after_step(self, s: Sensing, stamp_ns: int) -> None:
        super().after_step(s, stamp_ns)
        if self.core.pop_mission_complete() is not None:
            self.complete_pub.publish(codec.header(stamp_ns))
            self.get_logger().info(f"home: mission complete at t={from_ns(stamp_ns):.1f} s")

    def _apply_event(self, name: str, emitted_ns: int, lcdp: LcdpCore) -> None:
        try:
            self.core.notify_lcdp(from_ns(emitted_ns), lcdp)
        except ValueError as exc:
            return self._reject(topics.LCDP, "invalid LCDP", str(exc))
        self.diag.count("lcdps")
        self.siz_pub.publish(codec.zone_to_msg(self.core.declarator.zone(), emitted_ns))
        decl = self.core.pop_declaration()
        if decl is not None:
            self.declared_pub.publish(codec.point_to_msg(decl.x, decl.y, emitted_ns))
            self.diag.values["declared"] = f"({decl.x:.3f}, {decl.y:.3f}) at t={decl.t:.2f} s"
            self.get_logger().info(f"source declared at ({decl.x:.3f}, {decl.y:.3f}) m by {decl.method}, "
                                   f"t={decl.t:.2f} s")
        return None


def main(args=None) -> int:
    return run_node(DeclareSourceNode, args)


if __name__ == "__main__":
    sys.exit(main())
