"""`cpt launch`: the full graph as separate node processes; exits when the mission ends."""

from __future__ import annotations

import json
import re
import sys

from cpt_bringup.cli import _common as arg
from cpt_bringup.cli._common import add_scenario_arguments, check_launch_outputs, check_seed, scenario_from_args
from cpt_mission.errors import CptError

_NS = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*")

COMMAND = "launch"
HELP = "run one mission through the ROS graph (its nodes composed in one process, or --isolated), lockstep by default"
DESCRIPTION = (
    "Runs cpt_sim_node, the behavior nodes, cpt_declare_source_node and cpt_arbiter_node with params "
    "files generated from the scenario, composed in one process on one executor (--isolated: each node "
    "its own process, as its console script runs it), waits until every node's endpoints have matched "
    "their peers, runs the mission in lockstep (or free-running with --realtime R), prints the mission JSON "
    "with --json (the same as `cpt mission --json` for the same seed), and tears the graph down. "
    "Logs and params stay in the run folder. --no-sim starts only the layers and the arbiter, for a "
    "real vehicle's topics (use --remap), on wall-clock time or with --use-sim-time on the vehicle "
    "simulator's /clock; at the end the arbiter holds the vehicle (speed 0, its heading) and reports "
    "cpt/mission_state before the graph is torn down (--keep-alive: it stays up after completion). "
    "cpt_viz_node publishes tf, tf_static, cpt/markers (and sim/filaments, sim/flow in simulation); "
    "--foxglove serves everything to Foxglove. Both only observe: the mission's result is the same "
    "with or without them. The graph stops one process at a time, consumers first, each within a bound; "
    "a node that exits with a traceback or does not stop cleanly makes the launcher exit 1."
)


def add_arguments(p):
    add_scenario_arguments(p)
    p.add_argument("--domain", type=arg.DOMAIN, default=None,
                   help="ROS_DOMAIN_ID to use (default: a fresh one per simulated launch; --no-sim: the environment's)")
    p.add_argument("--no-sim", action="store_true",
                   help="no simulator: the layers and the arbiter on a vehicle's topics (docs/vehicle.md)")
    p.add_argument("--use-sim-time", action="store_true",
                   help="--no-sim: run the nodes on /clock from the vehicle's own simulator (any rate)")
    p.add_argument("--keep-alive", action="store_true",
                   help="--no-sim: after completion keep the graph up (the arbiter holds) until Ctrl-C")
    p.add_argument("--realtime", type=arg.number(0.0), default=None, metavar="R",
                   help="free-running at R x real time instead of lockstep (0 = as fast as possible); "
                        "simulator only")
    p.add_argument("--record", metavar="BAG.mcap", help="record the whole mission to an MCAP bag")
    p.add_argument("--remap", action="append", default=[], metavar="FROM:=TO",
                   help="remap a topic in every node, e.g. /nav/odom:=/auv/odom (repeatable)")
    p.add_argument("--namespace", default="", metavar="NAME",
                   help="run every node in namespace NAME (topics /NAME/nav/odom, ...), e.g. one per vehicle "
                        "sharing a domain")
    p.add_argument("--foxglove", nargs="?", type=int, const=8765, default=None, metavar="PORT",
                   help="serve the graph's topics over the Foxglove WebSocket protocol on PORT (default 8765), "
                        "read-only; open ws://127.0.0.1:PORT in Foxglove with docs/foxglove/cpt.json")
    p.add_argument("--foxglove-host", default="127.0.0.1", metavar="ADDR",
                   help="address the Foxglove server listens on (default 127.0.0.1: this host only)")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--isolated", dest="composed", action="store_false", default=True,
                      help="run every node in its own process (its console script), e.g. on a vehicle where a "
                           "node must be restartable on its own; default: composed")
    mode.add_argument("--composed", dest="composed", action="store_true",
                      help="the default: the mission's nodes in one process on one executor (ROS 2 composition: "
                           "same nodes, topics, QoS and parameters); the viz, Foxglove and recorder stay separate")
    p.add_argument("--processes", type=arg.number(1, integer=True), default=None, metavar="N",
                   help="composed: split the mission's nodes over N composed processes (default 1)")
    p.add_argument("--executor", choices=("events", "single"), default=None,
                   help="the rclpy executor of every node process: events (rclpy's C++ EventsExecutor; the default "
                        "in simulation) or single (SingleThreadedExecutor; the default with --no-sim)")
    p.add_argument("--no-viz", dest="viz", action="store_false",
                   help="no cpt_viz_node (no tf, markers, filaments): one process fewer")
    p.add_argument("--run-dir", default=None, help="folder for params, logs and result (default runs/launch-*)")
    p.add_argument("--discovery-timeout", type=arg.SECONDS, default=30.0, help="s to wait for the graph (default 30)")
    p.add_argument("--timeout", type=arg.SECONDS, default=None, help="wall s to wait for the mission (default none)")
    p.add_argument("--json", action="store_true", help="print the mission JSON object")


