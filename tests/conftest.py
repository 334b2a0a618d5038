"""Shared fixtures: ROS isolation (a domain per test) and child processes that are always reaped."""

from __future__ import annotations

import itertools
import os
import subprocess
import tempfile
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


@pytest.fixture
def ros_domain(monkeypatch):
    domain, fh = _claim_domain()
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
    for k, v in discovery.settings().items():  # the nodes' default, unless the run set a range
        monkeypatch.setenv(k, v)
    yield domain
    fh.close()


@pytest.fixture
def ros_context(ros_domain):
    """An rclpy context on the test's own domain, shut down afterwards."""
    from rclpy.context import Context

    ctx = Context()
    discovery.init(context=ctx, domain_id=ros_domain)
    yield ctx
    ctx.try_shutdown()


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
