"""Shared fixtures: ROS isolation (a domain per test) and child processes that are always reaped."""

from __future__ import annotations

import itertools
import os
import subprocess

import pytest

_counter = itertools.count()


def _next_domain() -> int:
    # `make test` gives each run its own ROS_DOMAIN_ID; tests step away from it so graph tests in
    # one run never see each other either. Fast DDS accepts 0..232; stay in 110..229.
    base = int(os.environ.get("ROS_DOMAIN_ID", "110"))
    domain = 110 + (base - 110 + 7 * next(_counter) + os.getpid()) % 120
    assert 110 <= domain <= 229  # never the launcher's 1..100, never past Fast DDS's 232
    return domain


@pytest.fixture
def ros_domain(monkeypatch) -> int:
    domain = _next_domain()
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    return domain


@pytest.fixture
def ros_context(ros_domain):
    """An rclpy context on the test's own domain, shut down afterwards."""
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_domain)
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
