"""QoS profiles of cpt's topics (REP-2003): one place, so publishers and subscribers always match."""

from __future__ import annotations

from rclpy.duration import Duration
from rclpy.qos import (
                       DurabilityPolicy,
                       HistoryPolicy,
                       LivelinessPolicy,
                       QoSProfile,
                       ReliabilityPolicy,
                       qos_profile_sensor_data,
)

__all__ = ["COMMANDS", "EVENTS", "TICKS", "LATCHED", "LATEST", "LIVELINESS_LEASE_S", "RELIABLE", "SENSOR_DATA", "TF",
           "TF_STATIC", "VIEW_STREAM"]

#: reliable, keep-last 100: what sensor drivers and commands publish with and lockstep consumers use;
#: 100 ticks of history let a slower reader (the recorder at low priority) lag without losing samples
RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
#: the simulator's per-tick streams (clock, navigation, sensors, sonar): RELIABLE with keep-last 1000,
#: so an observer at low CPU priority (the recorder, the viz node) may lag 1000 ticks (4 s at 250
#: ticks/s) without losing one — a keep-last writer never waits for a slow reader, and at 100 a
#: recording made while another test suite loaded the machine lost ticks; lockstep readers are
#: never more than a tick behind
TICKS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
#: the lockstep's chain (cpt/cmd/<layer>, cpt/guidance): its writers' DDS participant asserts
#: liveliness by itself (automatic), whether the node's Python is busy or not, so a lockstep reader
#: tells a node that is alive and behind (waited for) from one that is gone (masked) within this lease.
#: Fast DDS renews it at a fraction of the lease: a writer stopped for 0.9 s in every 1.2 s lost a 2 s
#: lease, one stopped 3 s at a time kept a 5 s one (measured), so 5 s rides out any starvation short
#: of a hung process and a dead node is masked within 5 s
LIVELINESS_LEASE_S = 5.0
#: RELIABLE with that lease. Writers offer it (any reader matches: a lease no shorter than 5 s, or
#: none); lockstep readers request it, so a writer of these topics must offer a lease <= 5 s (this
#: profile) — one without is an incompatible-QoS match, which rclpy reports as a warning
COMMANDS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                      liveliness=LivelinessPolicy.AUTOMATIC,
                      liveliness_lease_duration=Duration(seconds=LIVELINESS_LEASE_S))
#: reliable, keep-last 1: a free-running consumer that only ever uses the newest message (the arbiter's
#: layer commands): a backlog never replays stale commands after the process waited for the CPU
LATEST = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
#: latched state (declared source, active behavior, maps): late joiners get the last value
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: an event log (LCDPs): reliable, transient_local, keep-last 1000, so a reader that matched late (the
#: launcher counting LCDPs, a recorder, a viewer) still gets every event of the mission so far
EVENTS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                    durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: sensor data on a vehicle (REP-2003): best effort, keep-last 5; a reliable publisher matches it too
SENSOR_DATA = qos_profile_sensor_data
#: /tf: tf2_ros's dynamic broadcaster profile (reliable, volatile, keep-last 100) = RELIABLE
TF = RELIABLE
#: /tf_static: tf2_ros's static broadcaster profile (reliable, transient_local, keep-last 1) = LATCHED
TF_STATIC = LATCHED
#: what a paced live view reads of a stream (navigation at the view's rate): the newest sample, best
#: effort, so the writer — the simulator's tick in lockstep — keeps no acknowledgement state for it
VIEW_INPUT = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST)
#: the simulation views (filaments, flow arrows): reliable but shallow, a late sample replaces an old
#: one and a slow viewer never holds 100 point clouds in the publisher's history
VIEW_STREAM = QoSProfile(depth=2, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
