"""The example policy and its layer, ROS-free: run with the example installed (tests/test_policy_layer.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from cpt_gym.action import EnvInputError
from cpt_gym.policy import PolicyParams
from cpt_policy_example.policy import LEG, SURGE, UpflowCast, upflow_cast

from cpt_ros.types import Sensing


def _obs(quiet: float, u: float = 2.0, v: float = 0.0) -> dict:
    return {"concentration": np.array([0.0]), "current": np.array([u, v]), "pose": np.array([50.0, 0.0, 0.0]),
            "time_since_detection": np.array([quiet])}


def test_surges_up_flow_after_a_detection():
    h, speed = upflow_cast(_obs(0.0))
    assert abs(h) == math.pi and speed == 2.0  # against a current to +x (atan2 gives ±π)
    assert upflow_cast(_obs(SURGE, u=0.0, v=-1.0)) == pytest.approx([math.pi / 2, 2.0])


def test_casts_across_the_flow_first_to_the_right_then_left_with_a_longer_leg():
    right, left = upflow_cast(_obs(SURGE + 0.5 * LEG)), upflow_cast(_obs(SURGE + 1.5 * LEG))
    assert right[0] == pytest.approx(math.pi / 2) and left[0] == pytest.approx(-math.pi / 2)
    assert upflow_cast(_obs(SURGE + 2.5 * LEG))[0] == pytest.approx(-math.pi / 2)  # leg 2 lasts 2 LEG
    assert upflow_cast(_obs(SURGE + 3.5 * LEG))[0] == pytest.approx(math.pi / 2)


def test_every_action_is_inside_the_action_space():
    for quiet in np.linspace(0.0, 2000.0, 4001):
        for u, v in ((2.0, 0.0), (-2.0, -1e-12), (0.3, -1.0)):
            h, s = upflow_cast(_obs(float(quiet), u, v))
            assert -math.pi <= h <= math.pi and s == 2.0


def test_the_layer_refuses_an_action_outside_the_space_with_the_environments_line():
    class Fast(UpflowCast):
        POLICY = staticmethod(lambda obs: [0.0, 5.0])

    with pytest.raises(EnvInputError, match=r"action \[0.0, 5.0\] is outside the action space: .* speed 0 .. 4 m/s"):
        Fast(PolicyParams()).step(Sensing(0.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0))


def test_the_layer_reports_an_lcdp_lambda_after_the_last_detection():
    layer = UpflowCast(PolicyParams())
    lam = layer.params.detection.lambda_s
    pops = []
    for k in range(60):
        t = 0.1 * k
        layer.step(Sensing(t, 10.0 + t, 0.0, 0.0, 2.0, 0.0, 5.0 if k in (3, 4) else 0.0))
        pops.append(layer.pop_lcdp())
    got = [(k, p) for k, p in enumerate(pops) if p is not None]
    assert len(got) == 1 and got[0][0] * 0.1 > 0.4 + lam
    assert (got[0][1].t_last, got[0][1].x, got[0][1].t_first) == pytest.approx((0.4, 10.4, 0.3))
