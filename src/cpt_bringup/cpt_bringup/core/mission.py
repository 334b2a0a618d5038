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

from dataclasses import dataclass, field

import numpy as np

from cpt_behaviors.core.arbiter import Arbiter, ArbiterParams
from cpt_behaviors.core.avoid_obstacle import AvoidObstacle, SonarScan, lower_wish
from cpt_behaviors.core.declare_source import DeclareSource
from cpt_behaviors.core.find_plume import FindPlume
from cpt_behaviors.core.maintain_plume import MaintainPlume
from cpt_behaviors.core.plume_map import PlumeMapBehavior
from cpt_behaviors.core.reacquire_plume import ReacquirePlume
from cpt_behaviors.core.types import Sensing
from cpt_behaviors.core.wire import scan_over_wire, sensing_over_wire
from cpt_bringup.core import params as P
from cpt_declare.core.methods import make_declarator
from cpt_sim.core.obstacles import ObstacleField, sonar_scan
from cpt_sim.core.scoring import Scorer
from cpt_sim.core.verification import CameraTrigger, take_picture
from cpt_sim.core.world import World

#: behaviors of the paper scenario, low -> high priority (the arbiter's order); a scenario may add
#: plume_map (behaviors.plume_map.enabled) and avoid_obstacle (obstacles present): P.behaviors_for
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
    """One seeded mission; ``tick()`` advances one control period, ``result()`` scores it.

    Times: the simulator's clock starts with the plume spin-up, so mission time 0 is ROS time
    ``t0 = plume.spin_up_s`` (what the graph's /clock shows); results are relative to t0.
    """

    def __init__(self, scenario: dict, seed: int, trace: bool = False):
        self.scenario = scenario
        self.seed = int(seed)
        self.period = float(scenario["mission"]["control_period"])
        rng = np.random.default_rng(self.seed)
        wp = P.world_params(scenario)
        self.world = World(wp, rng)
        self.t0 = wp.spin_up_s
        bp = P.behavior_params(scenario)
        self.find = FindPlume(bp["find_plume"])
        self.maintain = MaintainPlume(bp["maintain_plume"])
        self.reacquire = ReacquirePlume(bp["reacquire_plume"])
        self.declare_layer = DeclareSource(bp["declare_source"])
        self.layers = P.behaviors_for(scenario)
        self.plume_map = PlumeMapBehavior(bp["plume_map"]) if "plume_map" in self.layers else None
        self.avoid = AvoidObstacle(bp["avoid_obstacle"]) if "avoid_obstacle" in self.layers else None
        self.field = None
        if scenario["obstacles"]:
            # its own stream, so obstacles never change the plume of the same seed
            self.field = ObstacleField(P.obstacles(scenario), np.random.default_rng([self.seed, 8]))
            self.sonar = P.sonar_params(scenario)
        self.arbiter = Arbiter(ArbiterParams.from_order(self.layers))
        self.declarator = make_declarator(scenario["declare"]["method"], P.declare_params(scenario))
        self.scorer = Scorer(P.scoring_params(scenario), t0=self.t0)
        self.camera = CameraTrigger(P.camera_params(scenario))
        self.verified: bool | None = None
        self.trace = Trace() if trace else None
        self.lcdp_count = 0
        self.declaration = None
        self.done = False
        self.world.spin_up()

    def sensing(self) -> Sensing:
        """This tick's readings, converted exactly as a behavior node converts the messages."""
        r = self.world.readings()
        return sensing_over_wire(self.t0 + r.t, r.x, r.y, r.yaw, r.flow_u, r.flow_v, r.concentration)

    def tick(self) -> bool:
        """One control tick; returns False once the mission has ended."""
        if self.done:
            return False
        s = self.sensing()
        t = s.t
        truth = self.world.vehicle_state()
        self.scorer.observe(t, truth.x, truth.y)
        if self.camera.check(t, truth.x, truth.y, self.scorer.declaration):
            self.verify_source()
        commands = [self.find.step(s), self.maintain.step(s), self.reacquire.step(s), self.declare_layer.step(s)]
        if self.plume_map is not None:
            commands.append(self.plume_map.step(s))
        if self.avoid is not None:
            ranges = sonar_scan(self.field.obstacles, truth.x, truth.y, truth.yaw, self.sonar)
            # as the node reads /sonar/ranges: LaserScan's float32 fields
            scan = SonarScan(*scan_over_wire(self.sonar.angle_min, self.sonar.angle_increment, ranges.tolist(),
                                             self.sonar.range_max))
            commands.append(self.avoid.step(s, scan))
        if self.declare_layer.mission_complete:
            self.scorer.complete(t)
        lcdp = self.maintain.pop_lcdp()
        new_declaration = None
        if lcdp is not None and self.declaration is None:
            self.lcdp_count += 1
            if self.trace is not None:
                self.trace.lcdps.append((lcdp.t_last, lcdp.x, lcdp.y))
            new_declaration = self.declarator.add_lcdp(lcdp, t=t)
        result = self.arbiter.step(t, commands, yaw=s.yaw)
        if self.avoid is not None:
            # the lower layers' wish (their highest active command), so Avoid-Obstacle steers relative
            # to what they want now, not to what they wanted when it took over
            self.avoid.notify_wanted(lower_wish(commands[:-1], self.layers))
            self.avoid.notify_command(result.command)
        if self.trace is not None:
            self.trace.t.append(t)
            self.trace.x.append(truth.x)
            self.trace.y.append(truth.y)
            self.trace.active.append(result.active_behavior)
        if new_declaration is not None:
            # reaches the Declare-Source layer next tick, as over /cpt/declared_source in the graph
            self.declaration = new_declaration
            self.scorer.declare(new_declaration.t, new_declaration.x, new_declaration.y)
            self.declare_layer.on_declared(new_declaration.x, new_declaration.y)
        if self.scorer.finished(t):
            self.done = True
            return False
        self.world.set_command(result.command.heading, result.command.speed)
        self.world.advance(self.period)
        if self.field is not None:
            self.apply_obstacles(truth.x, truth.y)
        return True

    def apply_obstacles(self, x0: float, y0: float) -> None:
        """Rocks block and kelp slows/traps the move of the last tick (a per-tick correction)."""
        st = self.world.vehicle_state()
        m = self.field.constrain(x0, y0, st.x, st.y, st.yaw, self.period)
        if (m.x, m.y) != (st.x, st.y):
            self.world.correct_pose(m.x, m.y, (m.x - x0) / self.period, (m.y - y0) / self.period)

    def verify_source(self) -> None:
        """Source-Verification at the declared point (Sec. V): one frame, the fuzzy verdict."""
        from cpt_vision.core.verify import verify

        frame = take_picture(self.world, self.camera.p, self.seed)
        self.verified = bool(verify(frame.image).verified)

    def run(self) -> dict:
        while self.tick():
            pass
        return self.result()

    def result(self) -> dict:
        """The fixed mission JSON keys (DESIGN.md) plus detail keys used by Monte Carlo."""
        out = self.scorer.result(self.lcdp_count, self.seed)
        out["method"] = self.scenario["declare"]["method"]
        out["verified"] = self.verified
        out["collisions"] = self.field.collisions if self.field is not None else 0
        return out


def run_mission(scenario: dict, seed: int) -> dict:
    """Run one mission to its end and return the mission JSON dict."""
    return Mission(scenario, seed).run()
