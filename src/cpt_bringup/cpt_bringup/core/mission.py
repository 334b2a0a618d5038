"""The in-process mission runner: world + behaviors + arbiter + declarator in one loop.

One control tick k (period ``mission.control_period``), in the order the ROS graph follows in
lockstep, so both give the same result for the same scenario and seed:

1. the simulator's sensor readings at t_k become one ``Sensing``;
2. every behavior steps on it (each answers: a command or inactive);
3. an LCDP that Maintain-Plume emitted goes to the declarator; a declaration reaches the
   Declare-Source layer for the *next* tick (in the graph it travels over /cpt/declared_source);
4. the arbiter picks the highest-priority active command, which the vehicle follows to t_{k+1}.

Scoring follows Li et al. Sec. IV: success = declared within ``success_radius`` (10 m) of the
true source by T_max; spurious = declared farther; over_time = no declaration by T_max. T_D runs
from the first time the (true) vehicle is within 10 m of the source to the declaration; T_T from
the start to the return home.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from cpt_behaviors.core.arbiter import Arbiter, ArbiterParams
from cpt_behaviors.core.declare_source import DeclareSource
from cpt_behaviors.core.find_plume import FindPlume
from cpt_behaviors.core.maintain_plume import MaintainPlume
from cpt_behaviors.core.reacquire_plume import ReacquirePlume
from cpt_behaviors.core.types import Sensing
from cpt_bringup.core import params as P
from cpt_declare.core.methods import make_declarator
from cpt_sim.core.world import World

#: behaviors of the in-process runner, low -> high priority (the arbiter's default order)
BEHAVIORS = ("find_plume", "maintain_plume", "reacquire_plume", "declare_source")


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

    def __init__(self, scenario: dict, seed: int, trace: bool = False):
        self.scenario = scenario
        self.seed = int(seed)
        m = scenario["mission"]
        self.period = float(m["control_period"])
        self.t_max = float(scenario["t_max"])
        # the return home may run past T_max (the paper fails a mission only for a late declaration)
        self.t_hard = 2.0 * self.t_max
        self.success_radius = float(m["success_radius"])
        self.source = tuple(scenario["source"])
        rng = np.random.default_rng(self.seed)
        self.world = World(P.world_params(scenario), rng)
        bp = P.behavior_params(scenario)
        self.find = FindPlume(bp["find_plume"])
        self.maintain = MaintainPlume(bp["maintain_plume"])
        self.reacquire = ReacquirePlume(bp["reacquire_plume"])
        self.declare_layer = DeclareSource(bp["declare_source"])
        self.arbiter = Arbiter(ArbiterParams.from_order(BEHAVIORS))
        self.declarator = make_declarator(scenario["declare"]["method"], P.declare_params(scenario))
        self.trace = Trace() if trace else None
        self.lcdp_count = 0
        self.t_first_within: float | None = None
        self.declaration = None
        self.t_complete: float | None = None
        self.done = False
        self.world.spin_up()

    def sensing(self) -> Sensing:
        r = self.world.readings()
        return Sensing(t=r.t, x=r.x, y=r.y, yaw=r.yaw, flow_u=r.flow_u, flow_v=r.flow_v,
                       concentration=r.concentration)

    def tick(self) -> bool:
        """One control tick; returns False once the mission has ended."""
        if self.done:
            return False
        s = self.sensing()
        t = s.t
        truth = self.world.vehicle_state()
        if self.t_first_within is None and math.hypot(truth.x - self.source[0], truth.y - self.source[1]) \
                <= self.success_radius:
            self.t_first_within = t
        commands = [self.find.step(s), self.maintain.step(s), self.reacquire.step(s), self.declare_layer.step(s)]
        if self.declare_layer.mission_complete:
            self.t_complete = t
            self.done = True
            return False
        lcdp = self.maintain.pop_lcdp()
        new_declaration = None
        if lcdp is not None and self.declaration is None:
            self.lcdp_count += 1
            if self.trace is not None:
                self.trace.lcdps.append((lcdp.t_last, lcdp.x, lcdp.y))
            new_declaration = self.declarator.add_lcdp(lcdp)
        result = self.arbiter.step(t, commands, yaw=s.yaw)
        if self.trace is not None:
            self.trace.t.append(t)
            self.trace.x.append(truth.x)
            self.trace.y.append(truth.y)
            self.trace.active.append(result.active_behavior)
        if new_declaration is not None:
            self.declaration = new_declaration
            self.declare_layer.on_declared(new_declaration.x, new_declaration.y)
        if (self.declaration is None and t >= self.t_max) or t >= self.t_hard:
            self.done = True
            return False
        self.world.set_command(result.command.heading, result.command.speed)
        self.world.advance(self.period)
        return True

    def run(self) -> dict:
        while self.tick():
            pass
        return self.result()

    def result(self) -> dict:
        """The fixed mission JSON keys (DESIGN.md) plus detail keys used by Monte Carlo."""
        d = self.declaration
        sx, sy = self.source
        out = {"outcome": "over_time", "declared": None, "error_m": None, "t_declare_s": None, "t_d_s": None,
               "t_mission_s": self.t_complete, "lcdp_count": self.lcdp_count, "seed": self.seed,
               "dx_m": None, "dy_m": None, "downflow_m": None, "method": self.scenario["declare"]["method"]}
        if d is not None and d.t <= self.t_max:
            err = math.hypot(d.x - sx, d.y - sy)
            mu, mv = self.scenario["flow"]["mean"]
            norm = math.hypot(mu, mv) or 1.0
            out.update(
                outcome="success" if err <= self.success_radius else "spurious",
                declared=[d.x, d.y], error_m=err, t_declare_s=d.t,
                t_d_s=(d.t - self.t_first_within) if self.t_first_within is not None else None,
                dx_m=d.x - sx, dy_m=d.y - sy, downflow_m=((d.x - sx) * mu + (d.y - sy) * mv) / norm,
            )
        return out


def run_mission(scenario: dict, seed: int) -> dict:
    """Run one mission to its end and return the mission JSON dict."""
    return Mission(scenario, seed).run()
