"""Layer and strategy plugins: what installed distributions add to cpt's registry (docs/plugins.md).

A layer plugin is one entry point in the group ``cpt.layers``, ``NAME = "module:CoreClass"``, where the
core class has what a built-in core has — ``INPUTS`` (default: the tick's sensing only), ``step``,
``OUTPUTS`` with their ``pop_*``, ``notify_*`` for its offset −1 inputs — and ``PARAMS``, its frozen
params dataclass with a default and a ``cpt_ros.fields.spec`` for every field. From ``PARAMS`` cpt
derives what a built-in layer writes by hand: the scenario block ``behaviors.NAME`` (its defaults,
``cpt_mission.params.plugin_block``), the params builder (``plugin_params``) and the node's ROS
parameters (the generic ``cpt_layer_node`` declares ``PARAMS()``). A strategy plugin is an entry
point in ``cpt.strategies``, ``NAME = "module:LAYERS"`` (a tuple of layer names, low -> high
priority as the registry orders them). Declarator plugins are ``cpt_declare.core.methods``'.

Plugins are read once per process (``layer_plugins``, ``strategy_plugins``) and checked here for
what their structure must give; what only the whole registry knows (a name clash with a built-in
layer, a strategy naming no layer) ``cpt_mission.layers`` checks. Every problem is one line
(``cpt_ros.plugins.PluginError``), raised when the registry is imported: a broken plugin stops every
command before it runs, rather than one mission in the middle of a batch.
"""

from __future__ import annotations

import dataclasses
import functools
import re
from dataclasses import dataclass

from cpt_ros.plugins import Plugin, PluginError, load
from cpt_ros.types import SENSING_ONLY, Input

__all__ = ["EXECUTABLE", "LAYER_GROUP", "STRATEGY_GROUP", "LayerPlugin", "PluginError", "layer_plugins",
           "strategy_plugins"]

LAYER_GROUP = "cpt.layers"
STRATEGY_GROUP = "cpt.strategies"
#: the generic layer node's console script (``cpt_bringup.nodes.layer_node``): every plugin layer's node
EXECUTABLE = "cpt_layer_node"
#: a layer's name becomes a topic (cpt/cmd/NAME), a node (cpt_NAME) and a scenario block: a ROS name token
_NAME = re.compile(r"[a-z][a-z0-9_]{0,47}")
#: what a layer can consume and report: the inputs the runner and the node generate, the reports they route
_INPUTS = frozenset({"sensing", "scan", "wanted", "command", "lcdp"})
_OUTPUTS = frozenset({"lcdp", "declaration", "mission_complete"})


@dataclass(frozen=True)
class LayerPlugin:
    """One layer an installed distribution registers: its name, core class, params dataclass
    (``core.PARAMS``), plot colour (``core.COLOUR``, default gray), distribution, and its own
    declaration rule (``core.DECLARE``, optional: a dataclass of ``declare.*`` fields, the scenario
    block ``behaviors.NAME.declare``, used when the strategy of the same name runs, as the surge peers')."""

    name: str
    core: type
    params: type
    colour: str
    distribution: str
    declare: type | None = None


def _check_name(p: Plugin) -> None:
    if not _NAME.fullmatch(p.name):
        raise p.error("the name must be lower case letters, digits and _ (a ROS topic and node name)")


def _defaults(p: Plugin, cls: type, what: str) -> None:
    missing = [f.name for f in dataclasses.fields(cls)
               if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING]
    if missing:
        raise p.error(f"{what} class {cls.__name__} has no default for {', '.join(missing)}: its defaults "
                      "are the scenario block's")
    try:
        cls()
    except (ValueError, TypeError) as exc:
        raise p.error(f"{what} class {cls.__name__}() fails with its own defaults: {exc}") from None


def _check_core(p: Plugin) -> LayerPlugin:
    """The core's contract (docs/plugins.md), each breach in one line."""
    _check_name(p)
    core = p.obj
    if not isinstance(core, type):
        raise p.error(f"points at {type(core).__name__} {core!r}, not a core class")
    if not callable(getattr(core, "step", None)):
        raise p.error(f"core {core.__name__} has no step(sensing, **inputs) method")
    params = getattr(core, "PARAMS", None)
    if not (isinstance(params, type) and dataclasses.is_dataclass(params)):
        raise p.error(f"core {core.__name__} has no PARAMS dataclass (its parameters: the scenario block "
                      f"behaviors.{p.name} and the node's ROS parameters)")
    _defaults(p, params, "params")
    inputs = getattr(core, "INPUTS", SENSING_ONLY)
    if not all(isinstance(i, Input) for i in inputs) or "sensing" not in {i.name for i in inputs}:
        raise p.error(f"core {core.__name__}: INPUTS must be cpt_ros.types.Input records including 'sensing'")
    unknown = {i.name for i in inputs} - _INPUTS
    if unknown:
        raise p.error(f"core {core.__name__}: no input {sorted(unknown)}; inputs are {', '.join(sorted(_INPUTS))}")
    for i in inputs:
        if i.offset == -1 and not callable(getattr(core, f"notify_{i.name}", None)):
            raise p.error(f"core {core.__name__} takes {i.name!r} after the tick but has no notify_{i.name}")
    for out in getattr(core, "OUTPUTS", ()):
        if out not in _OUTPUTS:
            raise p.error(f"core {core.__name__}: no output {out!r}; outputs are {', '.join(sorted(_OUTPUTS))}")
        if not callable(getattr(core, f"pop_{out}", None)):
            raise p.error(f"core {core.__name__} reports {out!r} but has no pop_{out}")
    declare = getattr(core, "DECLARE", None)
    if declare is not None:
        if not (isinstance(declare, type) and dataclasses.is_dataclass(declare)):
            raise p.error(f"core {core.__name__}: DECLARE must be a dataclass of declare.* fields")
        _defaults(p, declare, "declaration rule")
    return LayerPlugin(p.name, core, params, str(getattr(core, "COLOUR", "gray")), p.distribution, declare)


@functools.cache
def layer_plugins() -> tuple[LayerPlugin, ...]:
    """The installed layer plugins, checked, in name order (read once per process)."""
    return tuple(_check_core(p) for p in load(LAYER_GROUP))


@functools.cache
def strategy_plugins() -> tuple[tuple[str, tuple[str, ...], str], ...]:
    """The installed strategy plugins as (name, layer names, distribution), in name order."""
    out = []
    for p in load(STRATEGY_GROUP):
        _check_name(p)
        layers = p.obj
        if isinstance(layers, str) or not isinstance(layers, (tuple, list)) or not all(
                isinstance(n, str) for n in layers) or not layers:
            raise p.error(f"expected a tuple of layer names, got {type(layers).__name__} {layers!r}"[:300])
        out.append((p.name, tuple(layers), p.distribution))
    return tuple(out)

