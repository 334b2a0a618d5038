"""The mission as a picture, ROS-free: what an operator should see, as a list of plain shapes.

``Scene`` holds the state the mission's topics carry (LCDPs, the SIZ_T zone, the declaration and its
verification, home, the active behavior, the cloverleaf plan, obstacles, the plume map's most likely
source) and turns it into ``Shape`` records — one per RViz/Foxglove marker — that
``cpt_ros.viz_codec`` makes into a ``visualization_msgs/MarkerArray``. ``cpt bag render`` draws
the same state with matplotlib using the same colours (``age_colour``, ``COLOURS``), so a figure
and the live view agree. A setter returns whether it changed anything, so the node publishes only
when the picture changes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["COLOURS", "KINDS", "Scene", "Shape", "age_colour"]

RGBA = tuple[float, float, float, float]
Point3 = tuple[float, float, float]

#: marker kinds (visualization_msgs/Marker types) a Shape can be
KINDS = ("arrow", "cube", "sphere", "cylinder", "line_strip", "line_list", "spheres", "points", "text")

#: colours shared by the markers and ``cpt bag render`` (RGBA, 0..1)
COLOURS: dict[str, RGBA] = {
    "zone_open": (1.0, 0.6, 0.1, 1.0),      # SIZ_T diameter > eps_T
    "zone_declared": (0.1, 0.8, 0.2, 1.0),  # diameter <= eps_T: declares
    "declared": (0.9, 0.1, 0.1, 1.0),
    "verified": (0.1, 0.8, 0.2, 1.0),
    "not_verified": (0.55, 0.55, 0.55, 1.0),
    "home": (0.15, 0.45, 0.9, 1.0),
    "vehicle": (1.0, 0.85, 0.0, 1.0),
    "text": (1.0, 1.0, 1.0, 1.0),
    "petal": (1.0, 0.55, 0.0, 0.9),
    "rock": (0.45, 0.42, 0.4, 1.0),
    "kelp": (0.1, 0.6, 0.2, 0.45),
    "likely": (0.65, 0.3, 0.9, 1.0),
    "flow": (0.6, 0.8, 1.0, 0.8),
}

# viridis at 0, 1/4, 1/2, 3/4, 1: oldest LCDP dark violet, newest yellow
_VIRIDIS = ((0.267, 0.005, 0.329), (0.229, 0.322, 0.546), (0.128, 0.567, 0.551), (0.369, 0.789, 0.383),
            (0.993, 0.906, 0.144))


def age_colour(frac: float, alpha: float = 1.0) -> RGBA:
    """Colour of an LCDP by age: ``frac`` 0 = the oldest, 1 = the newest (viridis, so it reads in grey)."""
    f = min(max(float(frac), 0.0), 1.0) * (len(_VIRIDIS) - 1)
    i = min(int(f), len(_VIRIDIS) - 2)
    w = f - i
    a, b = _VIRIDIS[i], _VIRIDIS[i + 1]
    return (a[0] + w * (b[0] - a[0]), a[1] + w * (b[1] - a[1]), a[2] + w * (b[2] - a[2]), alpha)


@dataclass(frozen=True)
class Shape:
    """One marker: ``ns``/``id`` name it (a later shape with the same pair replaces it).

    Attributes
    ----------
    kind : one of ``KINDS``.
    frame : TF frame of the coordinates ("map", or "base_link" with ``frame_locked`` to ride along).
    position, yaw : the pose of a single-object kind (m, rad ENU).
    scale : marker scale (m; for lines x = width; for text z = height).
    color : RGBA 0..1; ``colors`` per point for points/spheres/lines.
    points : vertices for lines, points and spheres.
    text : for ``text``.
    """

    ns: str
    id: int
    kind: str
    frame: str = "map"
    position: Point3 = (0.0, 0.0, 0.0)
    yaw: float = 0.0
    scale: Point3 = (1.0, 1.0, 1.0)
    color: RGBA = COLOURS["text"]
    points: tuple[Point3, ...] = ()
    colors: tuple[RGBA, ...] = ()
    text: str = ""
    frame_locked: bool = False

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"shape kind {self.kind!r} is not one of {', '.join(KINDS)}")


class Scene:
    """The picture of one mission; feed it what the topics say, ask it for ``shapes()``.

    Parameters
    ----------
    home : (x, y) m, where the vehicle returns (the scenario's start), or None (unknown).
    obstacles : ``cpt_sim.core.obstacles.Obstacles`` (simulation: the scenario's rocks and kelp) or None.
    """

    def __init__(self, home: tuple[float, float] | None = None, obstacles=None):
        self.home = home
        self.obstacles = obstacles
        self.lcdps: list[tuple[float, float, float]] = []  # (T_last s, x, y), arrival order
        self.zone: dict | None = None                      # cpt_ros.codec.zone_from_msg
        self.declared: tuple[float, float] | None = None
        self.verification: dict | None = None              # cpt_ros.codec.verification_from_msg
        self.behavior = ""
        self.petals: list[list[tuple[float, float]]] = []
        self.likely: tuple[float, float] | None = None
        self.version = 0  # bumped by every change

    def _set(self, name: str, value) -> bool:
        """Set one field; True (and a new ``version``) if that changes the picture."""
        if getattr(self, name) == value:
            return False
        setattr(self, name, value)
        self.version += 1
        return True

    # -- what the topics say ------------------------------------------------------------------------
    def add_lcdp(self, t_last: float, x: float, y: float) -> bool:
        if not (math.isfinite(x) and math.isfinite(y)):
            return False
        self.lcdps.append((float(t_last), float(x), float(y)))
        self.version += 1
        return True

    def set_zone(self, zone: dict) -> bool:
        return self._set("zone", zone)

    def set_declared(self, x: float, y: float) -> bool:
        return self._set("declared", (float(x), float(y)) if math.isfinite(x) and math.isfinite(y) else None)

    def set_verification(self, verdict: dict) -> bool:
        return self._set("verification", verdict)

    def set_behavior(self, name: str) -> bool:
        return self._set("behavior", name)

    def set_petals(self, petals: list[list[tuple[float, float]]]) -> bool:
        return self._set("petals", [list(p) for p in petals])

    def set_likely(self, xy: tuple[float, float] | None) -> bool:
        return self._set("likely", xy)

    # -- the picture --------------------------------------------------------------------------------
    def lcdp_colours(self) -> list[RGBA]:
        """Each LCDP's colour by its age (T_last) between the oldest and the newest."""
        if not self.lcdps:
            return []
        ts = [t for t, _, _ in self.lcdps]
        lo, hi = min(ts), max(ts)
        return [age_colour((t - lo) / (hi - lo) if hi > lo else 1.0) for t in ts]

    def shapes(self) -> list[Shape]:
        """Every marker of the current picture (the whole set: a late viewer gets it in one message)."""
        out: list[Shape] = [
            Shape("vehicle", 0, "arrow", frame="base_link", frame_locked=True, position=(-1.0, 0.0, 0.0),
                  scale=(2.0, 0.5, 0.5), color=COLOURS["vehicle"]),
        ]
        if self.behavior:
            out.append(Shape("behavior", 0, "text", frame="base_link", frame_locked=True, position=(0.0, 0.0, 2.5),
                             scale=(1.0, 1.0, 1.6), text=self.behavior))
        if self.lcdps:
            out.append(Shape("lcdp", 0, "spheres", scale=(0.8, 0.8, 0.8),
                             points=tuple((x, y, 0.0) for _, x, y in self.lcdps), colors=tuple(self.lcdp_colours())))
        z = self.zone
        if z is not None and all(math.isfinite(v) for v in (*z["x"], *z["y"])):
            (x0, x1), (y0, y1) = z["x"], z["y"]
            ok = z["diameter"] <= z["eps_t"]
            # green once it declares (diameter <= eps_T with N_dec LCDPs), not for a small zone of 1 LCDP
            col = COLOURS["zone_declared" if z["declared"] else "zone_open"]
            out.append(Shape("siz", 0, "line_strip", scale=(0.25, 0.0, 0.0), color=col,
                             points=((x0, y0, 0.1), (x1, y0, 0.1), (x1, y1, 0.1), (x0, y1, 0.1), (x0, y0, 0.1))))
            out.append(Shape("siz", 1, "text", position=((x0 + x1) / 2, y1 + 2.0, 0.5), scale=(1.0, 1.0, 1.4),
                             color=col, text=f"SIZ_T {z['diameter']:.2f} m {'<=' if ok else '>'} eps_T "
                                             f"{z['eps_t']:g} m ({len(z['lcdps'])} LCDPs)"))
        if self.declared is not None:
            dx, dy = self.declared
            v = self.verification
            col = COLOURS["declared"] if v is None else COLOURS["verified" if v["verified"] else "not_verified"]
            out.append(Shape("declared", 0, "sphere", position=(dx, dy, 0.0), scale=(1.6, 1.6, 1.6), color=col))
            label = f"declared ({dx:.1f}, {dy:.1f})"
            if v is not None:
                label += f": {'verified' if v['verified'] else 'NOT verified'} (confidence {v['confidence']:.2f})"
            out.append(Shape("declared", 1, "text", position=(dx, dy - 2.5, 0.5), scale=(1.0, 1.0, 1.4), color=col,
                             text=label))
        if self.home is not None:
            hx, hy = self.home
            out.append(Shape("home", 0, "cube", position=(hx, hy, 0.0), scale=(1.5, 1.5, 1.5), color=COLOURS["home"]))
            out.append(Shape("home", 1, "text", position=(hx, hy - 2.5, 0.5), scale=(1.0, 1.0, 1.4),
                             color=COLOURS["home"], text="home"))
        for k, petal in enumerate(self.petals):
            out.append(Shape("petals", k, "line_strip", scale=(0.2, 0.0, 0.0), color=COLOURS["petal"],
                             points=tuple((x, y, 0.05) for x, y in petal)))
        if self.likely is not None:
            lx, ly = self.likely
            out.append(Shape("likely_source", 0, "cylinder", position=(lx, ly, 0.0), scale=(1.2, 1.2, 0.3),
                             color=COLOURS["likely"]))
            out.append(Shape("likely_source", 1, "text", position=(lx, ly + 2.0, 0.5), scale=(1.0, 1.0, 1.2),
                             color=COLOURS["likely"], text="plume map: most likely source"))
        out += self._obstacle_shapes()
        return out

    def _obstacle_shapes(self) -> list[Shape]:
        if not self.obstacles:
            return []
        out = []
        for kind, items in (("rock", self.obstacles.rocks), ("kelp", self.obstacles.kelp)):
            for k, ob in enumerate(items):
                s = ob.shape
                col = COLOURS[kind]
                if hasattr(s, "r"):
                    out.append(Shape(kind, k, "cylinder", position=(s.x, s.y, 0.0), scale=(2 * s.r, 2 * s.r, 1.0),
                                     color=col))
                else:
                    vs = tuple((x, y, 0.0) for x, y in s.vertices)
                    out.append(Shape(kind, k, "line_strip", scale=(0.4, 0.0, 0.0), color=col, points=vs + vs[:1]))
        return out

