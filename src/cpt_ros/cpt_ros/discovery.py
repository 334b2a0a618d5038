"""Host-only ROS discovery by default, for every rclpy context cpt creates (nodes, launcher, tools, tests).

rcl reads the discovery range from the environment when a context is initialised
(``ROS_AUTOMATIC_DISCOVERY_RANGE``, Jazzy's successor of ``ROS_LOCALHOST_ONLY``); unset, the rmw
default is SUBNET: Fast DDS then joins its multicast group on every interface and announces the
participant off the host. cpt defaults to LOCALHOST unless the user chose a range, so nothing joins a
group or sends a packet outside loopback unless asked (Fast DDS still binds its unicast receivers to
0.0.0.0 and, for a moment, a socket to each interface's address: measured, nothing is sent on them): ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET`` opens discovery
to a vehicle's network, or ``ROS_STATIC_PEERS=<addresses>`` (with cpt's LOCALHOST range) reaches only
those hosts (docs/vehicle.md, "0. Network").

The same settings carry cpt's Fast DDS participant profile (``PROFILE``: user data over UDPv4, not
shared memory, as a cpt process ends without destroying its participant; the file says why), unless
the user names a profiles file of their own (``FASTRTPS_DEFAULT_PROFILES_FILE``).

Two forms of the one rule: :func:`env` for a child process, :func:`init` for an in-process context.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

__all__ = ["DEFAULT_RANGE", "NO_DDS_VAR", "PROFILE", "PROFILES_VAR", "RANGE_VAR", "env", "init", "settings"]

RANGE_VAR = "ROS_AUTOMATIC_DISCOVERY_RANGE"
#: cpt's default: discovery on this host only
DEFAULT_RANGE = "LOCALHOST"
_DOMAIN_VAR = "ROS_DOMAIN_ID"
#: the variable Fast DDS 2.x reads its default XML profiles from (at the first participant of a process)
PROFILES_VAR = "FASTRTPS_DEFAULT_PROFILES_FILE"
#: cpt's profile: user data over UDPv4 only (why: in the file)
PROFILE = Path(__file__).with_name("fastdds_profile.xml")


def settings(base: Mapping[str, str] | None = None) -> dict[str, str]:
    """The variables cpt adds to ``base`` (default ``os.environ``): the range, unless the user set
    one (an explicit ``ROS_LOCALHOST_ONLY``, deprecated, still honoured by rcl, is the user's choice
    too), and cpt's Fast DDS profile, unless the user named a profiles file."""
    base = os.environ if base is None else base
    out = {}
    if not (base.get(RANGE_VAR) or base.get("ROS_LOCALHOST_ONLY")):
        out[RANGE_VAR] = DEFAULT_RANGE
    if not base.get(PROFILES_VAR):
        out[PROFILES_VAR] = str(PROFILE)
    return out


def env(domain: int | None = None, base: Mapping[str, str] | None = None) -> dict[str, str]:
    """Environment for a child process: ``base`` (default ``os.environ``) with cpt's discovery settings
    and, if given, its ``ROS_DOMAIN_ID``."""
    out = dict(os.environ if base is None else base)
    out.update(settings(out))
    if domain is not None:
        out[_DOMAIN_VAR] = str(domain)
    return out


#: set by the test suite for a test of its ROS-free tier (``make check``): a context made there is a
#: test that touches DDS without saying so (it must use a ROS fixture, which marks it ``graph``)
NO_DDS_VAR = "CPT_TEST_NO_DDS"


def init(**kwargs) -> None:
    """``rclpy.init(**kwargs)`` with cpt's discovery settings: rcl takes them from this process's
    environment at init, so they are put there first (an explicit user setting is kept)."""
    import rclpy

    if os.environ.get(NO_DDS_VAR):
        raise RuntimeError(f"a ROS context in a test of the ROS-free tier ({NO_DDS_VAR} is set): the test "
                           "must use a ROS fixture (ros_domain, ros_context, spawn, new_domain)")
    os.environ.update(settings())
    rclpy.init(**kwargs)
