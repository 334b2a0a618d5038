"""cpt's refined declarator: the SIZ_T zone test made robust, with an up-flow source estimate.

Why: SIZ_T declares the *mean* of the N_dec LCDPs, but LCDPs are last detection points, all
down-flow of the source (Sec. III-B, Fig. 5), so the mean is biased down-flow (Table I:
Δx̄ = 3.27 m). A single stray LCDP also keeps the diagonal above ε_T, delaying declarations, and a
tight cluster of LCDPs can form away from the source while the vehicle is still making progress.

What, each time an LCDP arrives (all geometry in the mean-flow frame: s up-flow, c cross-flow, from
the LCDPs' low-pass filtered measured flow, so nothing assumes a +x flow):

1. Window: the N_dec most recent LCDPs in T_last order (as SIZ_T, Eq. 1).
2. Outliers: LCDPs farther than ``refined_inlier_radius`` from the window's coordinate-wise median
   are outliers; at most ``refined_max_outliers`` are tolerated (the rest must be inliers).
3. Zone test: the inliers' box in the flow frame has diagonal ≤ ``refined_eps`` (default ε_T),
   i.e. Eq. 3 in flow-aligned axes (the plume's natural axes).
4. Stall test (the source is reached when LCDPs stop moving up-flow): the most up-flow of the newest
   ``refined_n_stall`` inliers is not more than ``refined_progress_tol`` up-flow of the older inliers.
5. Up-flow history test: no LCDP of the last ``refined_history_s`` seconds (including window
   outliers) lies more than ``refined_upflow_margin`` up-flow of the zone within the cross-flow band
   ``refined_cross_band`` of it: plume was detected further up-flow, so the source is not here.
6. Estimate: s = the ``refined_along_quantile`` quantile of the inliers' s (0.9 of 6 = halfway
   between the two most up-flow, robust to one) plus ``refined_along_offset`` (the remaining gap
   between the most up-flow LCDPs and the source); c = the inliers' median c.

Defaults are a priori, to be tuned by Monte Carlo (each is a knob):
``refined_eps`` None → ε_T = 6 m (the paper's zone size; keeps its success rate);
``refined_inlier_radius`` 4 m (a zone of diagonal ε_T = 6 m fits in a 3 m circle about its centre; the
median may sit off-centre, so 4 m keeps every genuine member while a stray LCDP is rejected); ``refined_max_outliers`` 1 (one stray LCDP per window, e.g. a meander-displaced hit);
``refined_n_stall`` 3 and ``refined_progress_tol`` 1 m (half the window vs. the other half; 1 m ≈
the spread of repeated LCDPs at a fixed plume end); ``refined_history_s`` 120 s, margin 5 m, band 10 m
(the last couple of minutes of tracing, farther than zone noise, about a plume width near the source);
``refined_along_quantile`` 0.9 and ``refined_along_offset`` 1.0 m (the max of six LCDPs spread
~1.5 m about a mean 3.27 m down-flow lies ~1.4 m down-flow of the source);
``refined_flow_window`` 0 (mean flow over all LCDPs: the long-run mean flow is the plume axis).
"""

from __future__ import annotations

import numpy as np

from .flow_frame import FlowFrame
from .types import Declarator, DeclareParams

__all__ = ["Refined"]


class Refined(Declarator):
    """Robust, up-flow-corrected SIZ_T (see module docstring)."""

    method = "refined"

    def __init__(self, params: DeclareParams | None = None) -> None:
        params = params or DeclareParams(method="refined")
        if not 0.0 <= params.refined_along_quantile <= 1.0:
            raise ValueError(f"refined_along_quantile must be in [0, 1], got {params.refined_along_quantile}")
        if params.refined_max_outliers < 0 or params.refined_max_outliers >= params.n_dec:
            raise ValueError(f"refined_max_outliers must be in [0, n_dec), got {params.refined_max_outliers}")
        super().__init__(params)

    def _evaluate(self) -> tuple[float, float, int] | None:
        p = self.params
        w = self.window()
        if len(w) < p.n_dec:
            return None
        frame = FlowFrame.from_lcdps(self.history, p.flow_heading, p.refined_flow_window)
        s, c = frame.to_frame(np.array([q.x for q in w]), np.array([q.y for q in w]))
        # 2. robust centre and inliers
        s_med, c_med = float(np.median(s)), float(np.median(c))
        inl = np.hypot(s - s_med, c - c_med) <= p.refined_inlier_radius
        n_in = int(inl.sum())
        if n_in < p.n_dec - p.refined_max_outliers:
            return None
        si, ci = s[inl], c[inl]
        # 3. zone test in the flow frame (Eq. 3 with flow-aligned axes)
        eps = p.eps_t if p.refined_eps is None else p.refined_eps
        if np.hypot(si.max() - si.min(), ci.max() - ci.min()) > eps:
            return None
        # 4. stall: the newest inliers no longer move up-flow (window is in time order)
        k = min(p.refined_n_stall, n_in - 1)
        if k > 0 and si[-k:].max() - si[:-k].max() > p.refined_progress_tol:
            return None
        # 5. no recent detection clearly up-flow of the zone, in its cross-flow band
        t_new = w[-1].t_last
        recent = [q for q in self.history if q.t_last >= t_new - p.refined_history_s]
        hs, hc = frame.to_frame(np.array([q.x for q in recent]), np.array([q.y for q in recent]))
        band = np.abs(hc - float(np.median(ci))) <= p.refined_cross_band
        if np.any(band & (hs > si.max() + p.refined_upflow_margin)):
            return None
        # 6. up-flow-corrected estimate
        s_hat = float(np.quantile(si, p.refined_along_quantile)) + p.refined_along_offset
        c_hat = float(np.median(ci))
        x, y = frame.to_map(s_hat, c_hat)
        return x, y, n_in
