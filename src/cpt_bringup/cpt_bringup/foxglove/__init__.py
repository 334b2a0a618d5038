"""A Foxglove WebSocket server for a live ROS graph (the role foxglove_bridge plays on a full ROS install).

``FoxgloveBridge`` (``bridge``) advertises every topic of the graph as a channel (``cdr`` messages,
``ros2msg`` schemas with all dependencies — the same text cpt's bags store) and subscribes to a ROS
topic only while a Foxglove client is subscribed to its channel, so an idle view costs the graph
nothing. It binds 127.0.0.1 unless asked otherwise (``check_host`` says so in one line).
"""

from __future__ import annotations

import errno
import ipaddress
import socket

from cpt_mission.errors import CptError
from cpt_ros.node_options import VIEW_RATE_HZ

__all__ = ["DEFAULT_HOST", "DEFAULT_MAX_RATE", "DEFAULT_PORT", "check_host", "check_port"]

DEFAULT_HOST = "127.0.0.1"
#: Foxglove's (and foxglove_bridge's) default port
DEFAULT_PORT = 8765
#: Hz of wall time per stream sent to the clients (``cpt_ros.node_options.VIEW_RATE_HZ``)
DEFAULT_MAX_RATE = VIEW_RATE_HZ


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def check_host(host: str) -> str | None:
    """A one-line warning if ``host`` is not a loopback address (the view would leave this host)."""
    if is_loopback(host):
        return None
    return (f"warning: the Foxglove server listens on {host}: anyone who can reach this machine can watch the "
            "mission (and the graph's topics); use the default 127.0.0.1 unless you mean it")


def check_port(host: str, port: int, flag: str = "--foxglove") -> None:
    """CptError (exit 2) if ``port`` is not a port number or is already taken on ``host``."""
    if not 0 <= int(port) <= 65535:
        raise CptError(f"{flag} {port}: expected a port 0..65535")
    if port == 0:
        return
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as s:
        try:
            s.bind((host, int(port)))
        except OSError as exc:
            why = "is in use" if exc.errno == errno.EADDRINUSE else f"cannot be bound ({exc.strerror})"
            raise CptError(f"Foxglove port {host}:{port} {why}; pick another (e.g. {flag} {int(port) + 1})") \
                from None
