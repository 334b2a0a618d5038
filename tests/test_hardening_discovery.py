"""Nothing cpt starts joins a group or sends outside loopback unless the user sets the discovery range.

Each case runs in a network namespace of its own (``unshare -rn``: loopback up, plus a veth pair
standing in for the vehicle's network — the ``dummy`` link type is not available everywhere — with
a default route through it and IPv6 off, so the kernel itself sends nothing), so no test packet
ever leaves the machine. Inside it, cpt's rclpy contexts run side by side — the launcher's own node
(``graph.Observer``), ``cpt record``, ``cpt replay``, ``cpt doctor`` (with its relay node child), a
node through ``run_node`` and the tests' context (``discovery.init`` with a Context) — while the
namespace's multicast memberships are read (``/proc/net/igmp``) and the packets transmitted on the
veth counted (``/proc/net/dev``). The control case sets
``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET`` as a user opening discovery would: then packets do go out,
which is what proves the measurement can see a leak.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from cpt_ros import discovery

pytestmark = pytest.mark.graph
ROOT = Path(__file__).resolve().parents[1]
NETNS_SETUP = (
    "echo 1 > /proc/sys/net/ipv6/conf/default/disable_ipv6 && echo 1 > /proc/sys/net/ipv6/conf/all/disable_ipv6"
    " && ip link set lo up && ip link add v0 type veth peer name v1 && ip addr add 10.200.0.1/24 dev v0"
    " && ip link set v1 up && ip link set v0 up && ip route add default via 10.200.0.2 dev v0")

DRIVER = r'''
import json, os, signal, subprocess, sys, time

def tx():
    for line in open("/proc/net/dev"):
        if line.strip().startswith("v0:"):
            return int(line.split(":", 1)[1].split()[9])

def groups():
    """(device, group) multicast memberships other than the all-hosts group every interface has."""
    out, dev = [], None
    for line in open("/proc/net/igmp").read().splitlines()[1:]:
        if not line.startswith("\t"):
            dev = line.split()[1]
        else:
            g = line.split()[0]
            if g != "010000E0":
                out.append((dev, ".".join(str(int(g[i:i + 2], 16)) for i in (6, 4, 2, 0))))
    return out

def udp():
    """Local addresses of the UDP sockets in the namespace."""
    out = set()
    for line in open("/proc/net/udp").read().splitlines()[1:]:
        h = line.split()[1].split(":")[0]
        out.add(".".join(str(int(h[i:i + 2], 16)) for i in (6, 4, 2, 0)))
    return sorted(out)

cases, tmp, domain, until = json.loads(sys.argv[1]), sys.argv[2], sys.argv[3], sys.argv[4]
before = tx()
procs = [subprocess.Popen(c, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True) for c in cases]
seen_groups, seen_udp = set(), set()
end = time.monotonic() + 90

def done():
    """until "ended": every case but the last one has ended by itself (the last, a node, runs until then);
    until "leak": packets have gone out of the veth and a group was joined on it (the control case)"""
    if until == "leak":
        return tx() > before and any(dev == "v0" for dev, _ in seen_groups)
    return all(p.poll() is not None for p in procs[:-1])

while time.monotonic() < end and not done():  # sampled every 0.25 s while the cases run
    seen_groups.update(groups())
    seen_udp.update(udp())
    time.sleep(0.25)
for p in procs:
    if p.poll() is None:
        p.send_signal(signal.SIGINT)
seen_groups, seen_udp = sorted(seen_groups), sorted(seen_udp)
errs = []
for p in procs:
    try:
        errs.append(p.communicate(timeout=30)[1][-300:])
    except subprocess.TimeoutExpired:
        p.kill()
        errs.append("killed")
print(json.dumps({"tx": tx() - before, "groups": seen_groups, "udp": seen_udp, "codes": [p.returncode for p in procs],
                  "errs": errs}))
'''

#: the node every other case's context discovers (the last case, running until the others have ended)
PEER = "netns_fp"
#: the tests' ros_context fixture: it ends once it has discovered the peer (its discovery traffic has
#: gone out by then), exit 1 if it never did
CONTEXT = textwrap.dedent("""
    import sys, time, rclpy
    from rclpy.context import Context
    from std_msgs.msg import String
    from cpt_ros import discovery
    c = Context()
    discovery.init(context=c, domain_id={d})
    n = rclpy.create_node("t", context=c)
    p = n.create_publisher(String, "x", 10)
    end = time.monotonic() + 60
    while "{peer}" not in n.get_node_names():
        if time.monotonic() > end:
            sys.exit("never discovered {peer}")
        time.sleep(0.05)
