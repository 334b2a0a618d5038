"""`cpt snapshot` draws the plume; the bench modules report the fixed keys."""

import json

from cpt_bringup.cli.main import main as cpt_main


def test_snapshot_writes_a_png_of_the_plume(tmp_path, capsys):
    png = tmp_path / "s.png"
    assert cpt_main(["snapshot", "--t", "5", "--png", str(png), "--seed", "3"]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000


def test_snapshot_rejects_bad_time_in_one_line(tmp_path, capsys):
    assert cpt_main(["snapshot", "--t", "-5", "--png", str(tmp_path / "x.png")]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_bench_registry_lists_every_fixed_key():
    from cpt_bringup.cli.bench import modules

    keys = {k for _, mod in modules() for k in mod.KEYS}
    assert keys >= {"sim_step_us", "sim_realtime_factor", "sim_speedup_vs_loop", "graph_realtime_factor",
                    "bag_read_msgs_per_s", "record_overhead", "vision_fps"}


def test_bag_bench_reports_its_key(capsys):
    assert cpt_main(["bench", "--only", "bag", "--quick", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["bag_read_msgs_per_s"] > 1000