def run(args) -> int:
    from pathlib import Path

    from cpt_bringup import graph

    check_seed(args.seed)
    if args.namespace and not _NS.fullmatch(args.namespace.strip("/")):
        raise CptError(f"--namespace {args.namespace!r}: expected a ROS name such as auv1 or fleet/auv1 "
                       "(letters, digits, _ and /, not starting with a digit)")
    for r in args.remap:
        if ":=" not in r:
            raise CptError(f"--remap {r!r}: expected FROM:=TO")
    if args.no_sim and args.realtime is not None:
        raise CptError("--realtime sets the simulator's speed and there is none with --no-sim; "
                       "for a vehicle simulator's clock use --use-sim-time")
    for flag, given in (("--use-sim-time", args.use_sim_time), ("--keep-alive", args.keep_alive)):
        if given and not args.no_sim:
            raise CptError(f"{flag} is for --no-sim (a vehicle); the simulator has its own clock and ends the graph")
    if args.processes is not None:
        if not args.composed:
            raise CptError("--processes N splits a composed graph; with --isolated every node is its own process")
    foxglove = None
    if args.foxglove is not None:
        from cpt_bringup.foxglove import check_host, check_port

        check_port(args.foxglove_host, args.foxglove)
        if (warning := check_host(args.foxglove_host)) is not None:
            print(f"cpt launch: {warning}", file=sys.stderr)
        foxglove = (args.foxglove_host, args.foxglove)
    args.foxglove_server = foxglove  # for graph.run_no_sim
    check_launch_outputs(args)
    scenario = scenario_from_args(args)
    if args.no_sim:
        return graph.run_no_sim(scenario, args)
    log = (lambda m: print(m, file=sys.stderr)) if args.json else print
    result, run_dir = graph.run_graph(
        scenario, args.seed, domain=args.domain, lockstep=args.realtime is None,
        realtime=args.realtime if args.realtime is not None else 1.0,
        run_dir=Path(args.run_dir) if args.run_dir else None, remaps=args.remap,
        discovery_timeout=args.discovery_timeout, mission_timeout=args.timeout, log=log, record=args.record,
        namespace=args.namespace, viz=args.viz, foxglove=foxglove, composed=args.composed,
        processes=args.processes or 1, executor=args.executor or "events")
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
    code = 0
    if result.get("dead_nodes"):
        print("cpt launch: error: node(s) died: " + "; ".join(result["dead_nodes"]), file=sys.stderr)
        code = 1
    if result.get("failed_nodes"):
        print("cpt launch: error: node(s) did not stop cleanly: " + "; ".join(result["failed_nodes"]),
              file=sys.stderr)
        code = 1
    if result.get("degraded_ticks"):  # lockstep broken: the result is not the runner's
        print(f"cpt launch: error: {result['degraded_ticks']} tick(s) arbitrated with silent inputs masked "
              "(the arbiter's log names them): the mission did not run as the runner would", file=sys.stderr)
        code = 1
    return code
