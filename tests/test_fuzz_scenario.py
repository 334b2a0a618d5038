"""Property-based fuzzing of scenarios (issue 19): any ``--set`` or scenario file is either accepted —
and then a mission builds and runs ticks in bounded memory — or refused with one ScenarioError line of
at most ``MAX_MESSAGE`` characters. Nothing else: no other exception, no traceback from ``cpt mission``.

Bounded: a fixed number of examples per property (hypothesis, derandomized so a run is repeatable;
``CPT_FUZZ_EXAMPLES`` scales them), about a minute in all on this 2-core machine.
"""

from __future__ import annotations

import math
import os
import tracemalloc

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cpt_bringup.cli.main import main as cpt_main
from cpt_mission import scenario as scn

SCALE = float(os.environ.get("CPT_FUZZ_EXAMPLES", "1"))
FUZZ = settings(derandomize=True, deadline=None, database=None, print_blob=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])


def fuzz(examples: int) -> settings:
    return settings(FUZZ, max_examples=max(1, int(examples * SCALE)))

_SCHEMA = scn._builtin("paper")
LEAVES = sorted(k for k in scn._paths(_SCHEMA) if not isinstance(scn.get(_SCHEMA, k), dict))
SECTIONS = sorted({k.rsplit(".", 1)[0] for k in LEAVES if "." in k})
TOP = sorted(_SCHEMA)
SUBKEYS = sorted({k.split(".")[1] for k in LEAVES if "." in k} | {k.rsplit(".", 1)[-1] for k in LEAVES})

# numbers at and around every kind of bound, plus the ones that break naive code
EDGES = [0, -0.0, 1, -1, 2, 0.5, 1e-4, 1e-12, 1e3, 1e6, 1e9, 1e12, 1e300, -1e300, 2**31, 2**63, -(2**63),
         float("inf"), float("-inf"), float("nan"), 100000000, 0.1, 3.1416, 6.2832, 1000.0001]
numbers = st.one_of(st.sampled_from(EDGES), st.integers(-(2**64), 2**64),
                    st.floats(allow_nan=True, allow_infinity=True, width=64))
scalars = st.one_of(numbers, st.booleans(), st.none(), st.text(max_size=30),
                    st.sampled_from(["siz_t", "refined", "ground", "water", "large", "paper", "infotaxis",
                                     "std_msgs/Float32", "rock", "kelp", "1e3", ".inf", "~", "null", "yes"]))
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=6),
                                                       st.dictionaries(st.text(max_size=8), inner, max_size=4)),
                      max_leaves=12)
obstacle = st.fixed_dictionaries({"kind": st.sampled_from(["rock", "kelp", "lava"]),
                                  "center": st.lists(numbers, min_size=0, max_size=3),
                                  "radius": numbers})


def _in_bounds(key: str):
    """Values of ``key`` near and inside its declared bounds (its FieldSpec), so most are accepted and
    the cross-key checks and the cores see them; a few just outside."""
    from cpt_mission import params as P

    fs = P.spec_of(key)
    if fs is None:
        return values
    if fs.kind == "bool":
        return st.booleans()
    if fs.kind == "str":
        c = fs.allowed_choices()
        return st.sampled_from(list(c)) if c else st.text(max_size=20)
    lo = -1e6 if fs.lo is None else fs.lo
    hi = 1e6 if fs.hi is None else fs.hi
    edges = [lo, hi, lo - abs(lo) * 1e-9 - 1e-12, hi + abs(hi) * 1e-9 + 1e-12, (lo + hi) / 2]
    if fs.kind == "int":
        one = st.one_of(st.integers(int(math.ceil(lo)), int(math.floor(hi))), st.sampled_from(
            [int(math.ceil(lo)), int(math.floor(hi)), int(math.ceil(lo)) - 1, int(math.floor(hi)) + 1]))
    else:
        one = st.one_of(st.floats(lo, hi), st.sampled_from(edges))
    if fs.kind == "tuple":
        n_lo = fs.length or fs.min_length
        n_hi = fs.length or fs.max_length or n_lo + 3
        return st.lists(st.floats(lo, hi), min_size=n_lo, max_size=n_hi).map(sorted)
    return one


def _text(v) -> str:
    """A value as a user would type it after ``--set key=`` (YAML flow style)."""
    return yaml.safe_dump(v, default_flow_style=True, width=10**9).strip().removesuffix("...").strip()


def _check(fn):
    """Run ``fn``; accepted → the scenario, refused → None; the refusal must be one short line."""
    try:
        return fn()
    except scn.ScenarioError as exc:
        msg = str(exc)
        assert "\n" not in msg and 0 < len(msg) <= scn.MAX_MESSAGE, msg
        return None


