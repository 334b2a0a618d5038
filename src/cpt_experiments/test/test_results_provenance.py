"""What a results file says produced it: the src/ tree id (refused when dirty) and the tuning seeds
named by paper.yaml's '# tuned on seeds' comments."""

from __future__ import annotations

import re
import subprocess

import pytest

from cpt_experiments import results as R
from cpt_mission.errors import CptError


def _git(repo, *args):
    return subprocess.run(["git", "-C", str(repo), *args], capture_output=True, text=True, check=True).stdout.strip()


def test_code_version_is_the_src_tree_id_the_same_for_a_recommit_and_a_dirty_src_is_refused(tmp_path):
    repo = tmp_path / "repo"
    (repo / "src" / "pkg").mkdir(parents=True)
    (repo / "src" / "pkg" / "a.py").write_text("x = 1\n")
    (repo / "README.md").write_text("readme\n")
    _git(tmp_path, "init", "-q", str(repo))
    for k, v in (("user.email", "t@example.org"), ("user.name", "t")):
        _git(repo, "config", k, v)
    _git(repo, "add", "-A")
    _git(repo, "commit", "-q", "-m", "one")
    tree = R.code_version(repo)
    assert tree == _git(repo, "rev-parse", "HEAD:src") and _git(repo, "cat-file", "-t", tree) == "tree"
    # the same code committed again (amended after a red CI, another message): the same id
    _git(repo, "commit", "-q", "--amend", "-m", "one, again")
    assert R.code_version(repo) == tree
    (repo / "README.md").write_text("outside src/: not the code\n")
    assert R.code_version(repo) == tree
    (repo / "src" / "pkg" / "a.py").write_text("x = 2\n")
    with pytest.raises(CptError, match="uncommitted changes"):
        R.code_version(repo)
    assert R.code_version(repo, allow_dirty=True) == f"{tree}-dirty"
    _git(repo, "checkout", "-q", "--", "src")
    (repo / "src" / "pkg" / "new.py").write_text("")  # untracked code ran too
    with pytest.raises(CptError, match="uncommitted changes"):
        R.code_version(repo)
    assert R.code_version(tmp_path / "not-a-repo").startswith("cpt ")


def test_tuning_seeds_come_from_the_fixed_comments_in_each_strategys_block():
    text = """behaviors:
  threshold: 1.0  # chosen: tuned on seeds 3 in another form does not count
  surge_cast:
    cast_step: 4.0        # tuned on seeds 7 (results/tune_surge_cast.json): the best cell
    declare:
      eps_t: 8.0          # tuned on seeds 7, 99 (results/tune_surge_cast.json): the best cell
  infotaxis:
    cell: 2.5             # chosen: 32 missions, batch seed 99
declare:
  eps_t: 6.0              # tuned on seeds 5 (results/tune_x.json): not a strategy's block
"""
    assert R.tuned_values(text) == [("behaviors.surge_cast.cast_step", [7], "tune_surge_cast"),
                                    ("behaviors.surge_cast.declare.eps_t", [7, 99], "tune_surge_cast"),
                                    ("declare.eps_t", [5], "tune_x")]
    assert R.tuning_seeds(text) == {"surge_cast": [7, 99]}


def test_tuned_on_is_per_strategy_for_a_benchmark_and_adds_refineds_seeds_where_it_declares():
    text = "behaviors:\n  surge_cast:\n    cast_step: 2.0  # tuned on seeds 7 (results/tune_surge_cast.json): best\n"
    bm = R.Batch("b", "benchmark", ("benchmark", "--runs", "3", "--strategies", "paper,surge_cast,infotaxis"), "")
    assert R.tuned_on(bm, text) == {"paper": [], "surge_cast": [7], "infotaxis": []}
    refined = R.Batch("b", "benchmark", ("benchmark", "--strategies", "paper,surge_cast", "--set", R.REFINED), "")
    assert R.tuned_on(refined, text) == {"paper": [7, 2026], "surge_cast": [7, 2026]}
    mc = R.Batch("m", "montecarlo", ("montecarlo", "--set", "strategy=surge_cast"), "")
    assert R.tuned_on(mc, text) == [7]
    assert R.tuned_on(R.by_name(["table1_siz_t"])[0], text) == []
    assert R.tuned_on(R.by_name(["refined_holdout_11"])[0], text) == [7, 2026]


def test_a_tuning_run_does_not_count_the_values_it_chose_as_its_own_tuning():
    text = ("behaviors:\n  surge_cast:\n    cast_step: 4.0  # tuned on seeds 7 (results/tune_surge_cast.json): best\n"
            "  surge_spiral:\n    spiral_gap: 4.0  # tuned on seeds 99 (results/tune_surge_spiral.json): best\n")
    (cast,) = R.by_name(["tune_surge_cast"])
    assert R.tuned_on(cast, text) == [] and R.tuning_seeds(text, exclude="tune_surge_cast") == {"surge_spiral": [99]}


def test_the_checkout_this_module_runs_from_is_the_one_it_names():
    # a results file produced from this checkout names its src/ tree, never the 'cpt <version>'
    # fallback (after the package split one parent too many made every batch's version that)
    repo = R._repo()
    assert (repo / "src" / "cpt_experiments" / "cpt_experiments" / "results.py").is_file(), repo
    if (repo / ".git").exists():
        assert re.fullmatch(r"[0-9a-f]{40}(-dirty)?", R.code_version(allow_dirty=True))
