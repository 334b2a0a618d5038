"""Scenario dict -> the frozen parameter dataclasses of the cores (sim, behaviors, declarators).

The single place where scenario keys meet core fields, used by the in-process runner, by the
graph launcher (which writes the same values into each node's params file) and by the scenario
validator: :func:`targets` says which dataclass fields a scenario key lands in, so a value is
checked against that field's bounds (``cpt_ros.fields``) and an error raised by a dataclass is
reported under the scenario key it came from (:func:`scenario_key`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

from cpt_behaviors.core.avoid_obstacle import AvoidObstacleParams
from cpt_behaviors.core.declare_source import DeclareSourceParams
from cpt_behaviors.core.find_plume import FindPlumeParams
from cpt_behaviors.core.geofence import GeofenceParams
from cpt_behaviors.core.maintain_plume import MaintainPlumeParams
from cpt_behaviors.core.plume_map import PlumeMapBehaviorParams, PlumeMapParams
from cpt_behaviors.core.reacquire_plume import ReacquirePlumeParams
from cpt_behaviors.core.types import DetectionParams
from cpt_declare.core.layer import DeclareSourceLayerParams
from cpt_declare.core.methods import DeclareParams
from cpt_mission.plugins import PluginError, layer_plugins
from cpt_mission.strategies import STRATEGIES
from cpt_peers.core.encounter import EncounterParams
from cpt_peers.core.infotaxis import InfotaxisParams
from cpt_peers.core.particle_filter import ParticleFilterParams
from cpt_peers.core.surge_cast import SurgeCastDeclare, SurgeCastParams
from cpt_peers.core.surge_spiral import SurgeSpiralDeclare, SurgeSpiralParams
from cpt_ros.fields import FieldSpec, field_spec
from cpt_ros.types import SCENARIO_SENSOR, IoParams
from cpt_sim.core.obstacles import Obstacles, SonarParams, parse_obstacles
from cpt_sim.core.params import AreaParams, FlowParams, PlumeParams, SensorParams, VehicleParams, WorldParams
from cpt_sim.core.pipeline import SimParams
from cpt_sim.core.scoring import ScoringParams
from cpt_sim.core.verification import CameraTriggerParams

#: scenario sections whose keys are fields of the same name (the rule ``_fill`` applies), in order
SECTIONS: dict[str, tuple[type, ...]] = {
    "flow.": (FlowParams,),
    "plume.": (PlumeParams,),
    "vehicle.": (VehicleParams,),
    "sensors.sonar.": (SonarParams,),
    "behaviors.find_plume.": (FindPlumeParams,),
    "behaviors.maintain_plume.": (MaintainPlumeParams,),
    "behaviors.reacquire_plume.": (ReacquirePlumeParams,),
    "behaviors.plume_map.": (PlumeMapParams, PlumeMapBehaviorParams),
    "behaviors.avoid_obstacle.": (AvoidObstacleParams,),
    "behaviors.declare_source.": (DeclareSourceLayerParams,),
    "behaviors.geofence.": (GeofenceParams,),
    "behaviors.surge_cast.": (SurgeCastParams,),
    "behaviors.surge_cast.declare.": (SurgeCastDeclare,),
    "behaviors.surge_spiral.": (SurgeSpiralParams,),
    "behaviors.surge_spiral.declare.": (SurgeSpiralDeclare,),
    "behaviors.infotaxis.": (InfotaxisParams, EncounterParams),
    "behaviors.particle_filter.": (ParticleFilterParams, EncounterParams),
    "declare.": (DeclareParams,),
    "camera.": (CameraTriggerParams,),
}
#: a layer plugin's block is its params dataclass (``plugin_block``); a clash with a built-in's is
#: reported by ``cpt_mission.layers``
for _lp in layer_plugins():
    SECTIONS.setdefault(f"behaviors.{_lp.name}.", (_lp.params,))
    if _lp.declare is not None:
        SECTIONS.setdefault(f"behaviors.{_lp.name}.declare.", (_lp.declare,))

_SENSORS = tuple((f"sensors.{s}.{k}", ((SensorParams, f"{s}_{k}"),))
                 for s in ("fluorometer", "current", "nav") for k in ("rate", "noise_std"))
#: a sensor's rate is also what the nodes expect of the vehicle's sensor (its default maximum age)
_RATES = tuple((f"sensors.{s}.rate", ((SensorParams, f"{s}_rate"), (IoParams, f"{io}_rate")))
               for io, s in SCENARIO_SENSOR.items())
#: how the nodes read a vehicle's sensors (``cpt_ros.types.IoParams``; the simulator's graph always
#: uses cpt's own types and units)
_IO = {"sensors.fluorometer.msg_type": ((IoParams, "fluorometer_type"),),
       "sensors.fluorometer.offset": ((IoParams, "fluorometer_offset"),),
       "sensors.fluorometer.gain": ((IoParams, "fluorometer_gain"),),
       "sensors.current.msg_type": ((IoParams, "current_type"),),
       "sensors.nav.msg_type": ((IoParams, "nav_type"),),
       **{f"sensors.max_age.{s}": ((IoParams, f"{s}_max_age"),) for s in ("odom", "current", "fluorometer")}}

#: scenario keys whose fields are named otherwise or are several; the first field checks the value,
#: the others are filled from it by the builders below
KEYS: dict[str, tuple[tuple[type, str], ...]] = {
    "area.x": ((AreaParams, "x"), (FindPlumeParams, "x_min"), (FindPlumeParams, "x_max"),
               (PlumeMapParams, "x_min"), (PlumeMapParams, "x_max"), (GeofenceParams, "x_min"),
               (GeofenceParams, "x_max")),
    "area.y": ((AreaParams, "y"), (FindPlumeParams, "y_min"), (FindPlumeParams, "y_max"),
               (PlumeMapParams, "y_min"), (PlumeMapParams, "y_max"), (GeofenceParams, "y_min"),
               (GeofenceParams, "y_max")),
    "source": ((PlumeParams, "source"), (ScoringParams, "source")),
    "home": ((WorldParams, "start"), (DeclareSourceLayerParams, "home_x"), (DeclareSourceLayerParams, "home_y")),
    "t_max": ((ScoringParams, "t_max"), (ScoringParams, "t_hard")),
    "flow.mean": ((FlowParams, "mean"), (ScoringParams, "flow_mean")),
    "flow.K": ((FlowParams, "K_x"), (FlowParams, "K_y")),
    "plume.spin_up_s": ((WorldParams, "spin_up_s"),),
    "vehicle.speed_mode": ((VehicleParams, "speed_mode"), (AvoidObstacleParams, "speed_over_ground"),
                           (DeclareSourceLayerParams, "speed_over_ground"), (GeofenceParams, "speed_over_ground")),
    "vehicle.max_speed": ((VehicleParams, "max_speed"), (DeclareSourceLayerParams, "max_speed"),
                          (GeofenceParams, "max_speed")),
    "vehicle.max_turn_rate": ((VehicleParams, "max_turn_rate"), (AvoidObstacleParams, "turn_rate")),
    **dict(_SENSORS),
    **dict(_RATES),
    **_IO,
    "behaviors.threshold": ((DetectionParams, "threshold"), (SimParams, "contact_threshold")),
    "behaviors.lambda_s": ((DetectionParams, "lambda_s"), (SimParams, "contact_hold_s")),
    "behaviors.reacquire_plume.max_duration": ((ReacquirePlumeParams, "max_duration"),
                                               (PlumeMapBehaviorParams, "reacquire_max_duration")),
    "mission.control_period": ((SimParams, "control_period"), (IoParams, "control_period")),
    "mission.success_radius": ((ScoringParams, "success_radius"),),
    "mission.arrival_radius": ((ScoringParams, "arrival_radius"), (SimParams, "arrival_radius")),
    "mission.home_radius": ((DeclareSourceLayerParams, "home_radius"),),
    "mission.visit_declared": ((DeclareSourceLayerParams, "visit_declared"), (CameraTriggerParams, "enabled")),
}

#: scenario keys that configure the graph, not a core field: their own spec
BARE: dict[str, FieldSpec] = {
    "behaviors.plume_map.enabled": FieldSpec(kind="bool"),
    "behaviors.geofence.enabled": FieldSpec(kind="bool", optional=True),  # null: on for a vehicle only
    # which layers run: a strategy's name
    "strategy": FieldSpec(kind="str", choices=tuple(STRATEGIES)),
    # the arbiter's per-input timeout in the graph (the runner's inputs are all of the tick)
    "mission.command_timeout": FieldSpec(kind="float", lo=0.0, strict=True, hi=1e6, unit="s"),
}

#: scenario keys whose value is free-form (checked by their own parser)
FREE_FORM = frozenset({"obstacles"})


def targets(key: str) -> tuple[tuple[type, str], ...]:
    """The (dataclass, field) pairs the scenario key ``key`` lands in; () for none (see BARE)."""
    if key in KEYS:
        return KEYS[key]
    for prefix, classes in SECTIONS.items():
        if key.startswith(prefix):
            name = key[len(prefix):]
            for cls in classes:
                if name in {f.name for f in dataclasses.fields(cls)}:
                    return ((cls, name),)
    return ()


def spec_of(key: str) -> FieldSpec | None:
    """The FieldSpec a scenario value is checked against: its first target field's, or BARE's."""
    if key in BARE:
        return BARE[key]
    t = targets(key)
    return field_spec(t[0][0], t[0][1]) if t else None


def scenario_key(owner: type | None, name: str, keys) -> str | None:
    """The scenario key whose value lands in field ``name`` of dataclass ``owner`` (None if none).

    ``keys``: the scenario's leaf keys (in schema order); the first one that targets the field wins.
    A subclass of a target dataclass (a layer's params extending a behavior's) counts as it.
    """
    if owner is None:
        return None
    for key in keys:
        if any(n == name and issubclass(owner, cls) for cls, n in targets(key)):
            return key
    return None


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


def _area(s: dict) -> dict:
    (x0, x1), (y0, y1) = s["area"]["x"], s["area"]["y"]
    return {"x_min": x0, "x_max": x1, "y_min": y0, "y_max": y1}


def find_plume_params(s: dict) -> FindPlumeParams:
    return _fill(FindPlumeParams, s["behaviors"]["find_plume"], **_area(s))


def maintain_plume_params(s: dict) -> MaintainPlumeParams:
    return _fill(MaintainPlumeParams, s["behaviors"]["maintain_plume"], detection=detection_params(s))


def reacquire_plume_params(s: dict) -> ReacquirePlumeParams:
    return _fill(ReacquirePlumeParams, s["behaviors"]["reacquire_plume"], detection=detection_params(s))


def plume_map_params(s: dict) -> PlumeMapBehaviorParams:
    b = s["behaviors"]
    pm = b["plume_map"]
    return _fill(PlumeMapBehaviorParams, pm, detection=detection_params(s), map=_fill(PlumeMapParams, pm, **_area(s)),
                 reacquire_max_duration=b["reacquire_plume"]["max_duration"])


def _speed_mode(s: dict) -> dict:
    """How the goal-seeking layers command speed: over ground, or through water with the current compensated."""
    v = s["vehicle"]
    return {"speed_over_ground": v["speed_mode"] == "ground", "max_speed": v["max_speed"]}


def declare_source_params(s: dict) -> DeclareSourceLayerParams:
    return _fill(DeclareSourceLayerParams, s["behaviors"]["declare_source"], home_x=s["home"][0], home_y=s["home"][1],
                 visit_declared=s["mission"]["visit_declared"], home_radius=s["mission"]["home_radius"],
                 declare=declare_params(s), **_speed_mode(s))


def geofence_params(s: dict) -> GeofenceParams:
    return _fill(GeofenceParams, s["behaviors"]["geofence"], **_area(s), **_speed_mode(s))


def io_params(s: dict) -> IoParams:
    """How the nodes read the sensors: the adapters, the fluorometer's calibration, the rates and maximum ages."""
    se = s["sensors"]
    fl, cu, nav, age = se["fluorometer"], se["current"], se["nav"], se["max_age"]
    return IoParams(control_period=s["mission"]["control_period"], fluorometer_type=fl["msg_type"],
                    fluorometer_offset=fl["offset"], fluorometer_gain=fl["gain"], current_type=cu["msg_type"],
                    nav_type=nav["msg_type"], fluorometer_rate=fl["rate"], current_rate=cu["rate"],
                    odom_rate=nav["rate"], fluorometer_max_age=age["fluorometer"], current_max_age=age["current"],
                    odom_max_age=age["odom"])


