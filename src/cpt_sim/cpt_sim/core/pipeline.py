"""The world side of a control tick, once: sense -> score -> camera -> (the stack decides) -> advance -> obstacles.

Both the in-process runner (``cpt_mission.mission``) and ``cpt_sim_node`` drive a mission with
this class, so the simulator's half of a tick — the readings and their stamp, the sonar at the true
pose, the paper's scoring, the Source-Verification camera trigger, the move and the obstacle
correction, and the mission JSON (with its LCDP count rule) — exists once. The runner feeds it
the stack's outputs directly; the node feeds it what arrives on the topics (guidance, declared
source, mission complete, LCDPs)::

    sim = SimMission(params)           # seeded: World, obstacles on their own stream, Scorer, camera
    while True:
        tick = sim.sense()             # t_k (ROS time), readings, truth, sonar ranges, a picture if it fires
        ...                            # the stack answers tick k
        if sim.finished(tick.t):
            break
        sim.advance(heading, speed)    # follow the guidance to t_{k+1}, then correct for rocks and kelp
    result = sim.result()

Times: the simulator's clock starts with the plume spin-up, so mission time 0 is ROS time
``t0 = world.spin_up_s`` (what the graph's /clock shows); results are relative to t0. Every tick
time is integer nanoseconds on the wire (``cpt_ros.wire``), and ``t`` here is exactly what a
subscriber reads from the stamp.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from cpt_ros.fields import check, spec
from cpt_ros.types import CONTROL_PERIOD
from cpt_ros.wire import from_ns, to_ns
from cpt_sim.core.obstacles import Motion, ObstacleField, Obstacles, SonarParams, sonar_scan
from cpt_sim.core.params import WorldParams
from cpt_sim.core.scoring import Scorer, ScoringParams
from cpt_sim.core.sensors import Readings
from cpt_sim.core.vehicle import VehicleState
from cpt_sim.core.verification import CameraTrigger, CameraTriggerParams, take_picture
from cpt_sim.core.world import World

__all__ = ["OBSTACLE_STREAM", "SimMission", "SimParams", "WorldTick"]

#: the obstacles' rng stream of a mission seed: its own, so obstacles never change the plume
OBSTACLE_STREAM = 8


@dataclass(frozen=True)
class SimParams:
    """Everything the world side of a mission needs.

    Attributes
    ----------
    world : the simulated world (flow, plume, vehicle, sensors, start = home).
    seed : mission seed (numpy SeedSequence entropy), >= 0.
    control_period : s between two control ticks (the sensors are published, the behaviors and the
        arbiter step and the guidance is applied once per period); 0.1 s = 10 Hz, the sensor rate.
    success_radius : m, scoring: success if declared within this distance of the true source
        (paper: 10 m; also the T_D start radius).
    t_max : s, scoring: T_max; no declaration by then = over_time (paper: 1000 s).
    arrival_radius : m, scoring by the references' rule: ``t_arrive_s`` is the first time within
        this distance of the true source (``ScoringParams.arrival_radius``).
    contact_threshold, contact_hold_s : the behaviors' detector (``behaviors.threshold``,
        ``behaviors.lambda_s``), for the mission's measure of time out of the plume
        (``t_no_contact_s``: no detection within the last ``contact_hold_s``, before the declaration).
    camera : the Source-Verification camera trigger.
    sonar : the forward sonar's geometry (used when there are obstacles).
    obstacles : rocks and kelp (``cpt_sim.core.obstacles.parse_obstacles``); empty = open water.
    """

    world: WorldParams = field(default_factory=WorldParams)
    seed: int = spec(1, lo=0, hi=2**32 - 1)
    control_period: float = spec(0.1, **CONTROL_PERIOD)
    success_radius: float = spec(10.0, lo=0.0, hi=1000.0, unit="m")
    t_max: float = spec(1000.0, lo=1.0, hi=1e6, unit="s")
    arrival_radius: float = spec(2.0, lo=0.0, hi=1000.0, unit="m")
    contact_threshold: float = spec(1.0, lo=-1e30, hi=1e30)
    contact_hold_s: float = spec(2.0, lo=0.0, hi=1e6, unit="s")
    camera: CameraTriggerParams = field(default_factory=CameraTriggerParams)
    sonar: SonarParams = field(default_factory=SonarParams)
    obstacles: Obstacles = field(default_factory=Obstacles)

    def __post_init__(self):
        check(self)

    @property
    def has_obstacles(self) -> bool:
        return bool(self.obstacles.rocks or self.obstacles.kelp)


class WorldTick(NamedTuple):
    """The world at control tick k, before the stack answers it (a NamedTuple, as VehicleState: one is
    made every tick, and a frozen dataclass's __init__ cost three times as much).

    Attributes
    ----------
    ns, t : ROS time of the tick, integer ns and s (= ``from_ns(ns)``, what a subscriber reads).
    readings : the sensors' sample-and-hold values (measured: what the stack sees).
    truth : the true vehicle state (scoring, sonar, camera).
    ranges : the sonar's ranges at the true pose, m (+inf = no return), or None without obstacles.
    picture : the Source-Verification frame if the camera fired at this tick, else None.
    """

    ns: int
    t: float
    readings: Readings
    truth: VehicleState
    ranges: np.ndarray | None
    picture: object | None


class SimMission:
    """One seeded mission's world side; see the module docstring for the loop."""

    def __init__(self, params: SimParams):
        self.p = params
        self.period = float(params.control_period)
        self.world = World(params.world, np.random.default_rng(params.seed))
        self.t0 = params.world.spin_up_s
        self.field = (ObstacleField(params.obstacles, np.random.default_rng([params.seed, OBSTACLE_STREAM]))
                      if params.has_obstacles else None)
        self.scorer = Scorer(ScoringParams(source=params.world.plume.source, success_radius=params.success_radius,
                                           t_max=params.t_max, t_hard=2.0 * params.t_max,
                                           flow_mean=params.world.flow.mean, arrival_radius=params.arrival_radius),
                             t0=self.t0)
        self.camera = CameraTrigger(params.camera)
        self.verified: bool | None = None
        self.lcdp_emitted: list[float] = []
        self._lcdp_near: list[bool] = []  # per LCDP: within success_radius of the true source
        self._t_hit: float | None = None  # the last detection (contact_threshold), ROS time
        self._no_contact: list[bool] = []  # per sensed tick (as _track_ns): no detection within contact_hold_s
        self.aborted: str | None = None
        # control ticks per behavior in control (the arbiter's choice), e.g. Avoid-Obstacle's share
        self.active_ticks: dict[str, int] = {}
        self._spun_up = False
        self._truth: VehicleState | None = None
        # the true track's length at every sensed tick (ns, m): path_m up to any report's stamp
        self._track_ns: list[int] = []
        self._track_m: list[float] = []
        self._last_xy: tuple[float, float] | None = None

    def spin_up(self) -> None:
        """The plume's warm-up (``world.spin_up_s``, vehicle frozen); once, before the first tick."""
        if not self._spun_up:
            self._spun_up = True
            self.world.spin_up()

    # -- tick k ---------------------------------------------------------------------------------------
    def sense(self) -> WorldTick:
        """Readings, truth, sonar and camera of this tick; scores the true position."""
        self.spin_up()
        ns = to_ns(self.t0 + self.world.t)
        t = from_ns(ns)
        truth = self.world.vehicle_state()
        self._truth = truth
        self.scorer.observe(t, truth.x, truth.y)
        self._track(ns, truth.x, truth.y)
        readings = self.world.readings()
        if readings.concentration > self.p.contact_threshold:
            self._t_hit = t
        self._no_contact.append(self._t_hit is None or t - self._t_hit > self.p.contact_hold_s)
        picture = None
        if self.camera.check(t, truth.x, truth.y, self.scorer.declaration):
            picture = take_picture(self.world, self.camera.p, self.p.seed)
        ranges = (sonar_scan(self.field.obstacles, truth.x, truth.y, truth.yaw, self.p.sonar)
                  if self.field is not None else None)
        return WorldTick(ns, t, readings, truth, ranges, picture)

    def finished(self, t: float) -> bool:
        """Nothing can change the result any more (complete, declared late, out of time, or aborted)."""
        return self.aborted is not None or self.scorer.finished(t)

    def advance(self, heading: float, speed: float, behavior: str | None = None) -> Motion | None:
        """Follow (heading rad, speed m/s) for one control period, then correct the move for rocks
        (blocked) and kelp (slowed, trapped); returns the obstacle correction (None in open water).

        ``behavior``: the layer the guidance came from, counted per tick (``active_ticks``)."""
        if behavior:
            self.active_ticks[behavior] = self.active_ticks.get(behavior, 0) + 1
        x0, y0 = (self._truth.x, self._truth.y) if self._truth is not None else (None, None)
        if x0 is None:
            st = self.world.vehicle_state()
            x0, y0 = st.x, st.y
        self.world.set_command(heading, speed)
        self.world.advance(self.period)
        self._truth = None
        if self.field is None:
            return None
        st = self.world.vehicle_state()
        m = self.field.constrain(x0, y0, st.x, st.y, st.yaw, self.period)
        if (m.x, m.y) != (st.x, st.y):
            self.world.correct_pose(m.x, m.y, (m.x - x0) / self.period, (m.y - y0) / self.period)
        return m

    def _track(self, ns: int, x: float, y: float) -> None:
        """Sum the true track between sensed ticks (what the vehicle really travelled)."""
        last = self._last_xy
        length = (self._track_m[-1] + math.hypot(x - last[0], y - last[1])) if last is not None else 0.0
        self._last_xy = (x, y)
        self._track_ns.append(ns)
        self._track_m.append(length)

    def path_at(self, t: float) -> float:
        """The true track's length (m) from the mission start to the last tick at or before ROS time t."""
        i = bisect.bisect_right(self._track_ns, to_ns(t))
        return self._track_m[i - 1] if i else 0.0

    # -- what the stack reports -------------------------------------------------------------------
    def declare(self, t: float, x: float, y: float) -> None:
        """A source declaration at ROS time t (the first one counts)."""
        if math.isfinite(x) and math.isfinite(y):
            self.scorer.declare(t, x, y)

    def complete(self, t: float) -> None:
        """The vehicle is home after declaring, at ROS time t."""
        self.scorer.complete(t)

    def abort(self, reason: str) -> None:
        """The stack aborted the mission (the geofence: carried out of the operating area); the first reason counts."""
        if self.aborted is None:
            self.aborted = str(reason)

    def lcdp(self, emitted_t: float, x: float = math.nan, y: float = math.nan) -> None:
        """An LCDP at (x, y), emitted at tick time ``emitted_t``; the mission JSON counts those up to
        the declaration (``lcdp_count``), and those within ``success_radius`` of the true source
        (``lcdp_near``)."""
        self.lcdp_emitted.append(float(emitted_t))
        sx, sy = self.p.world.plume.source
        self._lcdp_near.append(bool(math.hypot(x - sx, y - sy) <= self.p.success_radius))

    def verify(self, verified: bool) -> None:
        """Source-Verification's verdict on the picture."""
        self.verified = bool(verified)

    @property
    def collisions(self) -> int:
        return self.field.collisions if self.field is not None else 0

    def result(self, error: str | None = None) -> dict:
        """The fixed mission JSON keys plus detail keys (``path_m``, ``path_total_m``, ``verified``,
        ``collisions``; ``aborted`` with the reason and ``error`` only when there is one). An abort
        before any declaration is outcome "aborted"; a declaration made before the abort is scored as
        usual."""
        d = self.scorer.declaration
        limit = to_ns(d[0]) if d is not None else None
        counted = [limit is None or to_ns(e) <= limit for e in self.lcdp_emitted]
        out = self.scorer.result(sum(counted), self.p.seed)
        out["lcdp_near"] = sum(c and near for c, near in zip(counted, self._lcdp_near, strict=True))
        # time out of the plume: the ticks up to the declaration (or T_max) with no detection within
        # contact_hold_s; by the ticks' stamps, so it does not depend on when the declaration landed
        end = min(limit, to_ns(self.t0 + self.p.t_max)) if limit is not None else to_ns(self.t0 + self.p.t_max)
        n = bisect.bisect_right(self._track_ns, end)
        out["t_no_contact_s"] = sum(self._no_contact[:n]) * self.period
        out["t_search_s"] = n * self.period
        # the search path (GSL's search distance): the true track up to the declaration, or the whole
        # track if nothing was declared; the stamp lookup makes it independent of when a report lands
        last = from_ns(self._track_ns[-1]) if self._track_ns else self.t0
        out["path_m"] = self.path_at(d[0] if d is not None else last)
        done = self.scorer.t_complete
        out["path_total_m"] = self.path_at(done if done is not None else last)  # with the way home
        out["verified"] = self.verified
        out["active_ticks"] = dict(sorted(self.active_ticks.items()))
        out["collisions"] = self.collisions
        if self.aborted is not None:
            out["aborted"] = self.aborted
            if out["declared"] is None:  # not "over_time": the mission ended before T_max
                out["outcome"] = "aborted"
        if error:
            out["error"] = error
        return out
