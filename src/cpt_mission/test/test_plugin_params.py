"""A layer plugin's params dataclass is its scenario block and its builder (``cpt_mission.params``):
the shared keys are filled from the scenario as the built-in layers' are, every other field is the
block's, with its default."""

from __future__ import annotations

import dataclasses

import pytest

from cpt_behaviors.core.types import DetectionParams
from cpt_mission import params as P
from cpt_mission.plugins import PluginError
from cpt_mission.scenario import load_scenario
from cpt_ros.fields import check, spec


@dataclasses.dataclass(frozen=True)
class SweepParams:
    detection: DetectionParams = dataclasses.field(default_factory=DetectionParams)
    x_min: float = spec(0.0, lo=-1e6, hi=1e6, unit="m")
    x_max: float = spec(1.0, lo=-1e6, hi=1e6, unit="m")
    max_speed: float = spec(1.0, lo=0.0, hi=20.0, unit="m/s")
    sample_period: float = spec(1.0, lo=0.0, hi=100.0, unit="s")
    leg: float = spec(5.0, lo=0.1, hi=100.0, unit="m")
    offsets: tuple = spec((0.0, 1.0), lo=-10.0, hi=10.0, unit="m")

    def __post_init__(self):
        check(self)


def test_the_block_is_every_field_but_the_shared_ones_with_its_default():
    assert P.plugin_block(SweepParams, "sweep") == {"leg": 5.0, "offsets": [0.0, 1.0]}


def test_the_builder_fills_the_shared_fields_from_the_scenario_and_the_rest_from_the_block():
    s = load_scenario("paper", ["area.x=[10, 90]", "vehicle.max_speed=3", "behaviors.lambda_s=1.5",
                                "sensors.fluorometer.rate=2"])
    s["behaviors"]["sweep"] = {"leg": 7.0, "offsets": [0.5, -0.5]}
    p = P.plugin_params(SweepParams, "sweep")(s)
    assert (p.x_min, p.x_max, p.max_speed, p.sample_period) == (10.0, 90.0, 3.0, 0.5)
    assert p.detection == DetectionParams(threshold=s["behaviors"]["threshold"], lambda_s=1.5)
    assert (p.leg, p.offsets) == (7.0, (0.5, -0.5))


def test_a_field_without_a_spec_or_a_nested_dataclass_is_refused_in_one_line():
    @dataclasses.dataclass(frozen=True)
    class NoSpec:
        leg: float = 5.0

    @dataclasses.dataclass(frozen=True)
    class Nested:
        inner: DetectionParams = dataclasses.field(default_factory=DetectionParams)

    with pytest.raises(PluginError, match=r"layer plugin 'x': field NoSpec.leg has no cpt_ros.fields.spec"):
        P.plugin_block(NoSpec, "x")
    with pytest.raises(PluginError, match=r"field Nested.inner is a nested dataclass"):
        P.plugin_block(Nested, "x")


def test_a_declaration_rule_is_the_declare_sub_block_and_holds_only_declare_fields():
    @dataclasses.dataclass(frozen=True)
    class Rule:
        eps_t: float = spec(8.0, lo=0.01, hi=1000.0, unit="m")

    @dataclasses.dataclass(frozen=True)
    class Odd:
        radius: float = spec(8.0, lo=0.01, hi=1000.0, unit="m")

    assert P.plugin_block(SweepParams, "sweep", Rule)["declare"] == {"eps_t": 8.0}
    with pytest.raises(PluginError, match="DECLARE's fields must be declare.. fields, not radius"):
        P.plugin_block(SweepParams, "sweep", Odd)
