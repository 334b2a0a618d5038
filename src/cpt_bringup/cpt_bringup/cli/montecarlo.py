"""`cpt montecarlo`: Table I from N independent seeded missions, as Dask tasks (or the old local pool)."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from cpt_bringup.cli._common import add_scenario_arguments, check_seed
from cpt_bringup.cli.sweep import add_dask_arguments, check_dask_arguments, out_dir
from cpt_mission.errors import CptError

COMMAND = "montecarlo"
HELP = "run N missions in parallel and print Table I beside the paper's"
DESCRIPTION = (
    "Runs --runs independent missions (seeds derived from --seed), prints Table I in the paper's "
    "layout with the paper's figures beside ours and a 95 % interval for the success rate, and "
    "writes DIR/summary.json, DIR/missions.csv, DIR/table1.txt and DIR/montecarlo.png. Missions run "
    "as Dask tasks on a local cluster of --workers processes on 127.0.0.1, or on an existing cluster "
    "(--scheduler or $DASK_SCHEDULER_ADDRESS); each finished task is stored in DIR/store at once. "
    "Ctrl-C stops early and still writes the missions that finished; --resume DIR runs the rest. "
    "--executor pool runs the previous local multiprocessing pool instead (it stores each mission in "
    "DIR/store as it finishes too, and resumes the same way). --out is checked before any mission runs."
)


def add_arguments(p):
    p.add_argument("--runs", type=int, default=None, help="number of missions (required unless --resume)")
    add_dask_arguments(p)
    p.add_argument("--executor", choices=("dask", "pool"), default="dask",
                   help="dask (default) or pool: the previous local multiprocessing pool, kept for comparison")
    add_scenario_arguments(p, seed_default=0)
    # None = not given: a new run takes paper / seed 0, a resumed one what it stored
    p.set_defaults(scenario=None, seed=None)
    p.add_argument("--out", default=None, metavar="DIR", help="output folder (default runs/montecarlo-<time>)")
    p.add_argument("--json", action="store_true",
                   help="print summary.json instead of the table (and progress as JSON lines on stderr)")


def _finish(args, out: Path, plan, rows: list[dict], wall: float, workers: int | None, executor: str,
            interrupted: bool) -> int:
    """summary.json, table1.txt, missions.csv and the figures, built from the stored missions (so
    both executors write the same files, and a failure here loses nothing: --resume rebuilds them)."""
    from cpt_experiments import montecarlo as mc
    from cpt_experiments.sweep import results_by_cell, write_missions_csv

    scenario = plan.base
    results = results_by_cell(rows, plan)[0]
    summary = mc.summarise(results, wall)
    summary.update({"scenario": scenario["name"], "seed": args.seed, "workers": workers, "executor": executor,
                    "declare_method": scenario["declare"]["method"], "interrupted": interrupted})
    title = (f"scenario {scenario['name']}, strategy {scenario.get('strategy', 'paper')}, "
             f"declare {scenario['declare']['method']}, seed {args.seed}")
    table = mc.table_one(summary, title)
    try:
        files = mc.write_outputs(out, scenario, results, summary, table)
        # the stored strings, byte for byte what either executor stored for the same missions
        write_missions_csv(out / "missions.csv", rows, plan, with_grid=False)
    except OSError as exc:
        raise CptError(f"cannot write the results into {out} ({exc.strerror or exc}); the {len(rows)} finished "
                       f"missions are stored in {out / 'store'}: fix it and run cpt montecarlo --resume {out}",
                       code=1) from None
    if args.json:
        print(json.dumps(summary))
    else:
        print(table)
        print("wrote " + ", ".join(str(f) for f in files))
    return len(results)


def _execute_pool(run_, workers: int) -> tuple[bool, float]:
    """The pending missions of ``run_`` on the local multiprocessing pool, each stored as it finishes."""
    from cpt_experiments import montecarlo as mc

    pending = run_.pending
    progress = mc.Progress(run_.plan.total, stream=sys.stderr, done=len(run_.done))

    def store(r: dict) -> None:
        r["cell"] = 0
        run_.store.append([r])  # one write + fsync a mission: an error later cannot lose it
        progress.update(r["outcome"])

    t0 = time.perf_counter()
    try:
        _, interrupted = mc.run_batch(run_.plan.base, [s for _, _, s in pending], min(workers, max(1, len(pending))),
                                      on_result=store, indices=[i for _, i, _ in pending])
    except BaseException:
        if run_.new:
            run_.store.discard_if_empty()
        raise
    return interrupted, time.perf_counter() - t0


def run(args) -> int:
    from cpt_bringup.cli._common import output_dir
    from cpt_experiments import montecarlo as mc
    from cpt_experiments import sweep as sw

    if args.executor == "pool":
        for flag in ("scheduler", "batch"):
            if getattr(args, flag) is not None:
                raise CptError(f"--{flag} needs --executor dask (the pool runs on this machine)")
    if args.resume is None and args.out is None:
        args.out = f"runs/montecarlo-{time.strftime('%Y%m%d-%H%M%S')}"
    out, resume = out_dir(args, COMMAND)
    output_dir("--resume" if resume else "--out", out)
    if args.executor == "pool":
        scheduler, workers = None, args.workers or mc.default_workers()
        if workers < 1:
            raise CptError(f"--workers {workers}: expected at least 1")
    else:
        scheduler, workers = check_dask_arguments(args)
    if args.runs is not None and args.runs < 1:
        raise CptError(f"--runs {args.runs}: expected at least 1")
    if args.seed is not None:
        check_seed(args.seed)
    # resuming, --scenario/--set/--seed not given mean "as stored"
    run_ = sw.open_run("montecarlo", out, resume, args.scenario, args.sets if args.sets or not resume else None,
                       [], args.runs, args.seed)
    plan = run_.plan
    args.seed = plan.seed

    if args.executor == "pool":
        if run_.done:
            print(f"cpt montecarlo: {plan.total} missions, {len(run_.done)} stored, {len(run_.pending)} to run "
                  f"on the local pool", file=sys.stderr, flush=True)
        interrupted, wall = _execute_pool(run_, workers)
        if interrupted and run_.new:
            run_.store.discard_if_empty()
        rows = run_.store.read() if run_.store.table.exists() else []
        nthreads = workers
    else:
        def on_start(desc: str, stored: int, pending: int) -> None:
            if stored or not args.json:
                print(f"cpt montecarlo: {plan.total} missions, {stored} stored, {pending} to run on {desc}",
                      file=sys.stderr, flush=True)

        res = sw.execute_run(run_, scheduler, workers, args.batch, json_progress=args.json, on_start=on_start)
        interrupted, wall, rows = res.interrupted, res.wall_s, res.rows
        nthreads = workers if scheduler is None else None
    if not rows:
        print("cpt montecarlo: interrupted before any mission finished; nothing written", file=sys.stderr)
        return 130
    n = _finish(args, out, plan, rows, wall, nthreads, args.executor, interrupted)
    if interrupted:
        print(f"cpt montecarlo: interrupted; {n} of {plan.total} missions written to {out}; "
              f"continue with: cpt montecarlo --resume {out}", file=sys.stderr)
        return 130
    return 0
