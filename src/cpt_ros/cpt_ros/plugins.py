"""Entry points of installed distributions: how a package outside cpt adds layers, strategies and declarators.

The way nav2 loads behavior plugins by name, cpt reads three entry-point groups (a plugin's
``pyproject.toml``, ``[project.entry-points."cpt.layers"]`` etc.; docs/plugins.md):

* ``cpt.layers``: layer name -> its core class (``INPUTS``, ``step``, ``PARAMS``; ``cpt_mission.plugins``);
* ``cpt.strategies``: strategy name -> the tuple of layer names it runs;
* ``cpt.declarators``: method name (``declare.method``) -> a ``Declarator`` subclass (``cpt_declare.core.methods``).

This module only finds and imports them, ROS-free and below every package that registers: the
registries check what they get. Every failure is one line (``PluginError``) naming the entry point and
the distribution that declared it, never a traceback.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from importlib.metadata import entry_points
from typing import Any

__all__ = ["GROUPS", "Plugin", "PluginError", "load"]

#: what each group registers (the group names are cpt's plugin API: docs/plugins.md)
GROUPS = {"cpt.layers": "a layer's core class", "cpt.strategies": "a strategy's layer names",
          "cpt.declarators": "a declarator class"}


class PluginError(ValueError):
    """A plugin cpt cannot use; the message is one line for the plugin's author."""

    def __init__(self, message: str):
        super().__init__(" ".join(str(message).split())[:400])


@dataclass(frozen=True)
class Plugin:
    """One loaded entry point: ``name`` (the registry key), the ``value`` it points at (``module:attr``),
    the object loaded from it and the ``distribution`` that declared it."""

    group: str
    name: str
    value: str
    obj: Any
    distribution: str

    def error(self, what: str) -> PluginError:
        """``what`` is wrong with this plugin, as one line naming it and its distribution."""
        return PluginError(f"plugin {self.name!r} ({self.group} = {self.value}, distribution "
                           f"{self.distribution}): {what}")


@functools.cache
def _installed():
    """Every installed distribution's entry points, read once per process (~20 ms a scan; three
    registries ask, in every node process too)."""
    return entry_points()


def load(group: str) -> tuple[Plugin, ...]:
    """Every entry point of ``group``, imported, in name order (the same order in every process)."""
    out = []
    seen: dict[str, str] = {}
    for ep in sorted(_installed().select(group=group), key=lambda e: (e.name, e.value)):
        dist = ep.dist.name if ep.dist is not None else "?"
        if ep.name in seen and seen[ep.name] != dist:
            raise PluginError(f"plugin {ep.name!r} ({group}) is declared by two distributions, {seen[ep.name]} "
                              f"and {dist}")
        if ep.name in seen:  # one distribution seen twice on sys.path (an editable and a built install)
            continue
        seen[ep.name] = dist
        try:
            obj = ep.load()
        except Exception as exc:  # noqa: BLE001 - any import failure of a foreign package is one line
            raise PluginError(f"plugin {ep.name!r} ({group} = {ep.value}, distribution {dist}) does not import: "
                              f"{type(exc).__name__}: {exc}") from None
        out.append(Plugin(group, ep.name, ep.value, obj, dist))
    return tuple(out)
