"""How a node process ends (``cpt_ros.node``): never stuck in Fast DDS's participant destruction, its
nodes gone from the graph at once, and never longer than ``TEARDOWN_LIMIT_S`` whatever happens."""

import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap

import pytest
import rclpy

from cpt_ros import discovery, node_options
from cpt_ros.waits import DEADLINE_S, wait_until

#: a node process with a few endpoints that ends through run_node, as every cpt node does
#: (``NAME [READY_FILE]``: with a file, it is created once each endpoint has matched a peer's too)
NODE = textwrap.dedent("""
    import sys
    from pathlib import Path
    from rclpy.node import Node
    from std_msgs.msg import String
    from cpt_ros.node import run_node

    class Few(Node):
        def __init__(self):
            super().__init__(sys.argv[1])
            self.pubs = [self.create_publisher(String, f"t{i}", 10) for i in range(3)]
            self.subs = [self.create_subscription(String, f"t{i}", lambda m: None, 10) for i in range(3)]
            if len(sys.argv) > 2:
                self.ready = Path(sys.argv[2])
                self.timer = self.create_timer(0.05, self.check)

        def check(self):  # matched: its own endpoint and the peer's on every topic, both ways
            if all(p.get_subscription_count() >= 2 for p in self.pubs) and \
                    all(s.get_publisher_count() >= 2 for s in self.subs):
                self.ready.touch()
                self.timer.cancel()

    sys.exit(run_node(Few))
""")

#: LD_PRELOAD shim (test only): once rmw destroys the process's participant, hold the next discovery
#: callback open inside Fast DDS — the moment at which Fast DDS 2.14's set_listener(nullptr) deadlocks
SHIM = r"""
#define _GNU_SOURCE
#include <dlfcn.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>
#define CB "_ZN19ParticipantListener22on_publisher_discoveryEPN8eprosima7fastdds3dds17DomainParticipantEONS0_8fastrtps4rtps19WriterDiscoveryInfoE"
#define DP "_ZN23rmw_fastrtps_shared_cpp19destroy_participantEP21CustomParticipantInfo"
static volatile int armed = 0, holding = 0, done = 0;
static void *lib(void) { return dlopen("librmw_fastrtps_shared_cpp.so", RTLD_NOW | RTLD_NOLOAD); }
void _ZN19ParticipantListener22on_publisher_discoveryEPN8eprosima7fastdds3dds17DomainParticipantEONS0_8fastrtps4rtps19WriterDiscoveryInfoE(void *s, void *p, void *i) {
  static void (*orig)(void *, void *, void *) = 0;
  if (!orig) orig = (void (*)(void *, void *, void *))dlsym(lib(), CB);
  if (armed && !done) { done = 1; holding = 1; usleep(2000000); }
  orig(s, p, i);
}
int _ZN23rmw_fastrtps_shared_cpp19destroy_participantEP21CustomParticipantInfo(void *info) {
  static int (*orig)(void *) = 0;
  if (!orig) orig = (int (*)(void *))dlsym(lib(), DP);
  char path[4096];
  snprintf(path, sizeof path, "%s/participant_destroyed_%d", getenv("SHIM_DIR"), getpid());
  armed = 1;
  close(open(path, O_CREAT | O_WRONLY, 0644));
  for (int k = 0; k < 800 && !holding; k++) usleep(10000);
  return orig(info);
}
"""


def _shim(folder) -> str:
    shim = folder / "shim.so"
    subprocess.run(["gcc", "-shared", "-fPIC", "-O1", "-x", "c", "-", "-o", str(shim), "-ldl"], input=SHIM,
                   text=True, check=True)
    return str(shim)


def _start(name: str, domain: int, ready=None, **env) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", NODE, name, *([str(ready)] if ready else [])],
                            env=discovery.env(domain, {**os.environ, **env}),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc to build the LD_PRELOAD shim")
