"""Parameters from core params dataclasses: declared with descriptions, ranges and units, frozen.

A core's frozen params dataclass becomes declared ROS parameters (the description from the
numpydoc "Attributes" of its docstring, the range and unit from the field's ``cpt_ros.fields``
metadata), so a node started by hand with ``-p`` takes the same values with the same checks as
``cpt mission``. Parameters are read at start-up; a runtime change is refused with a reason.
"""

from __future__ import annotations

import dataclasses
import math
import re

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node

from cpt_ros import fields

_FIELD_DOC = re.compile(r"^\s{0,8}([a-z_][a-z0-9_, ]*) : (.+)$")


def field_docs(cls) -> dict[str, str]:
    """One-line descriptions of dataclass fields from the numpydoc "Attributes" of its docstring."""
    docs: dict[str, str] = {}
    lines = (cls.__doc__ or "").splitlines()
    for i, line in enumerate(lines):
        m = _FIELD_DOC.match(line)
        if not m:
            continue
        text = m.group(2).strip()
        for nxt in lines[i + 1: i + 3]:  # one continuation line at most keeps it a one-liner
            if nxt.startswith(" " * 8) and not _FIELD_DOC.match(nxt):
                text += " " + nxt.strip()
            break
        for name in m.group(1).split(","):
            docs[name.strip()] = text
    return docs


def descriptor(name: str, value, doc: str, rng: tuple | None) -> ParameterDescriptor:
    """A parameter's descriptor: its description and, for a number, its inclusive range."""
    d = ParameterDescriptor(name=name, description=doc or name, read_only=False)
    if rng is not None and isinstance(value, bool) is False:
        lo, hi = rng
        if isinstance(value, int):
            d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
        elif isinstance(value, float) and math.isfinite(value):
            d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]
    return d


def _ros_value(v):
    """A dataclass value as a ROS parameter value (None -> NaN, tuples -> lists of floats or ints)."""
    if v is None:
        return math.nan
    if isinstance(v, tuple):
        return [x if isinstance(x, int) and not isinstance(x, bool) else float(x) for x in v]
    return v


def _from_ros(value, default):
    """A ROS parameter value as the dataclass field takes it (NaN -> None for an optional number)."""
    if default is None and isinstance(value, float) and math.isnan(value):
        return None
    if value is None and isinstance(default, tuple):
        return ()  # rcl gives an empty array no type: it arrives unset
    if isinstance(value, list | tuple) or type(value).__name__ == "array":
        return tuple(value)
    return value


class ParameterError(SystemExit):
    """A bad parameter: one line for the user, exit code 2 (``run_node`` prints it)."""


def declare_dataclass(node: Node, instance, prefix: str = "", skip: tuple[str, ...] = ()):
    """Declare every field of a frozen params dataclass as ``prefix.field`` and return the filled copy.

    Nested dataclasses become nested names; ``None`` (an optional number) travels as NaN; tuples as
    arrays. Each descriptor carries the field's description (numpydoc "Attributes"), unit, allowed
    values and range from its ``cpt_ros.fields`` metadata. A value given with ``-p`` or a params file
    is checked against the same metadata as a scenario's ``--set`` before it is declared, so a node
    refuses it with the same one-line message (``<param>: <body>``) and exits 2.
    """
    cls = type(instance)
    docs = field_docs(cls)
    specs = fields.field_specs(cls)
    values = {}
    for f in dataclasses.fields(instance):
        if f.name in skip:
            continue
        default = getattr(instance, f.name)
        name = f"{prefix}{f.name}"
        if dataclasses.is_dataclass(default):
            values[f.name] = declare_dataclass(node, default, name + ".")
            continue
        fs = specs.get(f.name)
        override = node._parameter_overrides.get(name)  # rclpy: the -p / params-file value, if any
        if override is not None and fs is not None:
            given = _from_ros(override.value, default)
            try:
                fields.validate_value(name, given, fs)
            except fields.FieldError as exc:
                raise ParameterError(str(exc)) from None
        rv = _ros_value(default)
        doc = docs.get(f.name, "") or f.name
        rng = None
        if fs is not None:
            doc = f"{doc} [{fs.unit}; {fs.allowed()}]" if fs.unit else f"{doc} [{fs.allowed()}]"
            rng = fs.ros_range()
        d = descriptor(name, rv, doc, rng)
        d.dynamic_typing = isinstance(rv, float)  # -p x:=0 (an int) reaches the check as 0.0
        value = node.declare_parameter(name, rv, d).value
        values[f.name] = _from_ros(value, default)
    try:
        return dataclasses.replace(instance, **values)
    except fields.FieldError as exc:
        raise ParameterError(f"{prefix}{exc.name}: {exc.body}") from None
    except (ValueError, TypeError) as exc:
        raise ParameterError(f"{node.get_name()}: invalid parameters: {exc}") from None


def freeze_parameters(node: Node) -> None:
    """Parameters are read at start-up (the cores are frozen dataclasses): refuse runtime changes."""

    def _refuse(params):
        changed = [p.name for p in params if node.has_parameter(p.name)]
        if not changed:  # a declaration (subclasses declare more after the base), not a change
            return SetParametersResult(successful=True)
        names = ", ".join(changed)
        return SetParametersResult(successful=False,
                                   reason=f"{names}: parameters are read at start-up; restart the node to change them")

    node.add_on_set_parameters_callback(_refuse)
