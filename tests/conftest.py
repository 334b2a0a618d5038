"""Shared fixtures: ROS isolation (a domain per test) and child processes that are always reaped."""

from __future__ import annotations

import contextlib
import gc
import itertools
import os
import subprocess
import tempfile
import time
from pathlib import Path

import pytest

from cpt_bringup.procs import try_lock
from cpt_ros import discovery

_counter = itertools.count()
#: one lock file per test domain: a domain is a test's while it holds the lock, so runs side by side
#: on one machine (two `make test`, a helper's tests) never share a domain at the same time
_LOCKS = Path(tempfile.gettempdir()) / "cpt-test-domains"
_held: list = []  # session-wide claims (module-scoped fixtures)


def _claim_domain():
    """A free test domain in 110..229 and the open lock file that holds it (close it to release).

    Starts from the run's ROS_DOMAIN_ID (`make test` gives each run its own) and steps by 7; a domain
    another test holds (in this run or any other) is skipped. Fast DDS accepts 0..232; the launcher's
    own random pick is 1..100, so tests never meet a `cpt launch` without --domain either."""
    _LOCKS.mkdir(exist_ok=True)
    base = int(os.environ.get("ROS_DOMAIN_ID", "110"))
    start = base - 110 + 7 * next(_counter) + os.getpid()
    for i in range(120):
        domain = 110 + (start + 7 * i) % 120
        assert 110 <= domain <= 229  # never the launcher's 1..100, never past Fast DDS's 232
        fh = try_lock(_LOCKS / f"{domain}.lock")
        if fh is not None:
            return domain, fh
    raise RuntimeError(f"every test ROS domain 110..229 is held ({_LOCKS}): too many test runs at once")


def _next_domain() -> int:
    domain, fh = _claim_domain()
    _held.append(fh)
    return domain


@pytest.fixture(scope="session")
def new_domain():
    """A factory of fresh test domains, for module-scoped fixtures that launch graphs (``--domain``);
    held until the session ends."""
    yield _next_domain
    while _held:
        _held.pop().close()


class _SessionRos:
    """The test process's one ROS context, on a domain of its own, for the whole run.

    One, never destroyed: Fast DDS 2.14 can deadlock destroying a participant while it handles a
    peer's discovery (``cpt_ros.node.keep_participant``), which is what a context per test did at every
    teardown, right after the test's node processes had stopped. The run ends with ``os._exit``
    (``pytest_unconfigure``), as a node process does. Tests share its domain one after the other; each
    test's nodes are destroyed at its end and the next starts only once the graph is empty again."""

    def __init__(self):
        from rclpy.context import Context

        self.domain, self._lock = _claim_domain()
        self.ctx = Context()
        discovery.init(context=self.ctx, domain_id=self.domain)
        from rclpy.node import Node

        #: sees the graph between tests: it has no endpoints but rclpy's own
        self.probe = Node("_cpt_test_probe", context=self.ctx, enable_rosout=False, start_parameter_services=False)

    def others(self) -> list[str]:
        """Endpoints on the session domain but the probe's, as "node (topic)". Endpoints, not node names:
        rmw's list of node names kept a node of this process that had been destroyed (after a peer was
        SIGSTOPped and resumed), while its endpoints had gone; a node process's participant keeper
        (``_cpt_participant_*``) outlives the process until its lease ends, with no endpoints."""
        out = set()
        for topic, _types in self.probe.get_topic_names_and_types():
            for info in (*self.probe.get_publishers_info_by_topic(topic),
                         *self.probe.get_subscriptions_info_by_topic(topic)):
                if info.node_name != self.probe.get_name():
                    out.add(f"{info.node_namespace.rstrip('/')}/{info.node_name} ({topic})")
        return sorted(out)


_session: list[_SessionRos] = []


def _session_ros() -> _SessionRos:
    if not _session:
        _session.append(_SessionRos())
    return _session[0]


#: s a test's graph may take to empty after it: a SIGKILLed participant's nodes stay in the graph
#: until its lease (Fast DDS: 20 s) runs out
GRAPH_EMPTY_S = 60.0