""")
#: the launcher's own node, likewise until it has discovered the peer
OBSERVER = textwrap.dedent("""
    import sys, time
    from cpt_bringup.graph import Observer
    o = Observer({d})
    end = time.monotonic() + 60
    while "{peer}" not in o.node.get_node_names():
        if time.monotonic() > end:
            sys.exit("never discovered {peer}")
        o.spin(0.05)
    o.close()
""")
#: the launcher's own node until SIGINT (the control case: no peer; the driver stops it once the leak shows)
OBSERVER_UNTIL_STOPPED = textwrap.dedent("""
    from cpt_bringup.graph import Observer
    o = Observer({d})
    try:
        while True:
            o.spin(0.1)
    except KeyboardInterrupt:
        pass
    o.close()
""")


def _netns_reason() -> str | None:
    if shutil.which("unshare") is None or shutil.which("ip") is None:
        return "unshare/ip not installed"
    r = subprocess.run(["unshare", "-rn", "sh", "-c", NETNS_SETUP], capture_output=True, text=True)
    if r.returncode != 0:
        return f"no network namespace with a veth pair here: {(r.stderr or r.stdout).strip()[:200]}"
    return None


def _run_in_netns(cases: list[list[str]], env: dict, tmp_path: Path, domain: int, until: str = "ended") -> dict:
    reason = _netns_reason()
    if reason:
        pytest.skip(reason)
    cmd = ["unshare", "-rn", "sh", "-c", f'{NETNS_SETUP} && exec "$0" -c "$1" "$2" "$3" "$4" "$5"', sys.executable,
           DRIVER, json.dumps(cases), str(tmp_path), str(domain), until]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=180, env=env, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-2000:]
    return json.loads(r.stdout.strip().splitlines()[-1])


def _user_env(**extra) -> dict:
    """The environment of a user who set nothing about discovery (the test run's own setting removed)."""
    env = {k: v for k, v in os.environ.items() if k not in (discovery.RANGE_VAR, "ROS_LOCALHOST_ONLY")}
    env.update(extra)
    return env


def _cpt(*args: str) -> list[str]:
    return [sys.executable, "-m", "cpt_bringup.cli.main", *args]


def test_every_rclpy_context_cpt_creates_stays_on_loopback_by_default(tmp_path, ros_domain):
    from cpt_bringup import procs

    d = ros_domain
    cases = [
        [sys.executable, "-c", OBSERVER.format(d=d, peer=PEER)],  # the launcher's own node
        _cpt("record", str(tmp_path / "r.mcap"), "--duration", "5", "--domain", str(d)),
        _cpt("replay", str(ROOT / "bags" / "paper_seed1.mcap"), "--rate", "60", "--domain", str(d)),
        _cpt("doctor", "--json"),  # an in-process context and a cpt_relay_node child (run through procs.ros_env)
        [sys.executable, "-c", CONTEXT.format(d=d, peer=PEER)],  # the tests' ros_context fixture
        [procs.executable("cpt_find_plume_node"), "--ros-args", "-r", f"__node:={PEER}"],  # run_node (last)
    ]
    got = _run_in_netns(cases, _user_env(ROS_DOMAIN_ID=str(d)), tmp_path, d)
    assert got["codes"][3] == 0, got["errs"][3]  # doctor: the exchange worked on loopback
    for i in (0, 4):  # each context discovered the node: its discovery ran, on loopback
        assert got["codes"][i] == 0, got["errs"][i]
    assert (tmp_path / "r.mcap").exists(), got["errs"][1]
    assert got["tx"] == 0, f"{got['tx']} packets left through the external interface: {got}"
    assert [g for g in got["groups"] if g[0] != "lo"] == [], got["groups"]
    # bound addresses are not asserted: with the LOCALHOST range Fast DDS binds its unicast receivers to
    # 0.0.0.0 and briefly an output socket to each interface address (got["udp"]), and sends nothing there


def test_the_loopback_profile_binds_every_socket_to_loopback(tmp_path, ros_domain):
    """Opt-in (docs/graph.md, "Host-only by default"): with config/fastdds_loopback.xml every UDP socket of the
    launcher's node, a recorder, a replay and a node is bound to 127.0.0.1 (or is the loopback
    multicast group's), nothing joins a group outside loopback and nothing is sent; the recorder
    still records the replay (the graph works)."""
    from cpt_bringup import procs

    d = ros_domain
    cases = [
        [sys.executable, "-c", OBSERVER.format(d=d, peer=PEER)],
        _cpt("record", str(tmp_path / "r.mcap"), "--duration", "5", "--domain", str(d)),
        _cpt("replay", str(ROOT / "bags" / "paper_seed1.mcap"), "--rate", "60", "--domain", str(d)),
        [procs.executable("cpt_find_plume_node"), "--ros-args", "-r", f"__node:={PEER}"],
    ]
    env = _user_env(ROS_DOMAIN_ID=str(d), ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET",
                    FASTRTPS_DEFAULT_PROFILES_FILE=str(ROOT / "config" / "fastdds_loopback.xml"))
    got = _run_in_netns(cases, env, tmp_path, d)
    assert got["codes"][0] == 0, got["errs"][0]  # the launcher's node discovered the node on loopback
    assert got["tx"] == 0, got
    assert [g for g in got["groups"] if g[0] != "lo"] == [], got["groups"]
    outside = [a for a in got["udp"] if a != "127.0.0.1" and not 224 <= int(a.split(".")[0]) <= 239]
    assert outside == [], f"sockets bound outside loopback: {got['udp']}"
    r = subprocess.run(_cpt("bag", "info", str(tmp_path / "r.mcap"), "--json"), capture_output=True, text=True)
    assert r.returncode == 0 and json.loads(r.stdout)["message_count"] > 0, (r.stderr, got["errs"])


def test_a_user_who_sets_the_range_gets_it_and_the_leak_shows(tmp_path, ros_domain):
    """Control: with the range opened by the user, the same launcher node sends discovery out of the veth."""
    d = ros_domain
    # it runs until the leak shows (the driver's "leak"), then is stopped; the sleep stands in for the
    # node every case list ends with
    got = _run_in_netns([[sys.executable, "-c", OBSERVER_UNTIL_STOPPED.format(d=d)], ["sleep", "60"]],
                        _user_env(ROS_DOMAIN_ID=str(d), ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET"), tmp_path, d,
                        until="leak")
    assert got["tx"] > 0, got
    assert any(g[0] == "v0" for g in got["groups"]), got["groups"]


def test_child_and_in_process_settings_are_one_rule(monkeypatch):
    monkeypatch.delenv(discovery.RANGE_VAR, raising=False)
    monkeypatch.delenv("ROS_LOCALHOST_ONLY", raising=False)
    assert discovery.env(7)[discovery.RANGE_VAR] == "LOCALHOST" and discovery.env(7)["ROS_DOMAIN_ID"] == "7"
    monkeypatch.setenv(discovery.RANGE_VAR, "SUBNET")
    monkeypatch.delenv(discovery.PROFILES_VAR, raising=False)
    assert discovery.env()[discovery.RANGE_VAR] == "SUBNET"
    assert discovery.settings() == {discovery.PROFILES_VAR: str(discovery.PROFILE)} and discovery.PROFILE.is_file()
    monkeypatch.setenv(discovery.PROFILES_VAR, "/elsewhere/my_profiles.xml")  # the user's own profiles: kept
    assert discovery.settings() == {} and discovery.env()[discovery.PROFILES_VAR] == "/elsewhere/my_profiles.xml"
