"""The results of the README and the manual are results/*.json rendered (`cpt results`): a typed-in or stale
number fails here. The headline sections live in the README, the detailed ones in docs/ pages."""

import copy
import json
from pathlib import Path

import pytest

from cpt_bringup.cli.main import main as cpt_main
from cpt_bringup.cli.results import CPT
from cpt_experiments import results as R
from cpt_experiments import sections as S

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
#: the pages `cpt results` rewrites (the README first, then each docs/*.md with a marked section)
MANUAL = {p: p.read_text() for p in S.manual_pages(ROOT / "README.md")}
RESULTS = S.load_results(ROOT / "results")


def _section(name: str) -> str:
    """The body of marked section ``name``, wherever in the manual it lives (exactly one page)."""
    found = [t.split(f"<!-- results: {name} -->")[1].split(f"<!-- /results: {name} -->")[0]
             for t in MANUAL.values() if f"<!-- results: {name} -->" in t]
    assert len(found) == 1, f"section {name!r} is on {len(found)} pages of the manual"
    return found[0]


def test_every_results_section_of_the_manual_is_rendered_from_results_files():
    sections = []
    for path, text in MANUAL.items():
        rendered = S.render(text, RESULTS)
        assert not rendered.missing, f"no results/ files for {path.name} sections {rendered.missing}: run cpt results"
        assert rendered.text == text, f"{path.name} and results/ disagree: run `cpt results --render` (or `make results`)"
        sections += rendered.sections
    assert sorted(sections) == sorted(S.SECTIONS), "a results section is missing from the manual, or is on two pages"
    assert {"table1", "refined", "robustness"} <= set(S.render(README, RESULTS).sections), "the headlines are the README's"


def test_each_results_file_says_what_produced_it_and_comes_from_its_batch():
    assert sorted(RESULTS) == sorted(b.name for b in R.BATCHES)
    for b in R.BATCHES:
        doc = RESULTS[b.name]
        assert doc["command"] == b.command, f"{b.name}: stored from another command than the batch's"
        assert doc["code_version"] and doc["produced"]
        assert doc["machine"]["cores"] >= 1 and len(doc["machine"]["load_before"]) == 3
        if b.figure is not None:
            assert (ROOT / doc["figure"]).is_file(), doc["figure"]


def test_tuned_methods_are_quoted_on_seeds_that_played_no_part_in_tuning():
    for b in R.BATCHES:
        if b.tuning:
            continue  # the tuning runs themselves (tune_<strategy>): quoted as tuning, not as headlines
        on = b.tuned_on
        seeds = {s for v in on.values() for s in v} if isinstance(on, dict) else set(on)
        if seeds:
            s = RESULTS[b.name]["summary"]
            assert s["seed"] not in seeds, f"{b.name}: its headline is on a tuning batch"
    # refined's headline batches are both hold-outs, and the README names the tuning seeds beside them
    block = _section("refined")
    assert "--seed 7" in block and "--seed 2026" in block and "--seed 11" in block and "--seed 5" in block
    # the benchmark is on the hold-out seed, and names the peers' tuning seed beside it
    block = _section("benchmark")
    assert "--seed 11" in block and "on `--seed 7`" in block


def test_a_changed_result_changes_the_readme():
    """The renderer reads the numbers (a README that ignored them would pass the first test forever)."""
    changed = copy.deepcopy(RESULTS)
    changed["table1_siz_t"]["summary"]["success"] -= 1
    changed["obstacles"]["summary"]["collisions"] += 3
    text = S.render(README, changed).text
    for name in ("table1", "obstacles"):
        old = README.split(f"<!-- results: {name} -->")[1]
        new = text.split(f"<!-- results: {name} -->")[1]
        assert old != new, name


def test_check_exits_1_on_a_stale_page_and_0_on_the_shipped_manual(tmp_path, capsys):
    assert cpt_main(["results", "--check", "--results", str(ROOT / "results"), "--readme", str(ROOT / "README.md")]) == 0
    assert "docs/strategies.md" in capsys.readouterr().out  # the manual's pages are checked too
    stale = tmp_path / "README.md"
    stale.write_text(README.replace("<!-- /results: table1 -->", "| typed | by hand |\n<!-- /results: table1 -->"))
    assert cpt_main(["results", "--check", "--results", str(ROOT / "results"), "--readme", str(stale)]) == 1
    assert "table1" in capsys.readouterr().err


def test_run_batch_stores_the_command_summary_seeds_version_and_machine(tmp_path):
    b = R.Batch("tiny", "montecarlo", ("montecarlo", "--runs", "2", "--seed", "3", "--workers", "1", "--executor", "pool"), "a test",
                figure="montecarlo.png")
    path = R.run_batch(b, tmp_path, CPT, allow_dirty=True)  # what is stored, in any checkout (provenance: test_results_provenance)
    doc = json.loads(path.read_text())
    assert doc["command"] == "cpt montecarlo --runs 2 --seed 3 --workers 1 --executor pool"
    assert doc["summary"]["runs"] == 2 and doc["summary"]["seed"] == 3
    assert (tmp_path / "tiny.png").is_file() and doc["figure"] == "results/tiny.png"
    assert doc["machine"]["cores"] >= 1 and doc["code_version"]


def test_a_failing_batch_is_one_line_and_writes_nothing(tmp_path):
    b = R.Batch("bad", "montecarlo", ("montecarlo", "--runs", "0"), "fails")
    with pytest.raises(R.CptError, match="exited 2"):
        R.run_batch(b, tmp_path, CPT, allow_dirty=True)
    assert not (tmp_path / "bad.json").exists()


def test_unknown_batch_is_one_line(capsys):
    assert cpt_main(["results", "--only", "nope", "--readme", str(ROOT / "README.md")]) == 2
    assert "no such batch" in capsys.readouterr().err


def test_render_rewrites_a_stale_docs_page_beside_the_readme(tmp_path, capsys):
    """`cpt results --render` finds the marked sections of docs/*.md next to --readme and rewrites them."""
    (tmp_path / "docs").mkdir()
    (tmp_path / "README.md").write_text(README)
    page = tmp_path / "docs" / "benchmarks.md"
    page.write_text("# Benchmarks\n\n<!-- results: bench -->\n| typed | by hand |\n<!-- /results: bench -->\n")
    (tmp_path / "docs" / "plain.md").write_text("no marked section\n")
    args = ["results", "--results", str(ROOT / "results"), "--readme", str(tmp_path / "README.md")]
    assert cpt_main(["results", "--check", *args[1:]]) == 1
    assert "bench" in capsys.readouterr().err
    assert cpt_main(["results", "--render", *args[1:]]) == 0
    assert _section("bench") in page.read_text() and "typed" not in page.read_text()
    assert cpt_main(["results", "--check", *args[1:]]) == 0
