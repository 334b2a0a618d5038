"""Field metadata: one spec per parameter gives the check, the message and the ROS range."""

import dataclasses
import math
import subprocess
import sys

import numpy as np
import pytest

from cpt_ros.fields import (
    FieldError,
    FieldSpec,
    bad_value_message,
    check,
    field_spec,
    field_specs,
    spec,
    validate_value,
)


@dataclasses.dataclass(frozen=True)
class Demo:
    """A params dataclass as the cores write them."""

    heading_step: float = spec(0.0873, lo=1e-3, hi=math.pi, unit="rad")
    n_segments: int = spec(8, lo=2, hi=1000)
    speed_mode: str = spec("ground", choices=("ground", "water"))
    mean: tuple[float, float] = spec((2.0, 0.0), lo=-20.0, hi=20.0, unit="m/s")
    angles: tuple[float, ...] = spec((1.0, -1.0), lo=-7.0, hi=7.0, min_length=1, max_length=4, unit="rad")
    rgb: tuple[int, int, int] = spec((255, 0, 170), lo=0, hi=255, integer=True)
    speed: float | None = spec(None, lo=0.0, hi=20.0, unit="m/s")
    rate: float = spec(1.2, lo=0.0, strict=True, unit="Hz")
    max_accel: float = spec(math.inf, lo=0.0, strict=True, allow_inf=True, unit="m/s^2")
    enabled: bool = spec(False)
    free: object = None

    def __post_init__(self):
        check(self)


def test_defaults_pass_and_values_are_coerced():
    d = Demo(heading_step=1, mean=[1, 2], angles=np.array([0.5]), rgb=[1.0, 2, 3], n_segments=4.0, speed=np.float64(2))
    assert d.heading_step == 1.0 and isinstance(d.heading_step, float)
    assert d.mean == (1.0, 2.0) and isinstance(d.mean, tuple) and all(isinstance(v, float) for v in d.mean)
    assert d.angles == (0.5,) and d.rgb == (1, 2, 3) and all(isinstance(v, int) for v in d.rgb)
    assert d.n_segments == 4 and isinstance(d.n_segments, int)
    assert d.speed == 2.0 and type(d.speed) is float
    assert Demo(max_accel=math.inf).max_accel == math.inf and Demo(speed=None).speed is None
    assert hash(Demo(mean=[2, 0])) == hash(Demo())


@pytest.mark.parametrize("kw, message", [
    ({"heading_step": 0}, "heading_step: 0.0 is out of range; allowed 0.001 .. 3.1416 rad"),
    ({"heading_step": math.nan}, "heading_step: nan is not finite; allowed 0.001 .. 3.1416 rad"),
    ({"heading_step": math.inf}, "heading_step: inf is not finite; allowed 0.001 .. 3.1416 rad"),
    ({"heading_step": "abc"}, "heading_step: 'abc' is not a number; allowed 0.001 .. 3.1416 rad"),
    ({"heading_step": True}, "heading_step: true is not a number; allowed 0.001 .. 3.1416 rad"),
    ({"n_segments": 0}, "n_segments: 0 is out of range; allowed 2 .. 1000"),
    ({"n_segments": 2.5}, "n_segments: 2.5 is not an integer; allowed 2 .. 1000"),
    ({"speed_mode": "air"}, "speed_mode: 'air' is not one of ground, water"),
    ({"speed_mode": 3}, "speed_mode: 3 is not a string; allowed one of ground, water"),
    ({"mean": [1]}, "mean: [1.0] has 1 element; allowed a list of 2 finite numbers in -20 .. 20 m/s"),
    ({"mean": [1, math.nan]}, "mean: [1.0, nan] holds nan, not finite; allowed a list of 2 finite numbers in -20 .. 20 m/s"),
    ({"mean": [30, 0]}, "mean: [30.0, 0.0] is out of range; allowed a list of 2 finite numbers in -20 .. 20 m/s"),
    ({"mean": 3.0}, "mean: 3.0 is not a list; allowed a list of 2 finite numbers in -20 .. 20 m/s"),
    ({"angles": []}, "angles: [] has 0 elements; allowed a list of 1 .. 4 finite numbers in -7 .. 7 rad"),
    ({"rgb": [1, 2, 300]}, "rgb: [1, 2, 300] is out of range; allowed a list of 3 integers in 0 .. 255"),
    ({"speed": -1}, "speed: -1.0 is out of range; allowed null or 0 .. 20 m/s"),
    ({"speed": math.nan}, "speed: nan is not finite; allowed null or 0 .. 20 m/s"),
    ({"rate": 0}, "rate: 0.0 is out of range; allowed > 0 Hz"),
    ({"rate": -1.0}, "rate: -1.0 is out of range; allowed > 0 Hz"),
    ({"max_accel": 0.0}, "max_accel: 0.0 is out of range; allowed > 0 m/s^2 or inf"),
    ({"max_accel": -math.inf}, "max_accel: -inf is not finite; allowed > 0 m/s^2 or inf"),
    ({"enabled": 3}, "enabled: 3 is not a boolean; allowed true or false"),
    ({"enabled": None}, "enabled: null is not allowed; allowed true or false"),
])
def test_bad_values_raise_one_line_from_the_one_message_function(kw, message):
    with pytest.raises(ValueError) as e:
        Demo(**kw)
    assert str(e.value) == message and "\n" not in message
    (name, value), = kw.items()
    assert isinstance(e.value, FieldError) and e.value.owner is Demo and e.value.name == name
    assert e.value.body == message[len(name) + 2:]
    # any caller, under its own key, gets the same body
    fs = field_spec(Demo, name)
    assert bad_value_message("behaviors.demo." + name, value, fs) == f"behaviors.demo.{name}: {e.value.body}"
    with pytest.raises(FieldError) as e2:
        validate_value("demo_node_param", value, fs)
    assert str(e2.value) == f"demo_node_param: {e.value.body}"


