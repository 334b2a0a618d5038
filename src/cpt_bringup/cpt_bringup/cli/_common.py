"""Arguments shared by the subcommands that take a scenario."""

from __future__ import annotations

from cpt_bringup.errors import CptError


def add_scenario_arguments(p, seed_default: int = 1) -> None:
    p.add_argument("--scenario", default="paper", metavar="NAME|FILE",
                   help="built-in scenario name or a YAML file merged over `paper` (default paper)")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                   help="override one scenario key, e.g. --set declare.eps_t=4 (repeatable)")
    p.add_argument("--seed", type=int, default=seed_default, help=f"random seed (default {seed_default})")


def scenario_from_args(args) -> dict:
    from cpt_bringup.core.scenario import ScenarioError, load_scenario

    try:
        return load_scenario(args.scenario, args.sets)
    except ScenarioError as exc:
        raise CptError(str(exc)) from None


def check_seed(seed: int) -> int:
    if not 0 <= seed < 2**32:
        raise CptError(f"--seed {seed}: expected an integer in 0 .. 4294967295")
    return seed
