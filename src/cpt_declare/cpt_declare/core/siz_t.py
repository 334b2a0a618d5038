"""SIZ_T source declaration (Li et al. Sec. III-B, Eqs. 1–3).

Keep the N_dec most recent LCDPs in the time order of T_last. SIZ_T is their bounding box (Eq. 1);
when there are N_dec of them and the box diagonal is ≤ ε_T (Eq. 3) their mean (Eq. 2) is declared.
"""

from __future__ import annotations

import math

from .types import Declarator, DeclareParams

__all__ = ["SizT"]


class SizT(Declarator):
    """The paper's SIZ_T declarator."""

    method = "siz_t"

    def __init__(self, params: DeclareParams | None = None) -> None:
        super().__init__(params or DeclareParams())

    def _evaluate(self) -> tuple[float, float, int] | None:
        w = self.window()
        n = self.params.n_dec
        if len(w) < n:
            return None
        xs = [p.x for p in w]
        ys = [p.y for p in w]
        # Eq. 1 box, Eq. 3 diameter (inclusive ≤ as printed)
        diameter = math.hypot(max(xs) - min(xs), max(ys) - min(ys))
        if diameter > self.params.eps_t:
            return None
        # Eq. 2: the mean of the N_dec LCDPs
        return math.fsum(xs) / n, math.fsum(ys) / n, n
