"""Figures of one mission (paper Fig. 3/5): track coloured by active behavior over the plume."""

from __future__ import annotations

import numpy as np


def _colours() -> dict[str, str]:
    from cpt_mission.layers import LAYERS

    return {la.name: la.colour for la in LAYERS} | {"stop": "gray"}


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
    for name, colour in _colours().items():
        sel = act == name
        if sel.any():
            ax.scatter(x[sel], y[sel], s=3, c=colour, label=name)
    if tr.lcdps:
        lc = np.array(tr.lcdps)
        ax.scatter(lc[:, 1], lc[:, 2], marker="x", c="k", s=30, label=f"LCDPs ({len(lc)})")
    zone = mission.cores["declare_source"].declarator.zone()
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
    declaration = mission.cores["declare_source"].declaration
    if declaration is not None:
        ax.plot(declaration.x, declaration.y, "r*", ms=14, label="declared")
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


def plot_sweep_heatmaps(path, x_key: str, x_labels: list[str], y_key: str | None, y_labels: list[str],
                        grids: dict[str, list[list[float]]], best: tuple[int, int] | None, title: str) -> None:
    """Heat maps of one 2-D slice of a sweep: success rate, mean error and mean T_D, a value per cell.

    ``grids[name][j][i]`` is the value at y_labels[j], x_labels[i] (NaN = no value: no success
    in that cell); ``best`` (i, j) is outlined. Small figure, dpi 80: it goes into the README.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [("success_rate", "success rate (%)", "RdYlGn", "{:.0f}"),
              ("mean_error_m", "mean error (m)", "viridis_r", "{:.1f}"),
              ("mean_t_d_s", "mean T_D (s)", "magma_r", "{:.0f}")]
    ny = max(1, len(y_labels))
    fig, axes = plt.subplots(1, 3, figsize=(max(9.0, 0.55 * len(x_labels) * 3 + 2.5), 1.2 + 0.45 * ny + 1.0))
    for ax, (key, label, cmap, fmt) in zip(axes, panels, strict=True):
        data = np.array(grids[key], dtype=float).reshape(ny, len(x_labels))
        finite = data[np.isfinite(data)]
        lim = {}
        if key == "success_rate" and finite.size:  # 100 % is the top of the scale, not the middle
            lim = {"vmin": min(float(finite.min()), 95.0), "vmax": 100.0}
        im = ax.imshow(data, origin="lower", aspect="auto", cmap=cmap, **lim)
        for j in range(ny):
            for i in range(len(x_labels)):
                v = data[j, i]
                text = "—" if not np.isfinite(v) else fmt.format(v)
                r, g, b, _ = im.cmap(im.norm(v)) if np.isfinite(v) else (1.0, 1.0, 1.0, 1.0)
                dark = 0.299 * r + 0.587 * g + 0.114 * b < 0.5  # white text on a dark cell
                ax.text(i, j, text, ha="center", va="center", fontsize=7, color="white" if dark else "black")
        if best is not None:
            ax.add_patch(plt.Rectangle((best[0] - 0.5, best[1] - 0.5), 1, 1, fill=False, ec="cyan", lw=2))
        ax.set_xticks(range(len(x_labels)), x_labels, fontsize=8)
        ax.set_xlabel(x_key)
        if y_key:
            ax.set_yticks(range(ny), y_labels, fontsize=8)
            ax.set_ylabel(y_key)
        else:
            ax.set_yticks([])
        ax.set_title(label, fontsize=10)
        fig.colorbar(im, ax=ax, shrink=0.85)
    fig.suptitle(title + ("; best cell outlined" if best is not None else ""), fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