def test_the_same_value_reads_the_same_whatever_its_python_type():
    fs = field_spec(Demo, "mean")
    assert bad_value_message("k", [1, 2, 3], fs) == bad_value_message("k", [1.0, 2.0, 3.0], fs) \
        == bad_value_message("k", np.array([1.0, 2.0, 3.0]), fs)
    step = field_spec(Demo, "heading_step")
    assert bad_value_message("k", 0, step) == bad_value_message("k", 0.0, step) == bad_value_message("k", np.float32(0), step)


def test_field_spec_and_kinds():
    assert field_spec(Demo, "free") is None and "free" not in field_specs(Demo)
    assert field_spec(Demo(), "heading_step") == field_spec(Demo, "heading_step")
    kinds = {n: s.kind for n, s in field_specs(Demo).items()}
    assert kinds == {"heading_step": "float", "n_segments": "int", "speed_mode": "str", "mean": "tuple",
                     "angles": "tuple", "rgb": "tuple", "speed": "float", "rate": "float", "max_accel": "float",
                     "enabled": "bool"}
    assert field_spec(Demo, "speed").optional and not field_spec(Demo, "rate").optional
    assert field_spec(Demo, "mean").length == 2 and field_spec(Demo, "angles").length is None
    assert field_spec(Demo, "heading_step").unit == "rad"


def test_ros_ranges_are_inclusive():
    assert field_spec(Demo, "heading_step").ros_range() == (1e-3, math.pi)
    assert field_spec(Demo, "n_segments").ros_range() == (2, 1000)
    lo, hi = field_spec(Demo, "rate").ros_range()  # strict: the smallest double above 0
    assert lo > 0.0 and lo == math.nextafter(0.0, 1.0) and hi == 1.7976931348623157e308
    assert field_spec(Demo, "max_accel").ros_range()[1] == math.inf
    assert FieldSpec(kind="int", lo=0, strict=True, hi=10).ros_range() == (1, 10)
    assert FieldSpec(kind="int", lo=0.5, hi=9.5).ros_range() == (1, 9)
    for name in ("speed", "speed_mode", "mean", "enabled"):  # optional (NaN on the wire) / not a number
        assert field_spec(Demo, name).ros_range() is None


def test_choices_may_be_looked_up_on_use():
    registry = {"a": 1}

    @dataclasses.dataclass(frozen=True)
    class Late:
        method: str = spec("a", choices=lambda: tuple(registry))

        def __post_init__(self):
            check(self)

    with pytest.raises(FieldError, match=r"^method: 'b' is not one of a$"):
        Late(method="b")
    registry["b"] = 2
    assert Late(method="b").method == "b"
    assert field_spec(Late, "method").allowed_choices() == ("a", "b")


def test_a_default_outside_its_own_bounds_is_a_bug():
    with pytest.raises(TypeError, match="violates its own spec"):
        spec(0.0, lo=0.0, strict=True)
    with pytest.raises(TypeError, match="lo <= hi"):
        spec(1.0, lo=2.0, hi=1.0)
    with pytest.raises(TypeError, match="infer the kind"):
        spec([1.0])


def test_fields_is_ros_free():
    code = "import sys, cpt_ros.fields; sys.exit('rclpy' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0
