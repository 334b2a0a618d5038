"""The launcher's own domain (no --domain): random in 1..100, never the caller's, never one another
launcher on this machine holds (two test suites side by side once crossed their graphs that way)."""

from __future__ import annotations

import fcntl
import random

import pytest

from cpt_bringup import graph as G
from cpt_mission.errors import CptError


def _hold(folder, domains):
    out = []
    for d in domains:
        fh = open(folder / f"{d}.lock", "w")  # noqa: SIM115
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        out.append(fh)
    return out


def test_a_held_domain_is_never_drawn_and_is_free_again_once_released(tmp_path, monkeypatch):
    monkeypatch.setattr(G, "DOMAIN_LOCKS", tmp_path)
    monkeypatch.setenv("ROS_DOMAIN_ID", "7")
    held = _hold(tmp_path, [d for d in range(1, 101) if d not in (7, 42)])
    domain, lock = G.pick_domain(random.Random(1))
    assert domain == 42  # the only one neither held nor the caller's
    with pytest.raises(CptError, match="--domain"):
        G.pick_domain(random.Random(2))  # 42 is now held by the first claim
    lock.close()
    assert G.pick_domain(random.Random(3))[0] == 42
    for fh in held:
        fh.close()


def test_claims_side_by_side_differ_and_a_given_domain_is_not_claimed(tmp_path, monkeypatch):
    monkeypatch.setattr(G, "DOMAIN_LOCKS", tmp_path)
    with G.claimed_domain(None) as a, G.claimed_domain(None) as b:
        assert a != b and 1 <= a <= 100 and 1 <= b <= 100
        given = next(d for d in range(1, 101) if d not in (a, b))
        with G.claimed_domain(given) as c:
            assert c == given
            assert sorted(f.name for f in tmp_path.iterdir()) == sorted([f"{a}.lock", f"{b}.lock"])


def test_an_unusable_lock_folder_still_gives_a_domain(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setattr(G, "DOMAIN_LOCKS", blocker / "locks")  # under a file: cannot be made
    domain, lock = G.pick_domain()
    assert 1 <= domain <= 100 and lock is None
