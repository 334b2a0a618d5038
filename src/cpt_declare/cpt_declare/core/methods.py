"""Declarator registry: method name → class (scenario key ``declare.method``)."""

from __future__ import annotations

from dataclasses import replace

from .joe2005 import Joe2005
from .refined import Refined
from .siz_t import SizT
from .types import METHODS, Declarator, DeclareParams

__all__ = ["METHODS", "make_declarator"]

# every declarator, in the paper's order (the order of the error message listing them)
METHODS.update((cls.method, cls) for cls in (SizT, Joe2005, Refined))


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
