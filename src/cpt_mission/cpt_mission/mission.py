"""The in-process mission runner: the world side (``cpt_sim.core.pipeline``) + the scenario's layers + the arbiter.

The runner's tick is generated from the layers' declarations (``INPUTS``/``OUTPUTS`` of each core, in
the registry's priority order), the same declarations the nodes' lockstep gate follows, so the
runner and the ROS graph run one pipeline. One control tick k (period ``mission.control_period``):

1. the world side senses t_k (readings, truth, sonar, the camera if it fires; scores the position);
2. every layer steps on the tick's Sensing and its other offset-0 inputs (e.g. the sonar scan);
3. outputs are routed in priority order: an LCDP reaches the layers that consume it as an event
   (Declare-Source: the declaration steers from the next tick on) and the world side (the LCDP
   count); a declaration, the mission's completion and a geofence abort reach the world side;
4. the arbiter picks the highest-priority active command;
5. offset -1 inputs are handed over for tick k+1 (Avoid-Obstacle: the lower layers' wish, then the
   guidance);
6. the world follows the guidance to t_{k+1} and corrects the move for obstacles.

Scoring follows Li et al. Sec. IV (``cpt_sim.core.scoring``).

A *pilot* (``Mission(..., pilot=f)``) takes the place of steps 2-5: the world follows
``f(sensing)``'s (heading, speed) and nothing declares. It is how an outside decision-maker, a
Gymnasium agent (``cpt_gym``) or a test's fixed action sequence, drives this same world side; the
mission then ends at T_max and reports the references' rule (``t_arrive_s``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from cpt_behaviors.core.arbiter import Arbiter, ArbiterParams
from cpt_behaviors.core.avoid_obstacle import SonarScan
from cpt_mission import params as P
from cpt_mission.layers import declare_method, layers_for
from cpt_ros.blas import one_blas_thread
from cpt_ros.types import Command, Sensing, lower_wish
from cpt_ros.wire import scan_over_wire, sensing_over_wire
from cpt_sim.core.pipeline import SimMission, WorldTick

#: an outside decision-maker: the tick's Sensing -> (heading rad ENU, speed m/s) the world follows
Pilot = Callable[[Sensing], tuple[float, float]]
#: the name a pilot's ticks are counted under (``active_ticks``, the trace)
PILOT = "pilot"


def sensing(tick: WorldTick) -> Sensing:
    """What every layer (and a pilot) sees at this tick: the readings as they cross the wire."""
    r = tick.readings
    return sensing_over_wire(tick.t, r.x, r.y, r.yaw, r.flow_u, r.flow_v, r.concentration)


@dataclass
class Trace:
    """Per-tick record for plots: true track, active behavior, and the LCDPs as they came."""

    t: list[float] = field(default_factory=list)
    x: list[float] = field(default_factory=list)
    y: list[float] = field(default_factory=list)
    active: list[str] = field(default_factory=list)
    lcdps: list[tuple[float, float, float]] = field(default_factory=list)


class Mission:
    """One seeded mission; ``tick()`` advances one control period, ``result()`` scores it."""

    def __init__(self, scenario: dict, seed: int, trace: bool = False, pilot: Pilot | None = None):
        one_blas_thread()  # a mission is one process's serial work (cpt_ros.blas)
        self.scenario = scenario
        self.seed = int(seed)
        self.sim = SimMission(P.sim_params(scenario, self.seed))
        self.world = self.sim.world
        self.t0 = self.sim.t0
        self.period = self.sim.period
        self.sonar = self.sim.p.sonar
        self.pilot = pilot
        self.layer_specs = layers_for(scenario) if pilot is None else ()
        self.layers = tuple(la.name for la in self.layer_specs)
        self.cores = {la.name: la.build(scenario) for la in self.layer_specs}
        self.arbiter = Arbiter(ArbiterParams.from_order(self.layers))
        self._plan()
        self.trace = Trace() if trace else None
        self.done = False
        self.sim.spin_up()

    def _plan(self) -> None:
        """The tick generated from the layers' declarations, once: bound methods and input names, so
        a tick costs no introspection (the runner steps ~10^4 ticks a mission)."""
        specs = self.layer_specs
        self._steps = []  # (step, names of its offset-0 inputs besides sensing)
        self._after = []  # (notify, what: "wanted" | "command", k = its index)
        for k, la in enumerate(specs):
            core = self.cores[la.name]
            self._steps.append((core.step, tuple(i.name for i in la.inputs if i.offset == 0 and i.name != "sensing")))
            self._after += [(getattr(core, f"notify_{i.name}"), i.name, k) for i in la.inputs
                            if i.offset == -1 and i.every_tick]
        self._needs_scan = any(n == "scan" for _, names in self._steps for n in names)
        consumers = {out: [getattr(self.cores[la.name], f"notify_{out}") for la in specs
                           if any(i.name == out and i.offset == -1 and not i.every_tick for i in la.inputs)]
                     for la0 in specs for out in la0.outputs}
        self._outputs = [(out, getattr(self.cores[la.name], f"pop_{out}"), consumers[out])
                         for la in specs for out in la.outputs]

    # -- the inputs a layer can declare ---------------------------------------------------------------
    def _scan(self, tick: WorldTick) -> SonarScan | None:
        """The sonar as the avoid node reads it: LaserScan's float32 fields."""
        if tick.ranges is None:
            return None
        s = self.sonar
        return SonarScan(*scan_over_wire(s.angle_min, s.angle_increment, tick.ranges.tolist(), s.range_max))

    def tick(self) -> bool:
        """One control tick; returns False once the mission has ended."""
        if self.done:
            return False
        tick = self.sim.sense()
        s = sensing(tick)
        if self.pilot is not None:
            heading, speed = self.pilot(s)
            active = PILOT
        else:
            heading, speed, active = self._stack(tick, s)
        if self.trace is not None:
            self.trace.t.append(tick.t)
            self.trace.x.append(tick.truth.x)
            self.trace.y.append(tick.truth.y)
            self.trace.active.append(active)
        if self.sim.finished(tick.t):
            self.done = True
            return False
        self.sim.advance(heading, speed, active)
        return True

    def _stack(self, tick: WorldTick, s: Sensing) -> tuple[float, float, str]:
        """Steps 2-5 of the tick: the layers, their outputs, the arbiter, the offset -1 hand-over;
        the guidance (heading, speed) and the layer it came from."""
        if tick.picture is not None:
            self.verify_source(tick.picture)
        now = {"scan": self._scan(tick)} if self._needs_scan else {}
        commands: list[Command] = [step(s, **{n: now[n] for n in names}) if names else step(s)
                                   for step, names in self._steps]
        self._route_outputs(tick.t)
        result = self.arbiter.step(tick.t, commands, yaw=s.yaw)
        for notify, what, k in self._after:
            notify(lower_wish(commands[:k], self.layers[:k]) if what == "wanted" else result.command)
        return result.command.heading, result.command.speed, result.active_behavior

    def _route_outputs(self, t: float) -> None:
        """Each layer's outputs of this tick, low -> high priority: to the layers that consume them
        (events, with the tick time) and to the world side (LCDP count, declaration, completion)."""
        for out, pop, consumers in self._outputs:
            value = pop()
            if value is None:
                continue
            if out == "lcdp":
                if self.sim.scorer.declaration is not None:
                    continue  # after the declaration LCDPs change nothing (the declarator ignores them)
                self.sim.lcdp(t, value.x, value.y)
                if self.trace is not None:
                    self.trace.lcdps.append((value.t_last, value.x, value.y))
            elif out == "declaration":
                self.sim.declare(value.t, value.x, value.y)
            elif out == "mission_complete":
                self.sim.complete(value)
            elif out == "abort":
                self.sim.abort(value)
            for notify in consumers:
                notify(t, value)

    def verify_source(self, picture) -> None:
        """Source-Verification at the declared point (Sec. V): one frame, the fuzzy verdict."""
        from cpt_vision.core.verify import verify

        self.sim.verify(verify(picture.image).verified)

    @property
    def field(self):
        return self.sim.field

    def run(self) -> dict:
        while self.tick():
            pass
        return self.result()

    def result(self) -> dict:
        """The fixed mission JSON keys plus detail keys used by Monte Carlo."""
        out = self.sim.result()
        out["method"] = declare_method(self.scenario) if self.pilot is None else None
        out["strategy"] = self.scenario.get("strategy", "paper") if self.pilot is None else PILOT
        return out


def run_mission(scenario: dict, seed: int) -> dict:
    """Run one mission to its end and return the mission JSON dict."""
    return Mission(scenario, seed).run()
