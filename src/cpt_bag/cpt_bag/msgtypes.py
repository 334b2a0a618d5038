"""Resolve ROS message type names ("pkg/msg/Type" or "pkg/Type") to Python classes, ROS-free of rclpy."""

from __future__ import annotations

import importlib


def split_type_name(name: str) -> tuple[str, str]:
    """Return (package, Type) for "pkg/msg/Type" or "pkg/Type"; raise ValueError otherwise."""
    parts = name.strip().split("/")
    if len(parts) == 3 and parts[1] == "msg":
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise ValueError(f"message type {name!r} is not of the form pkg/msg/Type")


def type_name(cls) -> str:
    """"pkg/msg/Type" of a generated message class (its module is ``pkg.msg._type``)."""
    return f"{cls.__module__.split('.')[0]}/msg/{cls.__name__}"


def get_message_class(name: str):
    """Import the Python class of a message type; ValueError with a clear reason if unavailable."""
    pkg, typ = split_type_name(name)
    try:
        module = importlib.import_module(f"{pkg}.msg")
    except ImportError:
        raise ValueError(f"message package {pkg!r} is not installed (type {name!r})") from None
    try:
        return getattr(module, typ)
    except AttributeError:
        raise ValueError(f"package {pkg!r} has no message {typ!r}") from None