def avoid_obstacle_params(s: dict) -> AvoidObstacleParams:
    # the path prediction turns as the vehicle does: its maximum yaw rate, not a copy of it
    return _fill(AvoidObstacleParams, s["behaviors"]["avoid_obstacle"],
                 speed_over_ground=s["vehicle"]["speed_mode"] == "ground", turn_rate=s["vehicle"]["max_turn_rate"])


def home_params(s: dict) -> DeclareSourceParams:
    """The go-home behavior after a declaration, as the Declare-Source layer configures it."""
    return _fill(DeclareSourceParams, s["behaviors"]["declare_source"], home_x=s["home"][0], home_y=s["home"][1],
                 visit_declared=s["mission"]["visit_declared"], home_radius=s["mission"]["home_radius"],
                 **_speed_mode(s))


def surge_cast_params(s: dict) -> SurgeCastParams:
    return _fill(SurgeCastParams, s["behaviors"]["surge_cast"], detection=detection_params(s))


def surge_spiral_params(s: dict) -> SurgeSpiralParams:
    return _fill(SurgeSpiralParams, s["behaviors"]["surge_spiral"], detection=detection_params(s))


def _sample_period(s: dict) -> float:
    # one observation per fluorometer sample: the sensor holds its value in between
    return 1.0 / float(s["sensors"]["fluorometer"]["rate"])


