"""Start and stop node processes: executable lookup and SIGINT -> SIGTERM -> SIGKILL teardown."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path


def executable(name: str) -> str:
    """Path of a console script, preferring the one next to the running interpreter (the venv)."""
    local = Path(sys.executable).parent / name
    if local.exists():
        return str(local)
    found = shutil.which(name)
    if not found:
        raise FileNotFoundError(f"executable {name!r} not found; run `make setup`")
    return found


def stop(proc: subprocess.Popen, deadlines: tuple[float, float] = (3.0, 2.0)) -> int:
    """Stop a child: SIGINT, then SIGTERM, then SIGKILL, waiting the given seconds in between."""
    if proc.poll() is not None:
        return proc.returncode
    for sig, wait in ((signal.SIGINT, deadlines[0]), (signal.SIGTERM, deadlines[1])):
        try:
            proc.send_signal(sig)
            return proc.wait(timeout=wait)
        except subprocess.TimeoutExpired:
            continue
        except ProcessLookupError:
            return proc.wait()
    proc.kill()
    return proc.wait()


def stop_all(children: list[subprocess.Popen], deadlines: tuple[float, float] = (5.0, 3.0)) -> list[int]:
    """Stop many children at once: SIGINT to all, wait; SIGTERM to the rest, wait; SIGKILL the rest.

    One signal of each kind only: a second SIGINT would interrupt a node's clean shutdown.
    """
    import time

    for sig, wait in ((signal.SIGINT, deadlines[0]), (signal.SIGTERM, deadlines[1])):
        alive = [p for p in children if p.poll() is None]
        for p in alive:
            try:
                p.send_signal(sig)
            except ProcessLookupError:
                pass
        end = time.monotonic() + wait
        while time.monotonic() < end and any(p.poll() is None for p in alive):
            time.sleep(0.02)
    for p in children:
        if p.poll() is None:
            p.kill()
    return [p.wait() for p in children]


def ros_env(domain: int | None = None) -> dict[str, str]:
    """Environment for a child node: host-local discovery unless the user chose otherwise."""
    env = dict(os.environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if domain is not None:
        env["ROS_DOMAIN_ID"] = str(domain)
    env["PYTHONUNBUFFERED"] = "1"
    return env
