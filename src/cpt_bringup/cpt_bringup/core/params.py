"""Scenario dict -> the frozen parameter dataclasses of the cores (sim, behaviors, declarators).

The single place where scenario keys meet core fields, used by the in-process runner and by
the graph launcher (which writes the same values into each node's params file).
"""

from __future__ import annotations

import dataclasses
import math

from cpt_behaviors.core.avoid_obstacle import AvoidObstacleParams
from cpt_behaviors.core.declare_source import DeclareSourceParams
from cpt_behaviors.core.find_plume import FindPlumeParams
from cpt_behaviors.core.maintain_plume import MaintainPlumeParams
from cpt_behaviors.core.plume_map import PlumeMapBehaviorParams, PlumeMapParams
from cpt_behaviors.core.reacquire_plume import ReacquirePlumeParams
from cpt_behaviors.core.types import DetectionParams
from cpt_declare.core.methods import DeclareParams
from cpt_sim.core.params import AreaParams, FlowParams, PlumeParams, SensorParams, VehicleParams, WorldParams
from cpt_sim.core.scoring import ScoringParams
from cpt_sim.core.verification import CameraTriggerParams


def _pair(v) -> tuple[float, float]:
    return (float(v[0]), float(v[1]))


def world_params(s: dict) -> WorldParams:
    f, pl, v, se = s["flow"], s["plume"], s["vehicle"], s["sensors"]
    return WorldParams(
        area=AreaParams(x=_pair(s["area"]["x"]), y=_pair(s["area"]["y"])),
        flow=FlowParams(mean=_pair(f["mean"]), K_x=f["K"], K_y=f["K"], grid_spacing=f["grid_spacing"], meander=f["meander"],
                        update_period=f["update_period"]),
        plume=PlumeParams(source=_pair(s["source"]), release_rate=pl["release_rate"], sigma=pl["sigma"],
                          r0_sq=pl["r0_sq"], gamma=pl["gamma"], q=pl["q"]),
        vehicle=VehicleParams(speed_mode=v["speed_mode"], max_speed=v["max_speed"], max_turn_rate=v["max_turn_rate"]),
        sensors=SensorParams(
            fluorometer_rate=se["fluorometer"]["rate"], fluorometer_noise_std=se["fluorometer"]["noise_std"],
            current_rate=se["current"]["rate"], current_noise_std=se["current"]["noise_std"],
            nav_rate=se["nav"]["rate"], nav_noise_std=se["nav"]["noise_std"],
        ),
        start=_pair(s["home"]),
        spin_up_s=pl["spin_up_s"],
    )


def _fill(cls, values: dict, **extra):
    names = {f.name for f in dataclasses.fields(cls)}
    kw = {k: (tuple(v) if isinstance(v, list) else v) for k, v in values.items() if k in names}
    kw.update(extra)
    return cls(**kw)


def detection_params(s: dict) -> DetectionParams:
    b = s["behaviors"]
    return DetectionParams(threshold=b["threshold"], lambda_s=b["lambda_s"])


def behavior_params(s: dict) -> dict:
    """Params of each behavior core, keyed by behavior name."""
    b = s["behaviors"]
    det = detection_params(s)
    (x0, x1), (y0, y1) = s["area"]["x"], s["area"]["y"]
    pm = b["plume_map"]
    return {
        "plume_map": _fill(PlumeMapBehaviorParams, pm, detection=det,
                           map=_fill(PlumeMapParams, pm, x_min=x0, x_max=x1, y_min=y0, y_max=y1),
                           reacquire_max_duration=b["reacquire_plume"]["max_duration"]),
        # the path prediction turns as the vehicle does: its maximum yaw rate, not a copy of it
        "avoid_obstacle": _fill(AvoidObstacleParams, b["avoid_obstacle"],
                                speed_over_ground=s["vehicle"]["speed_mode"] == "ground",
                                turn_rate=s["vehicle"]["max_turn_rate"]),
        "find_plume": _fill(FindPlumeParams, b["find_plume"], x_min=x0, x_max=x1, y_min=y0, y_max=y1),
        "maintain_plume": _fill(MaintainPlumeParams, b["maintain_plume"], detection=det),
        "reacquire_plume": _fill(ReacquirePlumeParams, b["reacquire_plume"], detection=det),
        "declare_source": _fill(DeclareSourceParams, b["declare_source"], home_x=s["home"][0], home_y=s["home"][1],
                                visit_declared=s["mission"]["visit_declared"],
                                home_radius=s["mission"]["home_radius"]),
    }


def declare_params(s: dict) -> DeclareParams:
    return _fill(DeclareParams, s["declare"])


def scoring_params(s: dict) -> ScoringParams:
    t_max = float(s["t_max"])
    return ScoringParams(source=_pair(s["source"]), success_radius=s["mission"]["success_radius"], t_max=t_max,
                         t_hard=2.0 * t_max, flow_mean=_pair(s["flow"]["mean"]))


def flatten(instance, prefix: str = "") -> dict:
    """A params dataclass as nested ROS-parameter dicts (the mirror of the nodes' declare_dataclass).

    None and non-finite values are left out (the node then keeps the dataclass default, which must
    be the same value); tuples become lists of floats.
    """
    out: dict = {}
    for f in dataclasses.fields(instance):
        v = getattr(instance, f.name)
        if dataclasses.is_dataclass(v):
            out[f.name] = flatten(v)
            continue
        if v is None or (isinstance(v, float) and not math.isfinite(v)):
            default = f.default if f.default is not dataclasses.MISSING else None
            if not (v is default or (isinstance(v, float) and isinstance(default, float) and v == default)):
                raise ValueError(f"{prefix}{f.name}={v!r} cannot be passed as a ROS parameter")
            continue
        if isinstance(v, tuple):
            v = [float(x) for x in v]
        out[f.name] = v
    return out


def camera_params(s: dict) -> CameraTriggerParams:
    c = s["camera"]
    return CameraTriggerParams(enabled=bool(s["mission"]["visit_declared"]), trigger_radius=c["trigger_radius"],
                               settle_s=c["settle_s"], turbidity=c["turbidity"])


def behaviors_for(s: dict) -> tuple[str, ...]:
    """The behavior layers of this scenario, low -> high priority (the arbiter's inputs)."""
    names = ["find_plume", "maintain_plume", "reacquire_plume"]
    if s["behaviors"]["plume_map"]["enabled"]:
        names.append("plume_map")
    names.append("declare_source")
    if s["obstacles"]:
        names.append("avoid_obstacle")
    return tuple(names)


def obstacles(s: dict):
    from cpt_sim.core.obstacles import parse_obstacles

    return parse_obstacles(s["obstacles"])


def sonar_params(s: dict):
    from cpt_sim.core.obstacles import SonarParams

    return _fill(SonarParams, s["sensors"]["sonar"])