def infotaxis_params(s: dict) -> InfotaxisParams:
    b = s["behaviors"]["infotaxis"]
    return _fill(InfotaxisParams, b, detection=detection_params(s), encounter=_fill(EncounterParams, b),
                 sample_period=_sample_period(s), home=home_params(s), **_area(s))


def particle_filter_params(s: dict) -> ParticleFilterParams:
    b = s["behaviors"]["particle_filter"]
    return _fill(ParticleFilterParams, b, detection=detection_params(s), encounter=_fill(EncounterParams, b),
                 sample_period=_sample_period(s), home=home_params(s), **_area(s))


#: fields of a layer plugin's params dataclass that the scenario fills from keys every layer shares, as
#: the built-in layers' builders do (not keys of its block): the detector, the operating area, how
#: goal-seeking layers command speed, the fluorometer's sample period
PLUGIN_CONTEXT: dict[str, Callable[[dict], Any]] = {
    "detection": detection_params,
    **{k: (lambda s, k=k: _area(s)[k]) for k in ("x_min", "x_max", "y_min", "y_max")},
    "speed_over_ground": lambda s: _speed_mode(s)["speed_over_ground"],
    "max_speed": lambda s: _speed_mode(s)["max_speed"],
    "sample_period": _sample_period,
}


def _plain_defaults(cls: type, where: str, skip=()) -> dict:
    out: dict = {}
    for f in dataclasses.fields(cls):
        if f.name in skip:
            continue
        at = f"{where}: field {cls.__name__}.{f.name}"
        value = getattr(cls(), f.name)
        if dataclasses.is_dataclass(value):
            raise PluginError(f"{at} is a nested dataclass; a plugin's block has plain fields (and "
                              f"{', '.join(PLUGIN_CONTEXT)} from the scenario)")
        if field_spec(cls, f.name) is None:
            raise PluginError(f"{at} has no cpt_ros.fields.spec(default, lo=..., hi=..., unit=...): its bounds "
                              "check the scenario and the node")
        out[f.name] = list(value) if isinstance(value, tuple) else value
    return out


