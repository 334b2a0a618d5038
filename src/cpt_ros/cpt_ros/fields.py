"""Bounds and units of parameters as dataclass field metadata: one source for every check.

A core's frozen params dataclass declares each field with :func:`spec` (its default, its bounds,
its unit) and calls :func:`check` in ``__post_init__``. The same :class:`FieldSpec` then drives
the scenario checks (``cpt mission`` / ``cpt launch``) and the ROS parameter descriptors of a
node, and every caller words a bad value with :func:`bad_value_message`, so ``--set`` in a
scenario and ``-p`` on a node reject the same value with the same text::

    @dataclass(frozen=True)
    class AvoidObstacleParams:
        heading_step: float = spec(0.0873, lo=1e-3, hi=math.pi, unit="rad")

        def __post_init__(self):
            check(self)

    AvoidObstacleParams(heading_step=0)
    # ValueError (FieldError): heading_step: 0.0 is out of range; allowed 0.001 .. 3.1416 rad

ROS-free (no rclpy import): the cores import it.

Kinds, inferred from the default (or given as ``kind``):
``float`` (finite; ``allow_inf`` admits +inf), ``int`` (an integral float such as ``2.0`` is
accepted as 2), ``bool``, ``str`` (with ``choices``), ``tuple`` (of finite floats; a tuple default
fixes the length unless ``length`` / ``min_length`` / ``max_length`` say otherwise; ``lo``/``hi``
bound each element; ``integer=True`` for tuples of ints such as an RGB colour). ``optional``
(inferred from a ``None`` default) admits ``None``. NaN is never a valid value: an optional number
is ``None``, not NaN (a node kit that carries ``None`` as NaN on the wire converts it first).
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Callable, Iterable, Sequence
from typing import Any

__all__ = [
    "METADATA_KEY",
    "FieldError",
    "FieldSpec",
    "bad_value_message",
    "check",
    "field_spec",
    "field_specs",
    "spec",
    "validate_value",
]

#: the key of a dataclass field's metadata that holds its FieldSpec
METADATA_KEY = "cpt_spec"

_KINDS = ("float", "int", "bool", "str", "tuple")


@dataclasses.dataclass(frozen=True)
class FieldSpec:
    """What values a parameter admits, and its unit.

    Attributes
    ----------
    kind : "float" | "int" | "bool" | "str" | "tuple".
    lo, hi : bounds (None = unbounded on that side); inclusive, except ``lo`` when ``strict``.
        For a tuple they bound each element.
    strict : the lower bound is open: the value must be > lo (e.g. a rate or a time constant that
        is divided by). :meth:`ros_range` turns it into an inclusive bound.
    unit : SI unit shown in messages and descriptions ("m", "s", "m/s", "rad", "Hz", "m^2/s", ...).
    choices : allowed strings (kind "str"); a callable returning them is resolved on use, so a
        registry that imports the dataclass's module can supply them without an import cycle.
    optional : None is allowed ("null" in a scenario).
    allow_inf : +inf is allowed (e.g. "no limit"); NaN never is.
    length : exact length of a tuple (None: see min_length / max_length).
    min_length, max_length : length bounds of a tuple when ``length`` is None.
    integer : a tuple's elements are integers.
    """

    kind: str
    lo: float | None = None
    hi: float | None = None
    strict: bool = False
    unit: str = ""
    choices: tuple[str, ...] | Callable[[], Iterable[str]] | None = None
    optional: bool = False
    allow_inf: bool = False
    length: int | None = None
    min_length: int = 1
    max_length: int | None = None
    integer: bool = False

    def __post_init__(self):
        if self.kind not in _KINDS:
            raise TypeError(f"FieldSpec kind must be one of {', '.join(_KINDS)}, got {self.kind!r}")
        if self.lo is not None and self.hi is not None and not self.lo <= self.hi:
            raise TypeError(f"FieldSpec needs lo <= hi, got {self.lo} .. {self.hi}")

    def allowed_choices(self) -> tuple[str, ...] | None:
        """The allowed strings (the callable resolved), or None when any string is allowed."""
        if self.choices is None:
            return None
        return tuple(self.choices() if callable(self.choices) else self.choices)

    def ros_range(self) -> tuple[float, float] | tuple[int, int] | None:
        """Inclusive (from_value, to_value) for a ROS FloatingPointRange / IntegerRange, or None.

        A strict lower bound ``lo`` maps to the next representable value above it: ``lo + 1``
        for integers, ``math.nextafter(lo, inf)`` for floats (so 0 itself is out of range). An
        unbounded side maps to ±sys.float_info.max (floats) or ±2**63-1 (integers); ``allow_inf``
        maps ``to_value`` to +inf. None for non-numeric kinds and for optional numbers (a node
        carries None as NaN, which no range admits). rclpy also accepts values within a relative
        1e-6 of an end, so a node must still run :func:`check` / :func:`validate_value`: the
        range is for introspection, the check is authoritative.
        """
        if self.kind not in ("float", "int") or self.optional:
            return None
        if self.kind == "int":
            big = 2**63 - 1
            lo = -big if self.lo is None else int(math.floor(self.lo)) + (1 if self.strict else 0)
            if self.lo is not None and not self.strict and lo < self.lo:
                lo += 1
            hi = big if self.hi is None else int(math.floor(self.hi))
            return lo, hi
        big = 1.7976931348623157e308
        lo = -big if self.lo is None else (math.nextafter(float(self.lo), math.inf) if self.strict else float(self.lo))
        hi = math.inf if self.allow_inf else (big if self.hi is None else float(self.hi))
        return lo, hi

    def allowed(self) -> str:
        """What the field admits, in words (the part of a message after "allowed")."""
        if self.kind == "bool":
            return "true or false"
        if self.kind == "str":
            c = self.allowed_choices()
            text = f"one of {', '.join(c)}" if c is not None else "a string"
            return f"null or {text}" if self.optional else text
        rng = self._range_text()
        if self.kind == "tuple":
            what = "integers" if self.integer else "finite numbers"
            if self.length is not None:
                n = f"{self.length}"
            elif self.max_length is not None:
                n = f"{self.min_length} .. {self.max_length}"
            else:
                n = f"at least {self.min_length}"
            text = f"a list of {n} {what}"
            if rng:
                text += f" in {rng}"
            elif self.unit:
                text += f", {self.unit}"
        else:
            text = rng or ("any integer" if self.kind == "int" else "any finite number")
            if self.allow_inf:
                text += " or inf"
        return f"null or {text}" if self.optional else text

    def _range_text(self) -> str:
        lo, hi = self.lo, self.hi
        if lo is None and hi is None:
            return ""
        if lo is not None and hi is not None:
            text = f"{_num(lo)}{' (exclusive)' if self.strict else ''} .. {_num(hi)}"
        elif lo is not None:
            text = f"{'>' if self.strict else '>='} {_num(lo)}"
        else:
            text = f"<= {_num(hi)}"
        return f"{text} {self.unit}" if self.unit else text


def _num(x: float) -> str:
    """A bound as a short number: 5 significant digits, ``1e6`` rather than ``1e+06``."""
    if isinstance(x, int) and not isinstance(x, bool) and abs(x) < 10**6:
        return str(x)
    text = f"{x:.5g}"
    if "e" in text:
        mant, exp = text.split("e")
        text = f"{mant}e{int(exp)}"
    return text


def spec(default: Any = dataclasses.MISSING, *, lo: float | None = None, hi: float | None = None,
         strict: bool = False, unit: str = "", choices: Sequence[str] | Callable[[], Iterable[str]] | None = None,
         optional: bool | None = None, allow_inf: bool = False, length: int | None = None, min_length: int = 1,
         max_length: int | None = None, integer: bool = False, kind: str | None = None) -> Any:
    """A dataclass field with its default and its bounds/unit in the metadata (see :class:`FieldSpec`).

    The kind is that of the default (bool, int, float, str, tuple); a ``None`` default means an
    optional float unless ``kind`` says otherwise. A tuple default fixes the length unless
    ``length``, ``min_length`` or ``max_length`` is given.
    """
    if kind is None:
        kind = _kind_of(default)
    if optional is None:
        optional = default is None
    if kind == "tuple" and length is None and min_length == 1 and max_length is None and isinstance(default, tuple):
        length = len(default)
    fs = FieldSpec(kind=kind, lo=lo, hi=hi, strict=strict, unit=unit,
                   choices=tuple(choices) if isinstance(choices, list | tuple) else choices, optional=optional,
                   allow_inf=allow_inf, length=length, min_length=min_length, max_length=max_length, integer=integer)
    if default is not dataclasses.MISSING and not callable(fs.choices):
        body = _coerce(default, fs)[1]  # a default outside its own bounds is a bug in the dataclass
        if body is not None:
            raise TypeError(f"default {default!r} violates its own spec: {body}")
    return dataclasses.field(default=default, metadata={METADATA_KEY: fs})


def _kind_of(default: Any) -> str:
    if isinstance(default, bool):
        return "bool"
    if isinstance(default, int):
        return "int"
    if isinstance(default, float) or default is None:
        return "float"
    if isinstance(default, str):
        return "str"
    if isinstance(default, tuple):
        return "tuple"
    raise TypeError(f"spec() cannot infer the kind of {default!r}; pass kind=")


def field_spec(cls: Any, name: str) -> FieldSpec | None:
    """The FieldSpec of field ``name`` of a dataclass (class or instance), or None if it has none."""
    for f in dataclasses.fields(cls):
        if f.name == name:
            return f.metadata.get(METADATA_KEY)
    return None


def field_specs(cls: Any) -> dict[str, FieldSpec]:
    """Every field of a dataclass (class or instance) that has a FieldSpec, by name."""
    return {f.name: f.metadata[METADATA_KEY] for f in dataclasses.fields(cls) if METADATA_KEY in f.metadata}


class FieldError(ValueError):
    """A bad parameter value. ``str(exc)`` is the one-line ``"{name}: {body}"``.

    ``name`` is the field (or key) it was checked as, ``body`` the text after it and ``owner``
    the dataclass whose field it is (None for a bare check), so a caller that knows the value
    under another key (a scenario path, a ROS parameter name) re-keys it as
    ``f"{key}: {exc.body}"`` without rewording it.
    """

    def __init__(self, name: str, body: str, owner: type | None = None):
        super().__init__(f"{name}: {body}")
        self.name = name
        self.body = body
        self.owner = owner


def _is_number(v: Any) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, bool)


def _show(v: Any, real: bool = False) -> str:
    """A value as the message shows it, the same whoever passes it (YAML words for bool/None).

    ``real``: numbers as floats (the elements of a float tuple: [1, 2] and [1.0, 2.0] read alike).
    """
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return repr(v) if len(v) <= 40 else repr(v[:37]) + "..."
    if isinstance(v, numbers.Integral) and not real:
        return str(int(v))
    if isinstance(v, numbers.Real):
        return repr(float(v))
    if _is_sequence(v):
        items = list(v)
        if len(items) > 6:  # a message stays one short line whatever was passed
            return "[" + ", ".join(_show(x, real) for x in items[:4]) + f", ... ({len(items)} elements)]"
        return "[" + ", ".join(_show(x, real) for x in items) + "]"
    text = repr(v)
    return text if len(text) <= 60 else text[:55] + " ..."


def _is_sequence(v: Any) -> bool:
    return not isinstance(v, str | bytes | dict) and isinstance(v, Sequence | Iterable) and hasattr(v, "__len__")


def _coerce(value: Any, fs: FieldSpec) -> tuple[Any, str | None]:
    """(the coerced value, None) or (the value, body of what is wrong with it)."""
    allowed = fs.allowed()
    if value is None:
        return (None, None) if fs.optional else (value, f"null is not allowed; allowed {allowed}")
    if fs.kind == "bool":
        if isinstance(value, bool):
            return value, None
        if type(value).__name__ == "bool_":  # numpy.bool_
            return bool(value), None
        return value, f"{_show(value)} is not a boolean; allowed {allowed}"
    if fs.kind == "str":
        if not isinstance(value, str):
            return value, f"{_show(value)} is not a string; allowed {allowed}"
        c = fs.allowed_choices()
        if c is not None and value not in c:
            return value, f"{_show(value)} is not one of {', '.join(c)}"
        return value, None
    if fs.kind == "tuple":
        return _coerce_tuple(value, fs, allowed)
    if not _is_number(value):
        return value, f"{_show(value)} is not a number; allowed {allowed}"
    if fs.kind == "int":
        if isinstance(value, numbers.Integral):
            v: Any = int(value)
        elif math.isfinite(value) and float(value).is_integer():
            v = int(value)
        elif not math.isfinite(value):
            return value, f"{_show(value)} is not finite; allowed {allowed}"
        else:
            return value, f"{_show(value)} is not an integer; allowed {allowed}"
    else:
        v = float(value)
        if math.isnan(v) or (math.isinf(v) and not (fs.allow_inf and v > 0)):
            return v, f"{_show(v)} is not finite; allowed {allowed}"
    if not _in_bounds(v, fs):
        return v, f"{_show(v)} is out of range; allowed {allowed}"
    return v, None


def _in_bounds(v: float, fs: FieldSpec) -> bool:
    if math.isinf(v) and fs.allow_inf and v > 0:
        return fs.lo is None or v > fs.lo
    if fs.lo is not None and (v <= fs.lo if fs.strict else v < fs.lo):
        return False
    return fs.hi is None or v <= fs.hi


def _coerce_tuple(value: Any, fs: FieldSpec, allowed: str) -> tuple[Any, str | None]:
    if not _is_sequence(value):
        return value, f"{_show(value)} is not a list; allowed {allowed}"
    items = list(value)
    real = not fs.integer
    shown = _show(value, real)
    n = len(items)
    if (fs.length is not None and n != fs.length) or n < fs.min_length or \
            (fs.max_length is not None and n > fs.max_length):
        return value, f"{shown} has {n} element{'s' if n != 1 else ''}; allowed {allowed}"
    out = []
    for x in items:
        if not _is_number(x):
            return value, f"{shown} holds {_show(x, real)}, not a number; allowed {allowed}"
        if fs.integer:
            if not (isinstance(x, numbers.Integral) or (math.isfinite(x) and float(x).is_integer())):
                return value, f"{shown} holds {_show(x, real)}, not an integer; allowed {allowed}"
            xv: Any = int(x)
        else:
            xv = float(x)
            if not math.isfinite(xv):
                return value, f"{shown} holds {_show(xv, real)}, not finite; allowed {allowed}"
        if not _in_bounds(xv, fs):
            return value, f"{shown} is out of range; allowed {allowed}"
        out.append(xv)
    return tuple(out), None


def validate_value(name: str, value: Any, fs: FieldSpec, owner: type | None = None) -> Any:
    """The value coerced to its field's kind (int → float, list → tuple of floats), or FieldError.

    ``name`` is the key the caller shows (a field name, a scenario path, a ROS parameter name).
    """
    v, body = _coerce(value, fs)
    if body is not None:
        raise FieldError(name, body, owner)
    return v


def bad_value_message(name: str, value: Any, fs: FieldSpec) -> str:
    """``"{name}: {body}"``: the one wording of a bad value, whoever checks it under whatever key.

    For a value the spec admits, says so (callers use it only for a value that failed).
    """
    body = _coerce(value, fs)[1]
    return f"{name}: {body if body is not None else f'{_show(value)} is allowed'}"


def check(instance: Any) -> None:
    """Coerce and validate every field of a (frozen) dataclass that has a FieldSpec.

    For ``__post_init__``: coerced values (int → float, list → tuple) are written back with
    ``object.__setattr__``; the first bad one raises :class:`FieldError` ``"{field}: {body}"``.
    Fields without a spec (nested dataclasses, free-form values) are left to the class.
    """
    cls = type(instance)
    for f in dataclasses.fields(instance):
        fs = f.metadata.get(METADATA_KEY)
        if fs is None:
            continue
        value = getattr(instance, f.name)
        v, body = _coerce(value, fs)
        if body is not None:
            raise FieldError(f.name, body, cls)
        if v is not value:
            object.__setattr__(instance, f.name, v)
