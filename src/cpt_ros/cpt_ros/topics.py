"""Every topic name cpt uses, relative (ros2/examples style), so ``-r __ns:=/auv1`` namespaces a node.

A graph launched with ``cpt launch --namespace auv1`` has ``/auv1/nav/odom``, ``/auv1/cpt/guidance``
and so on; two vehicles can share a ROS domain. ``CLOCK`` is relative too: the simulator of a
namespaced graph publishes ``<ns>/clock``, and the launcher remaps ``/clock`` (where rclpy's time
source listens) to it for nodes on sim time. The table of types and roles is in docs/architecture.md.

``TF``/``TF_STATIC`` are relative too, unlike tf2's absolute ``/tf`` and ``/tf_static``: without a
namespace they *are* ``/tf`` and ``/tf_static``; under ``--namespace auv1`` each vehicle's
``map -> base_link`` stays in its own tree (``/auv1/tf``) instead of two vehicles fighting over one
``base_link`` on ``/tf`` (the Nav2 multi-robot convention: remap ``/tf:=tf``). Foxglove takes
transforms from any tf2_msgs/TFMessage topic; RViz or a tf2 listener of a namespaced graph is
started with ``-r /tf:=/auv1/tf -r /tf_static:=/auv1/tf_static``.
"""

from __future__ import annotations

__all__ = [
    "ABORT", "ACTIVE_BEHAVIOR", "CAMERA_IMAGE", "CAMERA_INFO", "CLOCK", "CURRENT", "DECLARED_SOURCE", "DIAGNOSTICS",
    "DEGRADED_TICKS", "FLUOROMETER", "GUIDANCE", "LCDP", "MISSION_COMPLETE", "MISSION_RESULT", "MISSION_STATE", "ODOM", "PLUME_MAP",
    "SENSOR_TOPICS", "SIM_START", "SIZ", "SONAR", "SOURCE_LIKELIHOOD", "VERIFICATION", "VERIFICATION_MASK",
    "MARKERS", "SIM_FILAMENTS", "SIM_FLOW", "TF", "TF_STATIC", "VIEW_TOPICS",
    "absolute", "cmd", "lock",
]

CLOCK = "clock"
ODOM = "nav/odom"
CURRENT = "sensors/current"
FLUOROMETER = "sensors/fluorometer"
#: the three inputs every behavior fuses into one Sensing per tick
SENSOR_TOPICS = (ODOM, CURRENT, FLUOROMETER)
SONAR = "sonar/ranges"
GUIDANCE = "cpt/guidance"
ACTIVE_BEHAVIOR = "cpt/active_behavior"
LCDP = "cpt/lcdp"
SIZ = "cpt/siz"
DECLARED_SOURCE = "cpt/declared_source"
MISSION_COMPLETE = "cpt/mission_complete"
#: a mission abort with its reason (std_msgs/String, transient_local): the geofence, or the launcher
#: on Ctrl-C / --timeout; the arbiter then holds
ABORT = "cpt/abort"
#: the arbiter's mission state (std_msgs/String, transient_local): ``cpt_ros.types.MISSION_STATES``
MISSION_STATE = "cpt/mission_state"
#: lockstep: ticks the arbiter stepped with masked (silent) inputs so far (std_msgs/UInt32, transient_local):
#: the simulator reports a mission that did not run as the runner would as an error (the launcher exits 1)
DEGRADED_TICKS = "cpt/degraded_ticks"
PLUME_MAP = "cpt/plume_map"
SOURCE_LIKELIHOOD = "cpt/source_likelihood"
CAMERA_IMAGE = "camera/image_raw"
CAMERA_INFO = "camera/camera_info"
VERIFICATION = "cpt/verification"
VERIFICATION_MASK = "cpt/verification/mask"
SIM_START = "sim/start"
MISSION_RESULT = "sim/mission_result"
DIAGNOSTICS = "diagnostics"
# the visualisation (cpt_viz_node): read-only views of the mission, never inputs of a layer
TF = "tf"
TF_STATIC = "tf_static"
MARKERS = "cpt/markers"
SIM_FILAMENTS = "sim/filaments"
SIM_FLOW = "sim/flow"
#: what cpt_viz_node publishes (sim/* only in simulation)
VIEW_TOPICS = (TF, TF_STATIC, MARKERS, SIM_FILAMENTS, SIM_FLOW)


def cmd(layer: str) -> str:
    """A layer's command topic, the arbiter's input ``cpt/cmd/<layer>``."""
    return f"cpt/cmd/{layer}"


def plan(layer: str) -> str:
    """A layer's planned path ``cpt/plan/<layer>`` (nav_msgs/Path, latched; a core with ``plan()``)."""
    return f"cpt/plan/{layer}"


def lock(name: str) -> str:
    """An arbiter lock's topic ``cpt/lock/<name>`` (std_msgs/Bool)."""
    return f"cpt/lock/{name}"


def absolute(topic: str, namespace: str = "") -> str:
    """The fully qualified name of a relative topic in ``namespace`` ('' or '/' = the root)."""
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    return topic if topic.startswith("/") else f"{ns}/{topic}"