def test_a_node_stopped_while_a_peer_leaves_exits_at_once(tmp_path, ros_domain):
    """Two node processes stop together and one's discovery callback is in progress when its DDS
    participant would be destroyed. With the participant destroyed, Fast DDS 2.14 never returns
    (checked: 5 of 5 runs stuck until the watchdog); cpt's node processes end without destroying it."""
    shim = _shim(tmp_path)
    ready = {n: tmp_path / f"{n}.matched" for n in ("peer", "held")}
    peer = _start("peer", ros_domain, ready["peer"])
    node = _start("held", ros_domain, ready["held"], LD_PRELOAD=shim, SHIM_DIR=str(tmp_path))
    try:
        wait_until(lambda: all(f.exists() for f in ready.values()), "the two nodes matched each other",
                   procs=[node, peer])
        node.send_signal(signal.SIGINT)
        wait_until(lambda: node.poll() is not None or list(tmp_path.glob("participant_destroyed_*")),
                   "the node's exit or its participant's destruction")
        peer.send_signal(signal.SIGINT)  # its endpoints leave: a discovery callback in `node`
        try:
            node.wait(timeout=DEADLINE_S)
        except subprocess.TimeoutExpired:
            pytest.fail(f"the node did not stop within {DEADLINE_S:g} s of its SIGINT")
    finally:
        for p in (node, peer):
            if p.poll() is None:
                p.kill()
            p.wait()
    err = node.stderr.read()
    assert node.returncode == 0, err
    assert "Timeout" not in err  # no stack from the teardown watchdog: it was never stuck
    assert not list(tmp_path.glob("participant_destroyed_*")), "the participant was destroyed"


@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc to build the LD_PRELOAD shim")
def test_a_command_on_its_own_command_line_ends_without_destroying_its_participant(tmp_path, ros_domain):
    """``cpt doctor`` (a node, a relay child, discovery in full swing when it ends) on its own command
    line: its output is complete and its exit code right, and neither it nor its relay destroyed a
    participant (the shim marks each destruction; it would also hold a callback open across it)."""
    env = discovery.env(ros_domain, {**os.environ, "LD_PRELOAD": _shim(tmp_path), "SHIM_DIR": str(tmp_path)})
    proc = subprocess.run([sys.executable, "-m", "cpt_bringup.cli.main", "doctor", "--json"], env=env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["exchange"]["in_order"] is True
    assert not list(tmp_path.glob("participant_destroyed_*")), "a participant was destroyed"


def test_a_command_inside_another_program_shuts_rclpy_down_as_usual(ros_domain):
    """``main(argv)`` called by a program that goes on (a test, a notebook): no process end, the
    default context shut down, so the caller can init rclpy again."""
    from cpt_bringup.cli.main import main

    assert main(["doctor", "--json", "--count", "2"]) == 0
    assert not rclpy.ok()
    rclpy.init()
    rclpy.shutdown()


def test_a_stopped_node_leaves_the_graph_at_once_and_its_participant_is_hidden(ros_context, ros_domain):
    """The node's own graph entry goes with its nodes (rmw publishes it), so peers see it leave at
    once; what stays until the participant's lease runs out is a hidden (``_``) node only."""
    node = _start("leaving", ros_domain)
    watcher = rclpy.create_node("watcher", context=ros_context)
    try:
        def names():
            return {n for n, _ in watcher.get_node_names_and_namespaces()}

        keeper = f"_cpt_participant_{node.pid}"
        wait_until(lambda: {"leaving", keeper} <= names(), "the node and its participant keeper in the graph",
                   procs=[node])
        wait_until(lambda: watcher.get_publisher_names_and_types_by_node("leaving", "/"), "the node's publishers",
                   procs=[node])
        # the keeper has no endpoints (the process's announcements come in order: the keeper's first), so
        # nothing of it lingers in a peer's topic graph for the lease once the process has ended
        assert watcher.get_publisher_names_and_types_by_node(keeper, "/") == []
        assert watcher.get_subscriber_names_and_types_by_node(keeper, "/") == []
        node.send_signal(signal.SIGINT)
        assert node.wait(timeout=DEADLINE_S) == 0, node.stderr.read()
        wait_until(lambda: "leaving" not in names(), "the stopped node gone from the graph")
        # at once, not at the end of its participant's lease: the keeper, which only the lease removes, is
        # still there when the node has gone
        assert keeper in names(), "the node left the graph with its participant's lease, not at once"
    finally:
        if node.poll() is None:
            node.kill()
            node.wait()
        watcher.destroy_node()


def test_a_teardown_stuck_past_its_limit_ends_the_process_with_its_stacks():
    """A teardown that never returns: the process writes where its threads were and is ended by
    ``TEARDOWN_SIGNAL`` after the limit, instead of staying up — also while the stuck thread holds
    the GIL (libc's sleep called through ctypes.PyDLL, which keeps it)."""
    code = textwrap.dedent("""
        import ctypes
        from cpt_ros import node, node_options
        node_options.TEARDOWN_LIMIT_S = 0.5
        with node.teardown_watchdog():
            ctypes.PyDLL(None).sleep(30)  # PyDLL: the call keeps the GIL
    """)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    # ended by the watchdog's signal (not the sleep's end, exit 0), after its stack dump
    assert proc.returncode == -node_options.TEARDOWN_SIGNAL
    assert "Timeout" in proc.stderr and "most recent call first" in proc.stderr


def test_a_teardown_within_its_limit_leaves_no_watchdog_behind():
    """Every part of the watchdog is disarmed on the way out: no interval timer pending (the kernel's),
    the signal's disposition as it was, the stack dump cancelled — read from their state, not by
    sleeping past the limit to see that nothing fires."""
    code = textwrap.dedent("""
        import faulthandler, signal
        from cpt_ros import node, node_options
        calls = []
        for name in ("dump_traceback_later", "cancel_dump_traceback_later"):
            real = getattr(faulthandler, name)
            setattr(faulthandler, name, lambda *a, real=real, name=name, **kw: (calls.append(name), real(*a, **kw)))
        before = signal.getsignal(node_options.TEARDOWN_SIGNAL)
        node_options.TEARDOWN_LIMIT_S = 0.5
        with node.teardown_watchdog():
            assert signal.getitimer(signal.ITIMER_REAL)[0] > 0  # armed inside
        assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0), signal.getitimer(signal.ITIMER_REAL)
        assert signal.getsignal(node_options.TEARDOWN_SIGNAL) == before
        assert calls == ["dump_traceback_later", "cancel_dump_traceback_later"], calls
        print("alive")
    """)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=20)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "alive"


