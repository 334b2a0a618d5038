"""Declarator registry: method name → class (scenario key ``declare.method``): cpt's own, then the
installed plugins' (entry-point group ``cpt.declarators``, NAME = "module:Class", a ``Declarator``
subclass whose ``method`` is NAME; docs/plugins.md). Filled here, where every process that declares
(the runner, the Declare-Source node, ``cpt declare-offline``) finds it."""

from __future__ import annotations

import inspect
from dataclasses import replace

from cpt_ros.plugins import PluginError, load

from .joe2005 import Joe2005
from .refined import Refined
from .siz_t import SizT
from .types import METHODS, Declarator, DeclareParams

__all__ = ["BUILTIN", "GROUP", "METHODS", "make_declarator"]

GROUP = "cpt.declarators"

# every declarator, in the paper's order (the order of the error message listing them)
METHODS.update((cls.method, cls) for cls in (SizT, Joe2005, Refined))
#: cpt's own declarators (a plugin may not reuse their names)
BUILTIN = frozenset(METHODS)


def _plugin(p) -> type[Declarator]:
    cls = p.obj
    if p.name in BUILTIN:
        raise PluginError(f"plugin declarator {p.name!r} ({GROUP}, distribution {p.distribution}) clashes with "
                          f"cpt's built-in declarator {p.name!r}; rename its entry point")
    if not (isinstance(cls, type) and issubclass(cls, Declarator)):
        raise p.error("is not a cpt_declare.core.types.Declarator subclass")
    if inspect.isabstract(cls):
        raise p.error(f"declarator {cls.__name__} does not implement {', '.join(sorted(cls.__abstractmethods__))}")
    if getattr(cls, "method", None) != p.name:
        raise p.error(f"declarator {cls.__name__}.method is {getattr(cls, 'method', None)!r}, not {p.name!r} "
                      "(the name a mission JSON reports)")
    return cls


METHODS.update((p.name, _plugin(p)) for p in load(GROUP))


def make_declarator(method: str | None = None, params: DeclareParams | None = None) -> Declarator:
    """Build the declarator ``method`` ("siz_t" | "joe2005" | "refined") with ``params``.

    ``method`` defaults to ``params.method``; the declarator's params carry the method actually used.
    An unknown one raises ValueError (FieldError) ``"method: 'x' is not one of siz_t, joe2005,
    refined"``, the wording of DeclareParams' own check.
    """
    params = params or DeclareParams()
    method = params.method if method is None else method
    params = replace(params, method=method)  # DeclareParams checks the name against METHODS
    return METHODS[params.method](params)
