"""The earlier declaration rule of Farrell, Pang & Li, IEEE J. Oceanic Eng. 30 (2005).

Sort the last detection points by up-flow distance (along the mean measured flow of the LCDPs);
when the ``joe_count`` (3) most up-flow ones differ along the flow by less than ``joe_spread``
(4 m), declare the most up-flow one. Cross-flow spread is not tested, as in the original rule.
"""

from __future__ import annotations

import numpy as np

from .flow_frame import FlowFrame
from .types import Declarator, DeclareParams, LcdpRecord

__all__ = ["Joe2005"]


class Joe2005(Declarator):
    """Farrell–Pang–Li 2005 up-flow ordering rule."""

    method = "joe2005"

    def __init__(self, params: DeclareParams | None = None) -> None:
        params = params or DeclareParams(method="joe2005")
        if params.joe_count < 1:
            raise ValueError(f"joe_count must be >= 1, got {params.joe_count}")
        super().__init__(params)
        self._top: tuple[LcdpRecord, ...] = ()

    def reset(self) -> None:
        super().reset()
        self._top = ()

    def _evaluate(self) -> tuple[float, float, int] | None:
        p = self.params
        frame = FlowFrame.from_lcdps(self.history, p.flow_heading)
        xs = np.array([q.x for q in self.history])
        ys = np.array([q.y for q in self.history])
        s, _ = frame.to_frame(xs, ys)
        # most up-flow first; stable so that ties keep time order
        order = np.argsort(-s, kind="stable")[: p.joe_count]
        self._top = tuple(sorted((self.history[i] for i in order), key=lambda q: q.t_last))
        if len(order) < p.joe_count:
            return None
        if s[order[0]] - s[order[-1]] >= p.joe_spread:
            return None
        best = self.history[int(order[0])]
        return best.x, best.y, p.joe_count

    def _zone_lcdps(self) -> tuple[LcdpRecord, ...]:
        """The ``joe_count`` most up-flow LCDPs, oldest first."""
        return self._top