def plugin_block(cls: type, name: str, declare: type | None = None) -> dict:
    """A layer plugin's scenario block ``behaviors.<name>``: its params dataclass's defaults, every
    field but ``PLUGIN_CONTEXT``'s (so a plugin writes no YAML), and its own declaration rule's
    (``declare``: ``behaviors.<name>.declare``, fields of ``declare.*``). Each field needs a
    ``cpt_ros.fields.spec``: its bounds and unit check ``--set`` as ``-p`` on its node."""
    out = _plain_defaults(cls, f"layer plugin {name!r}", skip=tuple(PLUGIN_CONTEXT))
    if declare is not None:
        rule = _plain_defaults(declare, f"layer plugin {name!r} DECLARE")
        unknown = set(rule) - {f.name for f in dataclasses.fields(DeclareParams)}
        if unknown or "declare" in out:
            raise PluginError(f"layer plugin {name!r}: DECLARE's fields must be declare.* fields, not "
                              f"{', '.join(sorted(unknown or {'declare'}))}")
        out["declare"] = rule
    return out


def plugin_params(cls: type, name: str) -> Callable[[dict], Any]:
    """The params builder of layer plugin ``name``: its block ``behaviors.<name>`` and the shared keys."""
    names = {f.name for f in dataclasses.fields(cls)}
    shared = {k: f for k, f in PLUGIN_CONTEXT.items() if k in names}

    def build(s: dict):
        return _fill(cls, s["behaviors"][name], **{k: f(s) for k, f in shared.items()})

    return build


