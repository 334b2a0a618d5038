"""`cpt launch`: the full graph as separate node processes; exits when the mission ends."""

from __future__ import annotations

import json
import sys

from cpt_bringup.cli._common import add_scenario_arguments, check_seed, scenario_from_args
from cpt_bringup.errors import CptError

COMMAND = "launch"
HELP = "run one mission through the ROS graph (each node its own process), lockstep by default"
DESCRIPTION = (
    "Starts cpt_sim_node, the behavior nodes, cpt_declare_source_node and cpt_arbiter_node as "
    "processes with params files generated from the scenario, waits until the graph is complete, "
    "runs the mission in lockstep (or free-running with --realtime R), prints the mission JSON "
    "with --json (the same as `cpt mission --json` for the same seed), and tears the graph down. "
    "Logs and params stay in the run folder. --no-sim starts only behaviors, arbiter and "
    "Declare-Source on wall-clock time, for a real vehicle's topics (use --remap)."
)


def add_arguments(p):
    add_scenario_arguments(p)
    p.add_argument("--domain", type=int, default=None,
                   help="ROS_DOMAIN_ID to use (default: a fresh one per simulated launch; --no-sim: the environment's)")
    p.add_argument("--no-sim", action="store_true", help="no simulator: behaviors, arbiter, Declare-Source only")
    p.add_argument("--realtime", type=float, default=None, metavar="R",
                   help="free-running at R x real time instead of lockstep (0 = as fast as possible)")
    p.add_argument("--record", metavar="BAG.mcap", help="record the whole mission to an MCAP bag")
    p.add_argument("--remap", action="append", default=[], metavar="FROM:=TO",
                   help="remap a topic in every node, e.g. /nav/odom:=/auv/odom (repeatable)")
    p.add_argument("--run-dir", default=None, help="folder for params, logs and result (default runs/launch-*)")
    p.add_argument("--discovery-timeout", type=float, default=30.0, help="s to wait for the graph (default 30)")
    p.add_argument("--timeout", type=float, default=None, help="wall s to wait for the mission (default none)")
    p.add_argument("--json", action="store_true", help="print the mission JSON object")


def run(args) -> int:
    from pathlib import Path

    from cpt_bringup import graph

    check_seed(args.seed)
    if args.domain is not None and not 0 <= args.domain <= 232:
        raise CptError(f"--domain {args.domain}: expected 0 .. 232")
    if args.realtime is not None and not args.realtime >= 0:
        raise CptError(f"--realtime {args.realtime}: expected a factor >= 0")
    for r in args.remap:
        if ":=" not in r:
            raise CptError(f"--remap {r!r}: expected FROM:=TO")
    scenario = scenario_from_args(args)
    if args.no_sim:
        return graph.run_no_sim(scenario, args)
    log = (lambda m: print(m, file=sys.stderr)) if args.json else print
    result, run_dir = graph.run_graph(
        scenario, args.seed, domain=args.domain, lockstep=args.realtime is None,
        realtime=args.realtime if args.realtime is not None else 1.0,
        run_dir=Path(args.run_dir) if args.run_dir else None, remaps=args.remap,
        discovery_timeout=args.discovery_timeout, mission_timeout=args.timeout, log=log, record=args.record)
    keys = ("outcome", "declared", "error_m", "t_declare_s", "t_d_s", "t_mission_s", "lcdp_count", "seed")
    if args.json:
        print(json.dumps({k: result.get(k) for k in keys} | {k: v for k, v in result.items() if k not in keys}))
    else:
        d = result.get("declared")
        print(f"mission seed {result.get('seed')}: {result.get('outcome')}"
              + (f", declared ({d[0]:.2f}, {d[1]:.2f}) m, error {result['error_m']:.2f} m" if d else ""))
        print(f"  T_D {result.get('t_d_s')}, T_T {result.get('t_mission_s')}, LCDPs {result.get('lcdp_count')}, "
              f"wall {result['wall_s']:.1f} s")
    print(f"logs: {run_dir}/logs", file=sys.stderr)
    if result.get("error"):
        print(f"cpt launch: error: {result['error']}", file=sys.stderr)
        return 1
    if result.get("dead_nodes"):
        print("cpt launch: error: node(s) died: " + "; ".join(result["dead_nodes"]), file=sys.stderr)
        return 1
    return 0
