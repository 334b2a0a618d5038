"""Figures of one mission (paper Fig. 3/5): track coloured by active behavior over the plume."""

from __future__ import annotations

import numpy as np

BEHAVIOR_COLOURS = {
    "find_plume": "tab:blue", "maintain_plume": "tab:green", "reacquire_plume": "tab:orange",
    "plume_map": "tab:purple", "declare_source": "tab:red", "avoid_obstacle": "black", "stop": "gray",
}


def plot_mission(mission, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    s = mission.scenario
    tr = mission.trace
    (x0, x1), (y0, y1) = s["area"]["x"], s["area"]["y"]
    fig, ax = plt.subplots(figsize=(8, 8))
    fx, fy, _ = mission.world.filaments()
    ax.scatter(fx, fy, s=2, c="0.6", alpha=0.5, label="filaments (at end)")
    gx, gy = np.meshgrid(np.linspace(x0, x1, 11), np.linspace(y0, y1, 11))
    u, v = mission.world.flow_at(gx.ravel(), gy.ravel())
    ax.quiver(gx.ravel(), gy.ravel(), u, v, color="tab:cyan", alpha=0.6, scale=60)
    x, y, act = np.array(tr.x), np.array(tr.y), np.array(tr.active)
    for name, colour in BEHAVIOR_COLOURS.items():
        sel = act == name
        if sel.any():
            ax.scatter(x[sel], y[sel], s=3, c=colour, label=name)
    if tr.lcdps:
        lc = np.array(tr.lcdps)
        ax.scatter(lc[:, 1], lc[:, 2], marker="x", c="k", s=30, label=f"LCDPs ({len(lc)})")
    zone = mission.declarator.zone()
    if zone.declared:
        ax.add_patch(Rectangle((zone.x_min, zone.y_min), zone.x_max - zone.x_min, zone.y_max - zone.y_min,
                               fill=False, ec="m", lw=1.5, label=f"SIZ_T ({zone.diameter:.1f} m)"))
    if mission.field is not None:
        from matplotlib.patches import Circle, Polygon

        for items, colour in ((mission.field.obstacles.rocks, "saddlebrown"),
                              (mission.field.obstacles.kelp, "seagreen")):
            for ob in items:
                sh = ob.shape
                patch = (Circle((sh.x, sh.y), sh.r) if hasattr(sh, "r") else Polygon(np.asarray(sh.vertices)))
                patch.set(fc=colour, alpha=0.35, ec=colour)
                ax.add_patch(patch)
    sx, sy = s["source"]
    ax.plot(sx, sy, "k*", ms=16, label="true source")
    ax.plot(*s["home"], "ks", ms=9, label="home")
    if mission.declaration is not None:
        ax.plot(mission.declaration.x, mission.declaration.y, "r*", ms=14, label="declared")
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, east)")
    ax.set_ylabel("y (m, north)")
    r = mission.result()
    ax.set_title(f"seed {mission.seed}: {r['outcome']}"
                 + (f", error {r['error_m']:.2f} m" if r["error_m"] is not None else ""))
    ax.legend(fontsize=7, loc="upper right", markerscale=0.6)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
