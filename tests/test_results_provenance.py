"""Every results file names code a reader can check out, and the tuning seeds that are true.

* ``code_version`` is a src/ tree of this repository's history (``git cat-file``; reachable from
  HEAD as ``src``): not a commit id (a re-commit after a red CI makes a new one), not ``-dirty``.
  ``git log --reverse --format=%H --find-object=<id> | head -1`` names the first commit with it.
* ``tuned_on`` is what paper.yaml's ``# tuned on seeds`` comments (and refined's 7, 2026) say for the
  batch's strategies now, and each tuned value is the best cell of the tuning file its comment names,
  on a seed it names.
"""

from __future__ import annotations

import json
import re
import subprocess
from pathlib import Path

import pytest

from cpt_experiments import results as R
from cpt_experiments import sections as S
from cpt_mission.scenario import get, load_scenario

ROOT = Path(__file__).resolve().parents[1]
RESULTS = S.load_results(ROOT / "results")


def _git(*args: str) -> str:
    return subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True, check=True).stdout


def _src_trees() -> set[str]:
    """Every tree that was src/ at some commit reachable from HEAD."""
    try:
        out = _git("rev-list", "--objects", "HEAD")
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout: the cited code versions cannot be checked here")
    return {line.split()[0] for line in out.splitlines() if line.endswith(" src")}


@pytest.fixture(scope="module")
def src_trees() -> set[str]:
    return _src_trees()


@pytest.mark.parametrize("name", sorted(RESULTS))
def test_each_results_file_cites_a_src_tree_of_this_repository(name, src_trees):
    v = RESULTS[name]["code_version"]
    again = f"regenerate it: cpt results --only {name}"
    assert re.fullmatch(r"[0-9a-f]{40}", v), (
        f"results/{name}.json cites code {v!r}: not a src/ tree id ({'a dirty tree names no code' if 'dirty' in v else 'a commit id does not survive a re-commit'}); {again}")
    assert _git("cat-file", "-t", v).strip() == "tree", f"results/{name}.json: {v} is not a tree here; {again}"
    assert v in src_trees, f"results/{name}.json: {v} was src/ at no commit of this history; {again}"


@pytest.mark.parametrize("name", sorted(RESULTS))
def test_each_results_file_says_truly_which_seeds_its_strategies_were_tuned_on(name):
    (batch,) = R.by_name([name])
    assert RESULTS[name]["tuned_on"] == json.loads(json.dumps(batch.tuned_on)), (
        f"results/{name}.json says tuned_on {RESULTS[name]['tuned_on']}, paper.yaml now names {batch.tuned_on}: "
        f"cpt results --only {name}")


def test_every_tuned_value_is_the_best_cell_of_the_tuning_run_its_comment_names():
    paper = load_scenario("paper")
    tuned = R.tuned_values()
    for key, seeds, file in tuned:
        assert file in RESULTS, f"paper.yaml {key}: results/{file}.json is missing"
        (batch,) = R.by_name([file])
        assert batch.kind == "sweep" and batch.tuning, f"{key}: {file} is not a tuning batch"
        doc = RESULTS[file]["summary"]
        assert doc["seed"] in seeds, f"{key}: {file} ran on --seed {doc['seed']}, the comment names {seeds}"
        params = doc["best"]["params"]
        block = next((k for k in params if key == k or key.startswith(k + ".")), None)
        assert block is not None, f"{key}: {file} did not tune it (its grid: {list(params)})"
        best = params[block] if block == key else load_scenario("paper", [f"{block}={json.dumps(params[block])}"])
        value = best if block == key else get(best, key)
        assert get(paper, key) == value, f"{key}: paper.yaml {get(paper, key)!r}, the best cell of {file} {value!r}"
    # every tuning run's result is used: a tuning file whose best cell nothing took is a dead run
    for b in R.BATCHES:
        if b.tuning:
            assert any(f == b.name for _, _, f in tuned), f"{b.name}: no paper.yaml value says it was tuned there"
