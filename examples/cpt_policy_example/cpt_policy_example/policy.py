"""A scripted policy of ``cpt/PlumeTracing-v0``, and the same policy as the cpt layer ``upflow_cast``.

:func:`upflow_cast` maps the environment's observation to its action, as a trained network's forward
pass would: surge up-flow (against the measured current) for ``SURGE`` s after a detection; then
cast straight across the flow in legs alternating side, leg k lasting k · ``LEG`` s (at most
``LEGS`` · ``LEG``), timed
by the observation's ``time_since_detection`` (so the policy keeps no state). ``cpt_gym.policy_layer``
makes it the layer core ``UpflowCast``; the entry points in ``pyproject.toml`` register it and the
strategy ``STRATEGY`` (docs/environment.md)::

    env = gym.make("cpt/PlumeTracing-v0"); obs, _ = env.reset(seed=1)
    obs, *_ = env.step(upflow_cast(obs))                   # in the environment
    cpt mission --set strategy=upflow_cast --seed 1        # the same policy as a layer
"""

from __future__ import annotations

import math

from cpt_gym.policy import policy_layer

__all__ = ["STRATEGY", "UpflowCast", "upflow_cast"]

#: s after a detection the policy surges up-flow: over two samples of the 1.2 Hz fluorometer, so
#: one missed sample in the plume does not start a cast
SURGE = 2.0
#: s, the first cast leg (4 m at SPEED); leg k lasts k times this, so the legs sweep ever wider ...
LEG = 2.0
#: ... up to leg ``LEGS``, after which every leg is as long (40 m: the area's half width less the plume's)
LEGS = 10
#: rad off up-flow of a cast leg: straight across the flow
CAST_ANGLE = math.pi / 2
#: m/s, the policy's speed: the paper's tracing speed
SPEED = 2.0


def upflow_cast(obs) -> list[float]:
    """[heading rad, speed m/s] for an observation of ``cpt/PlumeTracing-v0``."""
    u, v = obs["current"]
    up = math.atan2(-v, -u)
    quiet = float(obs["time_since_detection"][0])
    if quiet <= SURGE:
        return [math.remainder(up, math.tau), SPEED]
    # cast leg k (1, 2, ...) spans (k - 1) k / 2 · LEG .. k (k + 1) / 2 · LEG s of the cast, then LEGS · LEG each
    t, full = quiet - SURGE, LEGS * (LEGS + 1) / 2 * LEG
    k = 1 + int((math.sqrt(1.0 + 8.0 * t / LEG) - 1.0) / 2.0) if t < full else LEGS + 1 + int((t - full) // (LEGS * LEG))
    side = -1 if k % 2 else 1  # the first leg to the right of up-flow
    return [math.remainder(up + side * CAST_ANGLE, math.tau), SPEED]


#: the layer ``upflow_cast`` (entry point ``cpt.layers``)
UpflowCast = policy_layer("upflow_cast", upflow_cast)
#: the strategy ``upflow_cast`` (entry point ``cpt.strategies``): the policy drives; cpt's
#: Declare-Source declares from its LCDPs; Avoid-Obstacle and the geofence when the scenario has them
STRATEGY = ("upflow_cast", "declare_source", "avoid_obstacle", "geofence")
