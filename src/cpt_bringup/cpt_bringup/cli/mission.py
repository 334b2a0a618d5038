"""`cpt mission`: one mission in-process; prints the mission JSON or a readable summary."""

from __future__ import annotations

import json

from cpt_bringup.cli._common import FIGURE_SUFFIXES, add_scenario_arguments, check_seed, output_file, scenario_from_args

COMMAND = "mission"
HELP = "run one mission in-process (simulator, behaviors, arbiter, declarator in one loop)"
DESCRIPTION = (
    "Runs one seeded mission of the scenario: Find-Plume from home, Maintain/Reacquire-Plume up "
    "the plume, Declare-Source, return home. --json prints the fixed mission JSON; --plot draws "
    "the track over the plume with LCDPs, the SIZ_T box, declared and true source."
)


def add_arguments(p):
    add_scenario_arguments(p)
    p.add_argument("--plot", metavar="PNG", help="write a figure of the mission (paper Fig. 3/5; .png, .pdf, .svg, .jpg)")
    p.add_argument("--json", action="store_true", help="print the mission JSON object")


def run(args) -> int:
    from cpt_mission.mission import Mission

    check_seed(args.seed)
    if args.plot:
        output_file("--plot", args.plot, FIGURE_SUFFIXES)  # now, not after the mission
    scenario = scenario_from_args(args)
    mission = Mission(scenario, args.seed, trace=bool(args.plot))
    result = mission.run()
    if args.plot:
        from cpt_experiments.plots import plot_mission

        plot_mission(mission, args.plot)
    if args.json:
        keys = ("outcome", "declared", "error_m", "t_declare_s", "t_d_s", "t_mission_s", "lcdp_count", "seed")
        print(json.dumps({k: result[k] for k in keys} | {k: v for k, v in result.items() if k not in keys}))
        return 0
    d = result["declared"]
    print(f"mission seed {result['seed']} ({scenario['name']}, strategy {result['strategy']}, "
          f"declare {result['method']}): {result['outcome']}")
    if d:
        print(f"  declared ({d[0]:.2f}, {d[1]:.2f}) m at t = {result['t_declare_s']:.1f} s, "
              f"error {result['error_m']:.2f} m (true source {tuple(scenario['source'])})")
    else:
        print(f"  no declaration by T_max = {scenario['t_max']:.0f} s")
    td, tt = result["t_d_s"], result["t_mission_s"]
    print(f"  LCDPs {result['lcdp_count']}, T_D {'—' if td is None else f'{td:.1f} s'}, "
          f"T_T {'—' if tt is None else f'{tt:.1f} s'}")
    if args.plot:
        print(f"  figure: {args.plot}")
    return 0