#: strategy -> the dataclass of its own declaration rule (scenario block ``behaviors.<strategy>.declare``):
#: the peers whose LCDPs the Declare-Source layer declares from
DECLARE_RULES = {"surge_cast": SurgeCastDeclare, "surge_spiral": SurgeSpiralDeclare,
                 **{lp.name: lp.declare for lp in layer_plugins() if lp.declare is not None}}


def declare_rules(s: dict) -> dict:
    """Each peer's own declaration rule as the scenario gives it (``behaviors.<peer>.declare``); the
    scenario loader has already put the scenario's strategy's rule into ``declare`` (or not, when
    ``declare.*`` is given: ``scenario.resolve_declare``)."""
    return {name: _fill(cls, s["behaviors"][name]["declare"]) for name, cls in DECLARE_RULES.items()}


def declare_params(s: dict) -> DeclareParams:
    """The declarator of this scenario: ``declare.*`` (resolved by the loader: the strategy's own rule
    unless the file or ``--set`` gives ``declare.*``)."""
    return _fill(DeclareParams, s["declare"])


def sim_params(s: dict, seed: int) -> SimParams:
    """The world side of a mission (``cpt_sim.core.pipeline``): the runner's and the simulator node's."""
    m = s["mission"]
    return SimParams(world=world_params(s), seed=int(seed), control_period=float(m["control_period"]),
                     success_radius=float(m["success_radius"]), t_max=float(s["t_max"]),
                     arrival_radius=float(m["arrival_radius"]), contact_threshold=float(s["behaviors"]["threshold"]),
                     contact_hold_s=float(s["behaviors"]["lambda_s"]), camera=camera_params(s),
                     sonar=sonar_params(s), obstacles=obstacles(s))


def scoring_params(s: dict) -> ScoringParams:
    """How the mission is scored, as ``SimMission`` builds it from ``sim_params`` (T_hard = 2 T_max)."""
    t_max = float(s["t_max"])
    return ScoringParams(source=_pair(s["source"]), success_radius=s["mission"]["success_radius"], t_max=t_max,
                         t_hard=2.0 * t_max, flow_mean=_pair(s["flow"]["mean"]),
                         arrival_radius=s["mission"]["arrival_radius"])


def flatten(instance, prefix: str = "", skip: tuple[str, ...] = ()) -> dict:
    """A params dataclass as nested ROS-parameter dicts (the mirror of the nodes' declare_dataclass).

    None and non-finite values are left out (the node then keeps the dataclass default, which must
    be the same value); tuples become lists of floats.
    """
    out: dict = {}
    for f in dataclasses.fields(instance):
        if f.name in skip:
            continue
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


def obstacles(s: dict) -> Obstacles:
    return parse_obstacles(s["obstacles"])


def sonar_params(s: dict) -> SonarParams:
    return _fill(SonarParams, s["sensors"]["sonar"])
