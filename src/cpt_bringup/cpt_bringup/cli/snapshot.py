"""`cpt snapshot`: draw the simulated plume and flow at one instant (like Li et al., Fig. 3)."""

from __future__ import annotations

import math
import sys
from pathlib import Path

from cpt_mission.errors import CptError

COMMAND = "snapshot"
HELP = "draw the simulated plume (filaments), flow arrows and source at mission time t to a PNG"
DESCRIPTION = (
    "Builds the world of the scenario (default `paper`), spins the plume up, advances to mission "
    "time --t and draws the filaments (size ~ radius R, colour = age), the flow field as arrows, "
    "the source and the vehicle's home, like Fig. 3 of Li et al. --field adds the concentration "
    "field (log scale)."
)


def add_arguments(p):
    p.add_argument("--t", type=float, default=0.0, metavar="SECONDS",
                   help="mission time of the snapshot, s after the spin-up, at most 2 x the scenario's t_max (default 0)")
    p.add_argument("--png", required=True, metavar="FILE", help="output PNG file")
    p.add_argument("--seed", type=int, default=1, help="random seed (default 1)")
    p.add_argument("--scenario", default="paper", metavar="NAME|FILE",
                   help="built-in scenario name or YAML file (default paper)")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                   help="override one scenario key (repeatable)")
    p.add_argument("--field", action="store_true", help="also draw the concentration field (log10)")
    p.add_argument("--dpi", type=int, default=100, help="figure resolution, 10 .. 600 (default 100)")


def world_params_from(scenario: str, sets: list[str]):
    """WorldParams of the scenario; the simulator's defaults (the paper's) if no loader exists yet.

    Returns (params, note, t_max); note says where the parameters came from when not from a scenario.
    """
    try:
        from cpt_mission.scenario import load_scenario, world_params
    except ImportError:  # the loader and its WorldParams mapping may live in different modules
        try:
            from cpt_mission.params import world_params
            from cpt_mission.scenario import load_scenario
        except ImportError:
            from cpt_sim.core.params import WorldParams

            note = "no scenario loader yet (cpt_mission.scenario): using the simulator's default (paper) parameters"
            if scenario not in (None, "paper") or sets:
                note += f"; --scenario {scenario} / --set ignored"
            return WorldParams(), note, 1000.0
    try:
        s = load_scenario(scenario, sets)
        return world_params(s), None, float(s["t_max"])
    except ValueError as exc:  # ScenarioError and the dataclasses' checks
        raise CptError(str(exc)) from None


def render(world, png: Path, seed: int, field: bool = False, dpi: int = 100) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    p = world.params
    (x0, x1), (y0, y1) = p.area.x, p.area.y
    fig, ax = plt.subplots(figsize=(7.0, 6.2), dpi=dpi)
    if field:
        gx, gy = np.meshgrid(np.linspace(x0, x1, 201), np.linspace(y0, y1, 201))
        c = world.concentration_at(gx, gy)
        with np.errstate(divide="ignore", invalid="ignore"):
            lc = np.log10(np.where(c > 0, c, np.nan))
        top = np.nanmax(lc) if np.isfinite(lc).any() else 0.0
        lc[~(lc >= top - 8.0)] = np.nan  # the Gaussian tails reach 1e-300: show 8 decades only
        im = ax.imshow(lc, origin="lower", extent=(x0, x1, y0, y1), cmap="viridis", alpha=0.9,
                       vmin=top - 8.0, vmax=top, interpolation="nearest")
        fig.colorbar(im, ax=ax, shrink=0.8, label="log10 concentration")
    fx, fy, r2 = world.filaments()
    age = (r2 - p.plume.r0_sq) / p.plume.gamma if p.plume.gamma > 0 else np.zeros_like(r2)
    if field:
        ax.scatter(fx, fy, s=1.5, c="k", linewidths=0, alpha=0.6)
    else:
        sc = ax.scatter(fx, fy, s=4.0 + 60.0 * np.sqrt(r2), c=age, cmap="plasma_r", linewidths=0, alpha=0.8)
        fig.colorbar(sc, ax=ax, shrink=0.8, label="filament age, s")
    qx, qy = np.meshgrid(np.linspace(x0, x1, 11), np.linspace(y0, y1, 11))
    u, v = world.flow_at(qx, qy)
    ax.quiver(qx, qy, u, v, color="0.35", angles="xy", scale_units="xy", scale=0.4, width=0.003)
    sx, sy = p.plume.source
    ax.plot(sx, sy, marker="*", ms=16, color="red", mec="k", ls="none", label=f"source ({sx:g}, {sy:g})")
    hx, hy = p.start
    ax.plot(hx, hy, marker="s", ms=8, color="tab:blue", mec="k", ls="none", label=f"home ({hx:g}, {hy:g})")
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (east), m")
    ax.set_ylabel("y (north), m")
    mu, mv = p.flow.mean
    ax.set_title(f"t = {world.t:.1f} s (after {p.spin_up_s:g} s spin-up), seed {seed}: "
                 f"{fx.size} filaments\nmean flow ({mu:g}, {mv:g}) m/s, {p.flow.meander} meander; arrows = flow",
                 fontsize=10)
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(png, dpi=dpi)
    plt.close(fig)


def run(args) -> int:
    import numpy as np

    from cpt_bringup.cli._common import check_dpi, check_seed, output_file
    from cpt_sim.core.world import World

    if not (math.isfinite(args.t) and args.t >= 0):
        raise CptError(f"--t {args.t}: expected a time >= 0 s")
    check_seed(args.seed)
    png = output_file("--png", args.png, (".png",))
    check_dpi(args.dpi)
    params, note, t_max = world_params_from(args.scenario, args.sets)
    if args.t > 2 * t_max:  # no mission is simulated past T_hard = 2 T_max; later would only cost time
        raise CptError(f"--t {args.t:g}: expected at most {2 * t_max:g} s (2 x the scenario's t_max)")
    if note:
        print(f"cpt snapshot: note: {note}", file=sys.stderr)
    world = World(params, np.random.default_rng(args.seed))
    world.spin_up()
    world.advance(args.t)
    render(world, png, args.seed, field=args.field, dpi=args.dpi)
    print(f"wrote {png} (t = {world.t:.2f} s, {world.n_filaments} filaments)")
    return 0