@pytest.fixture
def ros_domain(request, monkeypatch):
    """The test's ROS domain: for a test with ``ros_context`` the session context's, else a fresh one
    held for the test (a graph of its own: a launch, a node process).

    On the shared domain the nodes the test made in the session context are destroyed at its end and
    then, its other fixtures (``spawn``'s children) being down by then — this fixture is set up before
    them, so it is torn down after them — the fixture waits until no other node is left on the domain,
    so no test meets the last one's graph."""
    from rclpy.node import Node

    shared = "ros_context" in request.fixturenames
    made: list[Node] = []
    if shared:
        ros = _session_ros()
        domain, fh = ros.domain, None
        init = Node.__init__

        def tracked(self, *args, **kwargs):
            init(self, *args, **kwargs)
            if self.context is ros.ctx:
                made.append(self)

        monkeypatch.setattr(Node, "__init__", tracked)
    else:
        domain, fh = _claim_domain()
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
    for k, v in discovery.settings().items():  # the nodes' default, unless the run set a range
        monkeypatch.setenv(k, v)
    yield domain
    if fh is not None:
        fh.close()
    if shared:
        for node in reversed(made):
            with contextlib.suppress(Exception):
                node.destroy_node()
        # rclpy defers destroying an entity that an executor's wait still holds (a test's executor
        # left mid-iteration keeps its wait generator, in a reference cycle, until the collector runs):
        # collect, so the test's nodes really leave the graph now
        gc.collect()
        end = time.monotonic() + GRAPH_EMPTY_S
        while (left := ros.others()) and time.monotonic() < end:
            time.sleep(0.05)
        assert not left, f"nodes still on the test domain {GRAPH_EMPTY_S:g} s after the test: {left}"


@pytest.fixture
def ros_context(ros_domain):
    """The session's rclpy context (``_SessionRos``), on ``ros_domain``."""
    return _session_ros().ctx


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config):
    """End the run without destroying the session's ROS context (``_SessionRos`` says why)."""
    if _session:
        from cpt_ros.node import end_node_process

        end_node_process(int(getattr(config, "_cpt_exitstatus", 0)))  # flushed, its SHM segment unlinked


def pytest_sessionfinish(session, exitstatus):
    session.config._cpt_exitstatus = int(exitstatus)


@pytest.fixture
def spawn(ros_domain):
    """Start child processes on the test's domain; every one is stopped at teardown."""
    from cpt_bringup import procs

    children: list[subprocess.Popen] = []

    def _spawn(args, **kw):
        kw.setdefault("stdout", subprocess.PIPE)
        kw.setdefault("stderr", subprocess.PIPE)
        kw.setdefault("text", True)
        p = subprocess.Popen(args, env=procs.ros_env(ros_domain), **kw)
        children.append(p)
        return p

    yield _spawn
    for p in children:
        procs.stop(p, deadlines=(2.0, 2.0))


@pytest.fixture(scope="session")
def install_example(tmp_path_factory):
    """Install an ``examples/`` package with ``pip install --target`` into a folder of its own (returned),
    seen only by the processes given it on PYTHONPATH: the venv, and the tests running beside, keep
    cpt's own registry. Once per example and test session."""
    import shutil
    import sys

    sites: dict[Path, Path] = {}

    def _install(example: Path) -> Path:
        if example not in sites:
            src = tmp_path_factory.mktemp(f"{example.name}-src") / example.name
            shutil.copytree(example, src, ignore=shutil.ignore_patterns("build", "*.egg-info", "__pycache__"))
            target = tmp_path_factory.mktemp(f"{example.name}-site")
            done = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--disable-pip-version-check",
                                   "--no-deps", "--no-build-isolation", "--target", str(target), str(src)],
                                  capture_output=True, text=True, timeout=300)
            assert done.returncode == 0, done.stderr[-2000:]
            sites[example] = target
        return sites[example]

    return _install


@pytest.fixture
def ctrl_c():
    """Ctrl-C a running ``cpt launch --json`` the way a user does and read its aborted result:
    ``ctrl_c(launcher, step)`` -> (the mission JSON, stderr). ``step`` keeps the test's side of the
    graph going while the launcher stops (its vehicle streams, its executor). The launcher must end
    with exit 0, the mission aborted "interrupted (Ctrl-C)", and no traceback."""
    import json
    import signal

    from cpt_ros.waits import DEADLINE_S, wait_until

    def stop(launcher: subprocess.Popen, step) -> tuple[dict, str]:
        launcher.send_signal(signal.SIGINT)
        wait_until(lambda: launcher.poll() is not None, "the launcher's exit after Ctrl-C", step)
        out, err = launcher.communicate(timeout=DEADLINE_S)
        assert launcher.returncode == 0, err[-2000:]
        result = json.loads(out)
        assert result["mission_state"] == "aborted" and result["aborted"] == "interrupted (Ctrl-C)", result
        assert "Traceback" not in err
        return result, err

    return stop