@fuzz(400)
@given(kv=st.one_of(
    st.tuples(st.one_of(st.sampled_from(LEAVES), st.sampled_from(SECTIONS), st.text(max_size=20)), values),
    st.sampled_from(LEAVES).flatmap(lambda k: st.tuples(st.just(k), _in_bounds(k)))))
def test_any_set_is_accepted_or_refused_in_one_line(kv):
    key, value = kv
    _check(lambda: scn.load_scenario("paper", [f"{key}={_text(value)}"]))


@fuzz(150)
@given(doc=st.dictionaries(st.sampled_from([*TOP, "name", "zzz"]),
                           st.one_of(values, st.dictionaries(st.sampled_from(SUBKEYS), st.one_of(
                               values, st.dictionaries(st.sampled_from(SUBKEYS), values, max_size=3)), max_size=5)),
                           max_size=6),
       obstacles=st.one_of(st.none(), st.lists(obstacle, max_size=3)))
def test_any_scenario_file_is_accepted_or_refused_in_one_line(tmp_path_factory, doc, obstacles):
    if obstacles is not None:
        doc = {**doc, "obstacles": obstacles}
    f = tmp_path_factory.mktemp("scn") / "s.yaml"
    f.write_text(yaml.safe_dump(doc))
    _check(lambda: scn.load_scenario(str(f)))


# keys whose values size arrays or loops of a mission (grids, petals, beams, candidate headings, particles)
SIZING = [k for k in LEAVES if k.split(".")[-1] in (
    "x", "y", "cell", "grid_spacing", "n_segments", "leaf_radius", "leaf_angles", "angle_increment", "fov",
    "range_max", "heading_step", "path_step", "max_contacts", "contact_cell", "n_particles", "particles",
    "control_period", "rate", "update_period", "grid_substeps", "width", "height")]
sizing_value = st.one_of(st.sampled_from(EDGES), st.floats(1e-9, 1e7), st.integers(0, 10**9),
                         st.lists(st.sampled_from([-1e9, -5e4, -100, 0, 1e-3, 50, 100, 1e5, 1e12]), min_size=2,
                                  max_size=2))


@fuzz(30)
@given(kv=st.sampled_from(SIZING).flatmap(lambda k: st.tuples(st.just(k), st.one_of(_in_bounds(k), sizing_value)))
       .filter(lambda kv: kv[0] not in ("area.x", "area.y") or not isinstance(kv[1], list)
               or kv[1][0] <= (20 if kv[0] == "area.x" else -30) and kv[1][1] >= (80 if kv[0] == "area.x" else 0)),
       strategy=st.sampled_from(["paper", "infotaxis", "particle_filter", "surge_cast"]))
def test_an_accepted_sizing_value_builds_a_mission_in_bounded_memory(kv, strategy):
    key, value = kv
    """The values that size arrays: accepted ones build the mission (plume map, obstacles on) and
    run 20 ticks with < 1 GiB allocated; too large ones are refused before anything is allocated."""
    from cpt_mission.mission import Mission

    sets = [f"strategy={strategy}", "behaviors.plume_map.enabled=true", "plume.spin_up_s=5",
            "obstacles=[{kind: rock, center: [50, 10], radius: 3}]", f"{key}={_text(value)}"]
    s = _check(lambda: scn.load_scenario("paper", sets))
    if s is None:
        return
    tracemalloc.start()
    try:
        m = Mission(s, 1)
        for _ in range(20):
            if m.tick():
                break
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 2**30, (key, value, peak)


@fuzz(25)
@given(kv=st.sampled_from([k for k in LEAVES if k not in ("t_max", "plume.spin_up_s")]).flatmap(
    lambda k: st.tuples(st.just(k), st.one_of(_in_bounds(k), values))))
def test_cpt_mission_with_a_fuzzed_set_exits_0_or_2_in_one_line(kv):
    key, value = kv
    import contextlib
    import io

    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = cpt_main(["mission", "--json", "--set", f"{key}={_text(value)}", "--set", "t_max=30",
                         "--set", "plume.spin_up_s=5"])
    assert code in (0, 2) and "Traceback" not in err.getvalue()
    if code == 2:
        assert len(err.getvalue().strip().splitlines()) == 1 and len(err.getvalue()) <= 340, err.getvalue()


@pytest.mark.parametrize("text", ["behaviors.reacquire_plume.n_segments=1000", "area.x=[-100000, 100000]",
                                  "behaviors.plume_map.cell=0.1", "sensors.sonar.angle_increment=0.0005"])
def test_cpt_mission_on_fuzzed_edges_exits_0_or_2_in_one_line(text, capsys):
    code = cpt_main(["mission", "--json", "--set", text, "--set", "t_max=30", "--set", "plume.spin_up_s=5"])
    out, err = capsys.readouterr()
    assert code in (0, 2) and "Traceback" not in err
    if code == 2:
        assert len(err.strip().splitlines()) == 1 and len(err) <= 340
    else:
        assert math.isfinite(len(out))
