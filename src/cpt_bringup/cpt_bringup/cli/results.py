"""`cpt results`: run every batch the README and the manual quote, store results/<name>.json, regenerate their pages."""

from __future__ import annotations

import sys
from pathlib import Path

from cpt_mission.errors import CptError

#: how `cpt results` runs each batch's command: this interpreter, this command line
CPT = (sys.executable, "-m", "cpt_bringup.cli.main")

COMMAND = "results"
HELP = "regenerate every figure the README and the manual quote (results/*.json, figures, their marked sections)"
DESCRIPTION = (
    "Runs each batch the README quotes (Table I, refined on hold-out seeds, robustness scenarios, the "
    "plume map on/off, obstacles, the strategy benchmark, the eps_T x N_dec sweep, cpt bench) as the "
    "cpt command a user would type, stores its summary with the command, seeds, code version and "
    "machine as results/<name>.json (+ results/<name>.png), and rewrites the marked sections "
    "(<!-- results: NAME --> ... <!-- /results: NAME -->) of the README and of the manual's pages beside it "
    "(docs/*.md) from results/ only. --render rewrites them without running anything; --check exits 1 when "
    "a page and results/ disagree. "
    "Each file's code_version is the git tree id of src/ (the same for the same code whatever commit "
    "carries it); a src/ with uncommitted changes is refused (--allow-dirty marks it '-dirty'). "
    "Each file's tuned_on names the batch seeds its strategies were tuned on (paper.yaml's "
    "'# tuned on seeds' comments; per strategy for a benchmark). "
    "All batches take about three hours on 2 idle cores; --only runs some."
)


def add_arguments(p):
    p.add_argument("--only", default=None, metavar="A,B,...", help="run only these batches (see --list)")
    p.add_argument("--list", action="store_true", help="list the batches, their commands and rough times")
    p.add_argument("--render", action="store_true", help="only rewrite the README and docs/ pages from results/ (no runs)")
    p.add_argument("--check", action="store_true", help="only check that the README and docs/ pages match results/ (exit 1 if not)")
    p.add_argument("--results", default="results", metavar="DIR", help="results folder (default results/)")
    p.add_argument("--readme", default="README.md", metavar="FILE", help="README to render, with the docs/*.md beside it (default README.md)")
    p.add_argument("--allow-dirty", action="store_true",
                   help="run even with uncommitted changes in src/; the files' code_version is then marked '-dirty'")


def _readme(path: str) -> tuple[Path, str]:
    p = Path(path)
    if not p.is_file():
        raise CptError(f"--readme {path}: not a file")
    return p, p.read_text()


def run(args) -> int:
    from cpt_experiments import results as R
    from cpt_experiments import sections as S

    if args.list:
        for b in R.BATCHES:
            on = b.tuned_on
            if isinstance(on, dict):
                on = sorted({s for v in on.values() for s in v})
            tuned = f"  (tuned on seeds {', '.join(map(str, on))})" if on else ""
            print(f"{b.name:20s} ~{b.minutes:4.1f} min  {b.command}{tuned}\n{'':20s} {b.what}")
        print(f"total ~{sum(b.minutes for b in R.BATCHES):.0f} min on 2 idle cores")
        return 0
    results_dir = Path(args.results)
    if results_dir.exists() and not results_dir.is_dir():
        raise CptError(f"--results {args.results}: not a folder")
    readme_path, readme = _readme(args.readme)
    if not (args.render or args.check):
        batches = R.by_name([n for n in args.only.split(",") if n] if args.only else None)
        R.code_version(allow_dirty=args.allow_dirty)  # a dirty src/ is one line before any batch runs
        total = sum(b.minutes for b in batches)
        done_min = 0.0
        for i, b in enumerate(batches, 1):
            print(f"cpt results: [{i}/{len(batches)}] {b.name}: {b.command}  (~{b.minutes:.0f} min; "
                  f"{total - done_min:.0f} min left)", file=sys.stderr, flush=True)
            path = R.run_batch(b, results_dir, CPT, allow_dirty=args.allow_dirty)
            done_min += b.minutes
            print(f"cpt results: wrote {path}", file=sys.stderr, flush=True)
    results = S.load_results(results_dir)
    pages = [(readme_path, readme)] + [(p, p.read_text()) for p in S.manual_pages(readme_path)[1:]]  # README first
    rendered = [(p, old, S.render(old, results)) for p, old in pages]
    sections = [s for *_, r in rendered for s in r.sections]
    missing = [s for *_, r in rendered for s in r.missing]
    stale = [(p, old, r) for p, old, r in rendered if r.text != old]
    names = ", ".join(str(p) for p, *_ in pages)
    if args.check:
        if stale:
            print(f"cpt results: {', '.join(str(p) for p, *_ in stale)} disagree with {results_dir}/ in: "
                  + ", ".join(s for _, old, r in stale for s in _changed(old, r.text))
                  + " (run `cpt results --render`)", file=sys.stderr)
            return 1
        print(f"cpt results: {names} match {results_dir}/ ({len(sections)} sections"
              + (f"; no results yet for {', '.join(missing)}" if missing else "") + ")")
        return 0
    for p, _, r in stale:
        p.write_text(r.text)
    print(f"cpt results: rendered {len(sections)} sections of {names}"
          + (f"; no results yet for {', '.join(missing)}" if missing else ""))
    return 0


def _changed(old: str, new: str) -> list[str]:
    from cpt_experiments.sections import MARK

    a = {m.group("name"): m.group(0) for m in MARK.finditer(old)}
    b = {m.group("name"): m.group(0) for m in MARK.finditer(new)}
    return [k for k in a if a[k] != b.get(k)] or ["(outside the marked sections)"]
