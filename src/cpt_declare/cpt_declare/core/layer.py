"""The Declare-Source layer as one core: the declarator over the LCDPs plus the go-home behavior.

In the graph this is ``cpt_declare_source_node`` (LCDPs from cpt/lcdp, the declaration out on
cpt/declared_source); in the runner the same object gets Maintain-Plume's LCDPs directly. An LCDP
is an event: it is applied once the layer has stepped the tick that emitted it, so the declaration
steers the vehicle from the next tick on (Li et al. Sec. IV: declare, then return home).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from cpt_behaviors.core.declare_source import DeclareSource, DeclareSourceParams
from cpt_behaviors.core.types import Command, Lcdp, Sensing
from cpt_ros.types import Input

from .methods import make_declarator
from .types import Declaration, DeclareParams

__all__ = ["DeclareAndReturn", "DeclareSourceLayer", "DeclareSourceLayerParams"]


@dataclass(frozen=True)
class DeclareSourceLayerParams(DeclareSourceParams):
    """The Declare-Source behavior's parameters plus the declarator's (``declare.*``).

    Attributes
    ----------
    declare : the declarator (method, ε_T, N_dec, the refined rule's values).
    """

    declare: DeclareParams = field(default_factory=DeclareParams)


class DeclareAndReturn:
    """The declaration latch and the go-home behavior of one layer named ``layer``: what every layer
    that declares shares (the paper's Declare-Source layer, and the peers that declare by their own
    rule), with the reports the runner and the nodes route by name — ``declaration`` (once) and
    ``mission_complete`` (once).

    Attributes
    ----------
    declaration : the Declaration, or None.
    behavior : the go-home behavior (inactive before the declaration).
    """

    def __init__(self, layer: str, method: str, home: DeclareSourceParams) -> None:
        self.layer, self.method = layer, method
        self.behavior = DeclareSource(home)
        self.declaration: Declaration | None = None
        self._new: Declaration | None = None
        self._complete_t: float | None = None
        self._complete_reported = False

    @property
    def declared(self) -> bool:
        return self.declaration is not None

    def latch(self, d: Declaration) -> Declaration:
        """Keep ``d`` if it is the first declaration, and steer home from now on; returns the kept one."""
        if self.declaration is None:
            self.declaration = self._new = d
            self.behavior.on_declared(d.x, d.y)
        return self.declaration

    def declare(self, t: float, x: float, y: float, n_used: int) -> Declaration:
        """Latch a declaration of this layer's own rule at tick time ``t`` (the first one counts)."""
        return self.latch(Declaration(float(x), float(y), float(t), self.method, int(n_used)))

    def step(self, s: Sensing) -> Command:
        """The go-home command under this layer's name (the arbiter knows the layer, not the behavior)."""
        c = self.behavior.step(s)
        if self.behavior.mission_complete and not self._complete_reported:
            self._complete_reported = True
            self._complete_t = s.t
        return c if c.behavior == self.layer else Command(self.layer, c.active, c.heading, c.speed)

    def pop_declaration(self) -> Declaration | None:
        d, self._new = self._new, None
        return d

    def pop_mission_complete(self) -> float | None:
        t, self._complete_t = self._complete_t, None
        return t

    @property
    def mission_complete(self) -> bool:
        return self.behavior.mission_complete


class HomeReports:
    """The reports of a layer that keeps its ``DeclareAndReturn`` as ``home`` (every layer that declares)."""

    home: DeclareAndReturn

    def pop_declaration(self) -> Declaration | None:
        return self.home.pop_declaration()

    def pop_mission_complete(self) -> float | None:
        return self.home.pop_mission_complete()

    @property
    def mission_complete(self) -> bool:
        return self.home.mission_complete


class DeclareSourceLayer(HomeReports):
    """Declarator + Declare-Source behavior.

    Attributes
    ----------
    declarator : the configured declarator (``declare.method``).
    behavior : the go-home behavior; active from the tick after the declaration.
    declaration : the Declaration, or None.
    """

    INPUTS = (Input("sensing"), Input("lcdp", -1, every_tick=False))
    #: the declaration (once) and the tick at which the vehicle is home (once)
    OUTPUTS = ("declaration", "mission_complete")

    def __init__(self, params: DeclareSourceLayerParams | None = None) -> None:
        self.params = params or DeclareSourceLayerParams()
        self.declarator = make_declarator(None, self.params.declare)
        self.home = DeclareAndReturn("declare_source", self.params.declare.method, self.params)
        self.behavior = self.home.behavior

    @property
    def declaration(self) -> Declaration | None:
        return self.home.declaration

    def step(self, s: Sensing) -> Command:
        return self.home.step(s)

    def notify_lcdp(self, emitted_t: float, lcdp: Lcdp) -> Declaration | None:
        """An LCDP emitted at tick time ``emitted_t``; returns the declaration it triggers (once).
        Raises ValueError for an invalid LCDP (the node counts and drops it)."""
        decl = self.declarator.add_lcdp(lcdp, t=emitted_t)
        if decl is not None:
            self.home.latch(decl)
        return decl
