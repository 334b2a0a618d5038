"""``cpt bag render``: a recorded mission as one figure, from the bag alone (no Foxglove needed).

The track (/nav/odom, coloured by the behavior in control: /cpt/active_behavior and the layer
registry's colours), the LCDPs (/cpt/lcdp, coloured by age as the live markers are:
``cpt_viz.core.scene``), the declaring SIZ_T box (/cpt/siz) with its diameter against eps_T, the
declared point (/cpt/declared_source) and the Source-Verification verdict, home, the true source
and obstacles (the scenario stored in the bag) and, if the bag has /sim/filaments, the plume at the
declaration. Everything drawn is read from the bag; the title is /sim/mission_result's.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from .errors import BagError
from .offline import scenario_of
from .reader import BagReader

__all__ = ["MissionPicture", "picture_of", "render_png"]


@dataclass
class MissionPicture:
    """What ``render_png`` draws, read from one bag."""

    track: list[tuple[float, float, float]] = field(default_factory=list)  # (t, x, y)
    behaviors: list[tuple[float, str]] = field(default_factory=list)      # (t, active behavior)
    lcdps: list[tuple[float, float, float]] = field(default_factory=list)  # (T_last, x, y)
    zone: dict | None = None
    declared: tuple[float, float] | None = None
    verification: dict | None = None
    filaments: tuple | None = None  # (x, y, concentration) arrays of the cloud nearest the declaration
    result: dict | None = None
    scenario: dict | None = None


def _t(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def picture_of(reader: BagReader, progress=None) -> MissionPicture:
    """Read everything the figure needs from ``reader`` (``progress(done, total)`` as messages decode)."""
    from cpt_ros import codec

    pic = MissionPicture()
    try:
        pic.scenario = scenario_of(reader)
    except (BagError, ValueError):
        pic.scenario = None
    wanted = [t for t in ("/nav/odom", "/cpt/active_behavior", "/cpt/lcdp", "/cpt/siz", "/cpt/declared_source",
                          "/cpt/verification", "/sim/mission_result") if t in reader.topics]
    if "/nav/odom" not in wanted:
        raise BagError(f"{reader.path} has no /nav/odom: nothing to draw a track from")
    total = sum(reader.topics[t].count for t in wanted)
    clouds = []
    for k, (bm, m) in enumerate(reader.deserialized(wanted)):
        if progress is not None and k % 500 == 0:
            progress(k, total)
        t = bm.topic
        if t == "/nav/odom":
            p = m.pose.pose.position
            pic.track.append((_t(m.header.stamp), p.x, p.y))
        elif t == "/cpt/active_behavior":
            pic.behaviors.append((bm.log_time * 1e-9, m.data))
        elif t == "/cpt/lcdp":
            pic.lcdps.append((_t(m.header.stamp), m.point.x, m.point.y))
        elif t == "/cpt/siz":
            z = codec.zone_from_msg(m)
            if pic.zone is None or not pic.zone["declared"]:  # keep the declaring zone once there is one
                pic.zone = z
        elif t == "/cpt/declared_source":
            pic.declared = (m.point.x, m.point.y)
        elif t == "/cpt/verification":
            pic.verification = codec.verification_from_msg(m)
        elif t == "/sim/mission_result":
            try:
                pic.result = json.loads(m.data)
            except json.JSONDecodeError:
                pic.result = None
    if progress is not None:
        progress(total, total)
    if "/sim/filaments" in reader.topics:
        clouds = [bm for bm in reader.messages(["/sim/filaments"])]
        t_decl = None if pic.declared is None or pic.zone is None else pic.zone["t"]
        pick = clouds[-1] if t_decl is None else min(clouds, key=lambda b: abs(b.publish_time * 1e-9 - t_decl))
        pic.filaments = _cloud(reader, pick)
    return pic


def _cloud(reader: BagReader, bm):
    import numpy as np
    from rclpy.serialization import deserialize_message

    msg = deserialize_message(bm.data, reader.message_class(bm.topic))
    names = [f.name for f in msg.fields]
    if msg.point_step != 16 or names[:4] != ["x", "y", "z", "concentration"]:
        return None
    a = np.frombuffer(bytes(msg.data), dtype=np.float32).reshape(-1, 4)
    return a[:, 0], a[:, 1], a[:, 3]


def render_png(pic: MissionPicture, png: Path, title: str = "", dpi: int = 100) -> None:
    """Draw ``pic`` into ``png`` (raises OSError if it cannot be written)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from matplotlib.collections import LineCollection
    from matplotlib.patches import Circle, Polygon, Rectangle

    from cpt_mission.layers import LAYERS
    from cpt_viz.core.scene import COLOURS, Scene

    s = pic.scenario or {}
    fig, ax = plt.subplots(figsize=(7.0, 6.2), dpi=dpi)
    if pic.filaments is not None:
        fx, fy, _ = pic.filaments
        ax.scatter(fx, fy, s=2, c="0.75", linewidths=0, label="plume (filaments)", zorder=1)
    obstacles = (s.get("obstacles") or []) if s else []
    for ob in obstacles:
        col = "0.45" if ob.get("kind") == "rock" else "tab:green"
        patch = (Circle(ob["center"], ob["radius"]) if "center" in ob else Polygon(ob["vertices"], closed=True))
        patch.set(facecolor=col, alpha=0.5 if ob.get("kind") == "rock" else 0.3, edgecolor=col, zorder=1)
        ax.add_patch(patch)
    # the track, coloured by the behavior in control
    colour = {la.name: la.colour for la in LAYERS}
    tr = np.array(pic.track)
    bt = [b[0] for b in pic.behaviors]
    seg_col, used = [], {}
    for k in range(len(tr) - 1):
        i = int(np.searchsorted(bt, tr[k, 0], side="right")) - 1
        name = pic.behaviors[i][1] if i >= 0 else ""
        seg_col.append(colour.get(name, "0.4"))
        if name:
            used.setdefault(name, colour[name] if name in colour else "0.4")
    segs = np.stack([tr[:-1, 1:], tr[1:, 1:]], axis=1) if len(tr) > 1 else np.zeros((0, 2, 2))
    ax.add_collection(LineCollection(segs, colors=seg_col, linewidths=1.6, zorder=2))
    for name, col in used.items():
        ax.plot([], [], color=col, lw=2, label=name.replace("_", " "))
    scene = Scene()
    for t, x, y in pic.lcdps:
        scene.add_lcdp(t, x, y)
    if pic.lcdps:
        lc = np.array(pic.lcdps)
        ax.scatter(lc[:, 1], lc[:, 2], s=36, c=scene.lcdp_colours(), edgecolors="k", linewidths=0.5, zorder=4,
                   label=f"LCDPs ({len(lc)}; dark = old, yellow = new)")
    z = pic.zone
    if z is not None and np.isfinite([*z["x"], *z["y"]]).all():
        ok = z["diameter"] <= z["eps_t"]
        col = COLOURS["zone_declared" if z["declared"] else "zone_open"][:3]
        (x0, x1), (y0, y1) = z["x"], z["y"]
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ec=col, lw=2, zorder=3))
        ax.annotate(f"SIZ_T {z['diameter']:.2f} m {'≤' if ok else '>'} ε_T {z['eps_t']:g} m", (x1, y1),
                    xytext=(4, 4), textcoords="offset points", color=col, fontsize=9, zorder=6)
    if s:
        hx, hy = s["home"]
        ax.plot(hx, hy, "s", ms=9, color=COLOURS["home"][:3], mec="k", ls="none", label="home", zorder=5)
        sx, sy = s["source"]
        ax.plot(sx, sy, "*", ms=16, color="k", mfc="none", mew=1.5, ls="none", label="true source", zorder=5)
    if pic.declared is not None:
        v = pic.verification
        what = "" if v is None else (": verified" if v["verified"] else ": not verified")
        ax.plot(*pic.declared, "*", ms=16, color=COLOURS["declared"][:3], mec="k", ls="none",
                label=f"declared ({pic.declared[0]:.1f}, {pic.declared[1]:.1f}){what}", zorder=6)
    if s:
        ax.set_xlim(*s["area"]["x"])
        ax.set_ylim(*s["area"]["y"])
    else:
        ax.autoscale()
    ax.set_aspect("equal")
    ax.set_xlabel("x (east), m")
    ax.set_ylabel("y (north), m")
    ax.grid(alpha=0.25)
    ax.set_title(title, fontsize=10)
    ax.legend(loc="upper right", fontsize=7, framealpha=0.85)
    fig.tight_layout()
    try:
        fig.savefig(png, dpi=dpi)
    finally:
        plt.close(fig)


def title_of(pic: MissionPicture, bag: str) -> str:
    r = pic.result or {}
    first = f"{Path(bag).name}: {r.get('outcome', 'mission')}"
    if r.get("error_m") is not None:
        first += f", error {r['error_m']:.2f} m"
    if r.get("seed") is not None:
        first += f", seed {r['seed']}"
    second = []
    if r.get("t_d_s") is not None:
        second.append(f"T_D {r['t_d_s']:.0f} s")
    if r.get("t_mission_s") is not None:
        second.append(f"T_T {r['t_mission_s']:.0f} s")
    second.append(f"{len(pic.lcdps)} LCDPs")
    return first + "\n" + ", ".join(second)
