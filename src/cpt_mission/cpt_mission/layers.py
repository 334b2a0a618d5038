"""The layer registry: the only list of cpt's behavior layers.

One record per layer — name, core class (with its declared ``INPUTS``/``OUTPUTS``), how its params
dataclass is built from a scenario, its node executable and when a scenario has it. The order of
``LAYERS`` is the subsumption priority, low -> high (Li et al. Fig. 1; the arbiter's input order).
The in-process runner (``cpt_mission.mission``), the graph launcher (node specs, params files, discovery
targets, the arbiter's ``inputs``, Avoid-Obstacle's ``lower_layers``) and the scenario schema all
iterate this table, so adding a layer is: a core module, one record here, its scenario block in
``scenarios/paper.yaml`` and one console script.

A *strategy* (scenario key ``strategy``) is a set of these layers: ``STRATEGIES`` maps each name to
the layers it runs (``paper`` = the paper's subsumption stack; each peer = its own layer(s) with
Find-Plume below and Declare-Source above where they need them); ``layers_for`` returns the
scenario's strategy's layers that its enable rules keep, so the runner, the graph and the arbiter
follow the strategy with no other change.

Priority rationale: Maintain- and Reacquire-Plume are mutually exclusive by construction (t − T_last
≤ λ vs. > λ), Reacquire above Maintain as the paper's Fig. 1; Construct-Plume-Map above them because a
map-guided move replaces a blind cast or search (Sec. VI); Declare-Source overrides every plume
behavior once a source is declared; Avoid-Obstacle is the collision-safety layer and overrides the
plume and declare layers; the geofence overrides everything (outside the operating area nothing
else matters, and it steers back into water Avoid-Obstacle has seen from inside).
The peers' tracing layers sit where the paper's plume behaviors do (above Find-Plume, below
Declare-Source); no strategy holds two of them, so their order among themselves does not matter.

Installed layer plugins (entry-point group ``cpt.layers``, ``cpt_mission.plugins``) are records of
this table too, built from their core's ``PARAMS`` (block, builder) and run by the generic node
``cpt_layer_node``; they sit where the peers do, after them in name order.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from cpt_behaviors.core.avoid_obstacle import AvoidObstacle
from cpt_behaviors.core.find_plume import FindPlume
from cpt_behaviors.core.geofence import Geofence
from cpt_behaviors.core.maintain_plume import MaintainPlume
from cpt_behaviors.core.plume_map import PlumeMapBehavior
from cpt_behaviors.core.reacquire_plume import ReacquirePlume
from cpt_declare.core.layer import DeclareSourceLayer
from cpt_mission import params as P
from cpt_mission import plugins
from cpt_mission.plugins import PluginError
from cpt_mission.strategies import STRATEGIES
from cpt_peers.core.infotaxis import Infotaxis
from cpt_peers.core.particle_filter import ParticleFilter
from cpt_peers.core.surge_cast import SurgeCast
from cpt_peers.core.surge_spiral import SurgeSpiral
from cpt_ros.types import SENSING_ONLY, Input

__all__ = ["BUILTIN", "LAYERS", "Layer", "build_all", "by_name", "declare_method", "for_vehicle", "layers_for"]


def _always(_scenario: dict) -> bool:
    return True


@dataclass(frozen=True)
class Layer:
    """One behavior layer.

    Attributes
    ----------
    name : the layer's name: its scenario block ``behaviors.<name>``, topic ``cpt/cmd/<name>``,
        node ``cpt_<name>``.
    core : the ROS-free class; ``core(params)`` is one layer instance with ``step(sensing, **inputs)``.
    params : scenario -> the core's params dataclass (the same values go to the node's params file).
    executable : the node's console script.
    enabled : scenario -> whether the scenario has this layer.
    colour : its colour in mission plots (matplotlib).
    """

    name: str
    core: type
    params: Callable[[dict], Any]
    executable: str
    enabled: Callable[[dict], bool] = _always
    colour: str = "gray"

    @property
    def inputs(self) -> tuple[Input, ...]:
        return getattr(self.core, "INPUTS", SENSING_ONLY)

    @property
    def outputs(self) -> tuple[str, ...]:
        return getattr(self.core, "OUTPUTS", ())

    @property
    def node_name(self) -> str:
        return f"cpt_{self.name}"

    def build(self, scenario: dict):
        return self.core(self.params(scenario))


_BUILTIN: tuple[Layer, ...] = (
    Layer("find_plume", FindPlume, P.find_plume_params, "cpt_find_plume_node", colour="tab:blue"),
    Layer("maintain_plume", MaintainPlume, P.maintain_plume_params, "cpt_maintain_plume_node", colour="tab:green"),
    Layer("reacquire_plume", ReacquirePlume, P.reacquire_plume_params, "cpt_reacquire_plume_node",
          colour="tab:orange"),
    Layer("plume_map", PlumeMapBehavior, P.plume_map_params, "cpt_plume_map_node",
          enabled=lambda s: bool(s["behaviors"]["plume_map"]["enabled"]), colour="tab:purple"),
    Layer("surge_cast", SurgeCast, P.surge_cast_params, "cpt_surge_cast_node", colour="tab:olive"),
    Layer("surge_spiral", SurgeSpiral, P.surge_spiral_params, "cpt_surge_spiral_node", colour="tab:cyan"),
    Layer("infotaxis", Infotaxis, P.infotaxis_params, "cpt_infotaxis_node", colour="gold"),
    Layer("particle_filter", ParticleFilter, P.particle_filter_params, "cpt_particle_filter_node",
          colour="tab:brown"),
    Layer("declare_source", DeclareSourceLayer, P.declare_source_params, "cpt_declare_source_node",
          colour="tab:red"),
    Layer("avoid_obstacle", AvoidObstacle, P.avoid_obstacle_params, "cpt_avoid_obstacle_node",
          enabled=lambda s: bool(s["obstacles"]), colour="black"),
    Layer("geofence", Geofence, P.geofence_params, "cpt_geofence_node",
          enabled=lambda s: s["behaviors"]["geofence"]["enabled"] is True, colour="tab:pink"),
)


def _with_plugins(builtin: tuple[Layer, ...]) -> tuple[Layer, ...]:
    """cpt's layers and the installed plugins' (below Declare-Source, with the peers), checked against
    each other and against every strategy."""
    names = {la.name for la in builtin}
    added = []
    for lp in plugins.layer_plugins():
        if lp.name in names:
            raise PluginError(f"plugin layer {lp.name!r} (cpt.layers, distribution {lp.distribution}) clashes "
                              f"with cpt's built-in layer {lp.name!r}; rename its entry point")
        P.plugin_block(lp.params, lp.name, lp.declare)  # every field has a spec and a plain default
        added.append(Layer(lp.name, lp.core, P.plugin_params(lp.params, lp.name), plugins.EXECUTABLE,
                           colour=lp.colour))
    k = [la.name for la in builtin].index("declare_source")
    out = (*builtin[:k], *added, *builtin[k:])
    known = {la.name for la in out}
    for strategy, chosen in STRATEGIES.items():
        unknown = [n for n in chosen if n not in known]
        if unknown:
            raise PluginError(f"strategy {strategy!r} runs {', '.join(map(repr, unknown))}, which no installed "
                              f"layer is; layers: {', '.join(sorted(known))}")
    return out


#: every layer, low -> high priority: cpt's own and the installed plugins'
LAYERS: tuple[Layer, ...] = _with_plugins(_BUILTIN)
#: the names of cpt's own layers
BUILTIN = frozenset(la.name for la in _BUILTIN)


def for_vehicle(scenario: dict) -> dict:
    """The scenario as a vehicle runs it (``cpt launch --no-sim``): the geofence on unless set false
    (``behaviors.geofence.enabled: null``, the default, = on for a vehicle, off in simulation)."""
    out = copy.deepcopy(scenario)
    if out["behaviors"]["geofence"]["enabled"] is None:
        out["behaviors"]["geofence"]["enabled"] = True
    return out




def layers_for(scenario: dict) -> tuple[Layer, ...]:
    """The scenario's strategy's layers that its enable rules keep, low -> high priority (the
    arbiter's inputs)."""
    chosen = STRATEGIES[scenario.get("strategy", "paper")]
    return tuple(layer for layer in LAYERS if layer.name in chosen and layer.enabled(scenario))


def declare_method(scenario: dict) -> str:
    """What declares in this scenario: the declarator (``declare.method``) when the strategy has the
    Declare-Source layer, else the strategy's own rule (its name) — the mission JSON's ``method``."""
    strategy = scenario.get("strategy", "paper")
    return scenario["declare"]["method"] if "declare_source" in STRATEGIES[strategy] else strategy


def by_name(name: str) -> Layer:
    for layer in LAYERS:
        if layer.name == name:
            return layer
    raise KeyError(f"no layer {name!r}; layers: {', '.join(la.name for la in LAYERS)}")


def build_all(s: dict) -> dict:
    """Every core's params of the scenario, by builder name (all cross-field checks run here).

    The simulator's params get the default seed: the validator checks parameters, not a mission.
    """
    return {"world": P.world_params(s), **{la.name: la.params(s) for la in LAYERS}, "declare": P.declare_params(s),
            "declare_rules": P.declare_rules(s),
            "io": P.io_params(s),
            "scoring": P.scoring_params(s), "camera": P.camera_params(s), "sonar": P.sonar_params(s),
            "sim": P.sim_params(s, P.SimParams().seed)}
