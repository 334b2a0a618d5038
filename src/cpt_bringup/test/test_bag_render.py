"""`cpt bag render`: the manual's figure (docs/live-view.md) comes from the sample bag, and bad input is one line, exit 2."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
BAG = ROOT / "bags" / "paper_seed1.mcap"
FIGURE = ROOT / "docs" / "paper_seed1.png"
CPT = [sys.executable, "-m", "cpt_bringup.cli.main"]


def _cpt(*args):
    return subprocess.run(CPT + list(args), capture_output=True, text=True, timeout=120)


def test_render_of_the_sample_bag_reproduces_the_manuals_figure(tmp_path):
    png = tmp_path / "paper_seed1.png"
    r = _cpt("bag", "render", str(BAG), "--png", str(png))
    assert r.returncode == 0, r.stderr
    assert "12 LCDPs, declared (22.70, 0.28)" in r.stdout
    assert png.stat().st_size < 300 * 1024
    assert png.read_bytes() == FIGURE.read_bytes(), (
        "docs/paper_seed1.png is not what `cpt bag render bags/paper_seed1.mcap --png docs/paper_seed1.png` makes: "
        "regenerate it with that command")


def test_bad_input_is_one_line_and_exit_2(tmp_path):
    not_mcap = tmp_path / "notes.mcap"
    not_mcap.write_text("not a bag")
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    cases = [
        (("bag", "render", str(not_mcap), "--png", str(tmp_path / "a.png")), "not an MCAP file"),
        (("bag", "render", str(BAG), "--png", str(tmp_path / "missing" / "a.png")), "does not exist"),
        (("bag", "render", str(BAG), "--png", str(tmp_path / "a.jpg")), "expected a .png file"),
    ]
    import os

    if os.geteuid() != 0:  # root writes anywhere: the read-only folder only stops other users
        cases.append((("bag", "render", str(BAG), "--png", str(ro / "a.png")), "cannot write in"))
    for args, why in cases:
        r = _cpt(*args)
        assert r.returncode == 2, (args, r.stderr)
        assert len(r.stderr.strip().splitlines()) == 1 and why in r.stderr, r.stderr