def _shm_mapped(pid: int) -> set[str]:
    with open(f"/proc/{pid}/maps") as fh:
        return {line.split()[-1] for line in fh if "/dev/shm/fastrtps" in line}


def test_node_processes_exchange_data_off_shared_memory_and_leave_no_segment_behind(tmp_path, ros_domain):
    """Two node processes that have matched each other both ways (data flowing between them) map no
    Fast DDS shared-memory port, theirs or the other's: cpt's profile (``discovery.PROFILE``) puts user
    data on UDP, where a process that ends abruptly leaves nothing shared behind. The one segment Fast
    DDS still creates per process is unlinked at its end (``remove_own_shm_segments``). Without the
    profile (a user's own file named) each maps ports and the other's segment: the check can fail."""
    ready = {n: tmp_path / f"{n}.matched" for n in ("a", "b")}
    nodes = [_start(n, ros_domain, ready[n]) for n in ready]
    try:
        wait_until(lambda: all(f.exists() for f in ready.values()), "the two nodes matched each other", procs=nodes)
        mapped = {p.pid: _shm_mapped(p.pid) for p in nodes}
        for p in nodes:
            p.send_signal(signal.SIGINT)
            assert p.wait(timeout=DEADLINE_S) == 0, p.stderr.read()
    finally:
        for p in nodes:
            if p.poll() is None:
                p.kill()
                p.wait()
    for pid, paths in mapped.items():
        assert not [p for p in paths if "fastrtps_port" in p], f"process {pid} maps shared-memory ports: {paths}"
        assert len(paths) == 1, f"process {pid} maps another's segment or none of its own: {paths}"
        assert not [p for p in paths if os.path.exists(p) or os.path.exists(p + "_el")], \
            f"process {pid} left its segment in /dev/shm: {paths}"
