"""A policy of ``cpt/PlumeTracing-v0`` as a cpt layer: train here, run on the vehicle (docs/environment.md).

A *policy* is any function from the environment's observation to its action, ``policy(obs) ->
[heading rad, speed m/s]``: a trained network's forward pass, or a scripted rule.
:func:`policy_layer` makes it a layer core of the plugin API (docs/plugins.md); registered under the
entry point group ``cpt.layers`` it runs in ``cpt mission``, ``cpt montecarlo``, ``cpt benchmark``,
``cpt sweep`` and as ``cpt_layer_node`` in the ROS graph (``cpt launch``, ``--no-sim`` on a vehicle),
with no other code. Each tick the layer

1. builds the observation from the tick's ``Sensing`` with :class:`cpt_gym.observation.Observer`,
   the object the environment builds its observations with, fed the same values (the readings as
   they cross the ROS wire), so the policy sees on the vehicle what it saw in training;
2. calls the policy and turns its action into (heading, speed) with :func:`cpt_gym.action.command`,
   the environment's own check: an action the environment refuses stops the layer with the same line;
3. bids that command, always active (it takes the place of the strategy's tracing layers, as the
   agent does in the environment), and reports an LCDP (Li et al. Sec. III-B) each time contact is
   lost for λ s, so cpt's Declare-Source layer above it declares the source by the scenario's rule.

A policy with memory (a recurrent network, a scripted state machine) may have a ``reset()``: it is
called whenever a layer is built, i.e. at the start of every mission, as ``env.reset`` starts an
episode. The layer is deterministic when the policy is.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cpt_behaviors.core.geometry import FlowFilter
from cpt_behaviors.core.types import DetectionParams
from cpt_gym.action import action_space, command
from cpt_gym.observation import Observer
from cpt_ros.fields import FieldError, check, spec
from cpt_ros.types import Command, Lcdp, Sensing

__all__ = ["Policy", "PolicyLayer", "PolicyParams", "policy_layer"]

#: observation (cpt_gym.observation's dict of float64 arrays) -> action [heading rad ENU, speed m/s]
Policy = Callable[[Mapping[str, np.ndarray]], Any]


@dataclass(frozen=True)
class PolicyParams:
    """A policy layer (scenario block ``behaviors.<name>``; ``detection`` and ``max_speed`` are the
    scenario's ``behaviors.threshold``, ``behaviors.lambda_s`` and ``vehicle.max_speed``, the values the
    environment builds its observation and action space from).

    Attributes
    ----------
    detection : the binary detector of the observation's ``time_since_detection``, and λ (contact
        counts as lost λ s after the last detection: an LCDP).
    max_speed : m/s, the action space's speed bound (``vehicle.max_speed``).
    flow_tau : s, time constant of the low-pass of the measured flow an LCDP carries. Default 2.0:
        as every cpt behavior's.
    """

    detection: DetectionParams = field(default_factory=DetectionParams)
    max_speed: float = spec(4.0, lo=0.0, strict=True, hi=20.0, unit="m/s")
    flow_tau: float = spec(2.0, lo=0.0, hi=100.0, unit="s")

    def __post_init__(self):
        if not isinstance(self.detection, DetectionParams):
            raise FieldError("detection", f"{type(self.detection).__name__} is not a DetectionParams", type(self))
        check(self)


class PolicyLayer:
    """The layer core of a policy; :func:`policy_layer` makes one per policy (its ``NAME``, ``POLICY``).

    Attributes
    ----------
    phase : "contact" while the last detection is at most λ s old, else "search".
    observer : the :class:`~cpt_gym.observation.Observer` building the policy's observations.
    """

    NAME = ""
    POLICY: Policy | None = None
    PARAMS = PolicyParams
    OUTPUTS = ("lcdp",)  # each LCDP, popped after the step that made it (Declare-Source consumes it)
    COLOUR = "tab:purple"

    def __init__(self, params: PolicyParams | None = None) -> None:
        self.params = params or self.PARAMS()
        self.observer = Observer(self.params.detection)
        space = action_space(self.params.max_speed)
        self._low, self._high = space.low.tolist(), space.high.tolist()
        self.policy = type(self).POLICY
        reset = getattr(self.policy, "reset", None)
        if callable(reset):
            reset()
        self._flow = FlowFilter(self.params.flow_tau)
        self._in_contact = False
        self._contact: tuple[float, float, float, float, float] | None = None  # t, x, y, u, v of the last detection
        self._t_first = math.nan
        self._pending: list[Lcdp] = []
        self.phase = "search"

    def pop_lcdp(self) -> Lcdp | None:
        return self._pending.pop(0) if self._pending else None

    def step(self, s: Sensing) -> Command:
        heading, speed = command(self.policy(self.observer(s)), self._low, self._high)
        self._track_contact(s)
        return Command(self.NAME, True, heading, speed)

    def _track_contact(self, s: Sensing) -> None:
        """An LCDP once no detection came for λ s after a contact (the rule of cpt's tracing layers)."""
        u, v = self._flow.update(s.t, s.flow_u, s.flow_v)
        d = self.params.detection
        if d.detect(s.concentration):
            if not self._in_contact:
                self._t_first = s.t
            self._in_contact = True
            self._contact = (s.t, s.x, s.y, u, v)
        elif self._in_contact and s.t - self._contact[0] > d.lambda_s:
            self._in_contact = False
            self._pending.append(Lcdp(*self._contact, t_first=self._t_first))
        self.phase = "contact" if self._in_contact else "search"


def policy_layer(name: str, policy: Policy, *, colour: str = PolicyLayer.COLOUR) -> type[PolicyLayer]:
    """The layer core class running ``policy``, to register as the ``cpt.layers`` entry point ``name``.

    ``name`` is the layer's name (its topic ``cpt/cmd/<name>``, node ``cpt_<name>``, scenario block
    ``behaviors.<name>``); ``policy(obs) -> [heading, speed]`` is called once a control tick."""
    if not callable(policy):
        raise TypeError(f"policy_layer({name!r}): the policy must be callable, obs -> [heading, speed]")
    cls_name = "".join(p.capitalize() for p in name.split("_")) + "Policy"
    return type(cls_name, (PolicyLayer,), {"NAME": name, "POLICY": staticmethod(policy), "COLOUR": colour,
                                           "__doc__": f"The policy {getattr(policy, '__qualname__', policy)!r} "
                                                      f"as the layer {name!r} (cpt_gym.policy)."})
