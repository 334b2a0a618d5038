"""cpt's refined declarator: the SIZ_T zone test made robust, with an up-flow source estimate.

Why: SIZ_T declares the *mean* of the N_dec LCDPs, but LCDPs are last detection points, all
down-flow of the source (Sec. III-B, Fig. 5), so the mean is biased down-flow (Table I:
Δx̄ = 3.27 m). A single stray LCDP also keeps the diagonal above ε_T, delaying declarations, and a
tight cluster of LCDPs can form far down-flow where an intermittent, meandering plume is lost and
re-found at the same place again and again (the spurious declarations of Table I).

What, each time an LCDP arrives (all geometry in the mean-flow frame: s up-flow, c cross-flow, from
the LCDPs' low-pass filtered measured flow, so nothing assumes a +x flow):

1. Window: the ``refined_n_dec`` most recent LCDPs in T_last order (SIZ_T's Eq. 1 list).
2. Outliers: LCDPs farther than ``refined_inlier_radius`` from the window's coordinate-wise median
   are outliers; at most ``refined_max_outliers`` are tolerated (the rest must be inliers).
3. Zone test: the inliers' box in the flow frame has diagonal ≤ ``refined_eps`` (default ε_T),
   i.e. Eq. 3 in flow-aligned axes (the plume's natural axes).
4. Plume-physics tests against far-down-flow clusters (both from the plume's growth with distance:
   meander amplitude and filament spread increase down-flow):
   a. narrow plume: at most ``refined_max_long_contacts`` of the window's contacts lasted longer
      than ``refined_long_contact_s`` (T_last − T_first; near the source the plume is crossed within
      one fluorometer sample, down-flow it is wider);
   b. fast re-contact: the window spans at most ``refined_max_span_s`` (near the source the plume
      stays where it is, so it is re-found within a cloverleaf petal; down-flow the meander moves it
      away and re-contacts take much longer).
5. Stall test (the source is reached when LCDPs stop moving up-flow): the most up-flow of the newest
   ``refined_n_stall`` inliers is not more than ``refined_progress_tol`` up-flow of the older inliers.
6. Up-flow history test: no LCDP of the last ``refined_history_s`` seconds (including window
   outliers) lies more than ``refined_upflow_margin`` up-flow of the zone within the cross-flow band
   ``refined_cross_band`` of it: plume was detected further up-flow, so the source is not here.
7. Estimate: s = the ``refined_along_quantile`` quantile of the inliers' s plus
   ``refined_along_offset`` (the remaining gap between the most up-flow LCDPs and the source);
   c = the inliers' median c.
8. Late fallback: once the LCDPs span ``refined_fallback_after_s`` without a declaration, the
   source is taken to be the most up-flow place where contact was lost repeatedly — the most
   up-flow LCDP with at least ``refined_fallback_min_lcdps`` LCDPs (itself included) within
   ``refined_fallback_radius`` — estimated as in 7 from those LCDPs. Every plume detection lies
   down-flow of the source, so after long tracing the up-flow end of the dense LCDPs is the best
   estimate; without such a spot nothing is declared.

Defaults: chosen by Monte Carlo on two 1000-mission batches (``--seed 7`` and ``--seed 2026``,
LCDP streams replayed offline — a declarator does not change the vehicle's path before it declares)
and checked on a third batch; paper.yaml gives each value's one-line reason. ``refined_eps`` None →
ε_T. ``refined_flow_window`` 0: mean flow over all LCDPs (the long-run mean flow is the plume
axis). A test is switched off by a value it can never trip: ``refined_max_long_contacts`` ≥
``refined_n_dec``, ``refined_max_span_s`` or ``refined_fallback_after_s`` ≥ T_max.
"""

from __future__ import annotations

import numpy as np

from .flow_frame import FlowFrame
from .types import Declarator, DeclareParams, LcdpRecord

__all__ = ["Refined"]


class Refined(Declarator):
    """Robust, up-flow-corrected SIZ_T (see module docstring)."""

    method = "refined"

    def __init__(self, params: DeclareParams | None = None) -> None:
        params = params or DeclareParams(method="refined")
        n = params.refined_n_dec
        if n < 1:
            raise ValueError(f"refined_n_dec must be >= 1, got {n}")
        if not 0.0 <= params.refined_along_quantile <= 1.0:
            raise ValueError(f"refined_along_quantile must be in [0, 1], got {params.refined_along_quantile}")
        if params.refined_max_outliers < 0 or params.refined_max_outliers >= n:
            raise ValueError(f"refined_max_outliers must be in [0, refined_n_dec = {n}), got {params.refined_max_outliers}")
        if params.refined_fallback_min_lcdps < 1:
            raise ValueError(f"refined_fallback_min_lcdps must be >= 1, got {params.refined_fallback_min_lcdps}")
        self.n_window = n
        super().__init__(params)

    def window(self) -> tuple[LcdpRecord, ...]:
        """The ``refined_n_dec`` most recent LCDPs, oldest first."""
        return tuple(self.history[-self.n_window :])

    def _evaluate(self) -> tuple[float, float, int] | None:
        return self._zone_estimate() or self._fallback()

    def _zone_estimate(self) -> tuple[float, float, int] | None:
        """Steps 1-7: the robust, physics-checked zone test and its up-flow estimate."""
        p = self.params
        w = self.window()
        if len(w) < self.n_window:
            return None
        frame = FlowFrame.from_lcdps(self.history, p.flow_heading, p.refined_flow_window)
        s, c = frame.to_frame(np.array([q.x for q in w]), np.array([q.y for q in w]))
        # 2. robust centre and inliers
        s_med, c_med = float(np.median(s)), float(np.median(c))
        inl = np.hypot(s - s_med, c - c_med) <= p.refined_inlier_radius
        n_in = int(inl.sum())
        if n_in < self.n_window - p.refined_max_outliers:
            return None
        si, ci = s[inl], c[inl]
        # 3. zone test in the flow frame (Eq. 3 with flow-aligned axes)
        eps = p.eps_t if p.refined_eps is None else p.refined_eps
        if np.hypot(si.max() - si.min(), ci.max() - ci.min()) > eps:
            return None
        # 4a. narrow plume: few long contacts (NaN = T_first unknown counts as short)
        if sum(1 for q in w if q.contact_s > p.refined_long_contact_s) > p.refined_max_long_contacts:
            return None
        # 4b. fast re-contact
        if w[-1].t_last - w[0].t_last > p.refined_max_span_s:
            return None
        # 5. stall: the newest inliers no longer move up-flow (window is in time order)
        k = min(p.refined_n_stall, n_in - 1)
        if k > 0 and si[-k:].max() - si[:-k].max() > p.refined_progress_tol:
            return None
        # 6. no recent detection clearly up-flow of the zone, in its cross-flow band
        t_new = w[-1].t_last
        recent = [q for q in self.history if q.t_last >= t_new - p.refined_history_s]
        hs, hc = frame.to_frame(np.array([q.x for q in recent]), np.array([q.y for q in recent]))
        band = np.abs(hc - float(np.median(ci))) <= p.refined_cross_band
        if np.any(band & (hs > si.max() + p.refined_upflow_margin)):
            return None
        # 7. up-flow-corrected estimate
        s_hat = float(np.quantile(si, p.refined_along_quantile)) + p.refined_along_offset
        c_hat = float(np.median(ci))
        x, y = frame.to_map(s_hat, c_hat)
        return x, y, n_in

    def _fallback(self) -> tuple[float, float, int] | None:
        """Step 8: after long tracing, the most up-flow spot where contact was lost repeatedly."""
        p = self.params
        h = self.history
        if h[-1].t_last - h[0].t_last < p.refined_fallback_after_s:
            return None
        frame = FlowFrame.from_lcdps(h, p.flow_heading, p.refined_flow_window)
        s, c = frame.to_frame(np.array([q.x for q in h]), np.array([q.y for q in h]))
        near = np.hypot(s[:, None] - s[None, :], c[:, None] - c[None, :]) <= p.refined_fallback_radius
        dense = np.flatnonzero(near.sum(axis=1) >= p.refined_fallback_min_lcdps)
        if dense.size == 0:
            return None
        members = near[dense[np.argmax(s[dense])]]
        s_hat = float(np.quantile(s[members], p.refined_along_quantile)) + p.refined_along_offset
        x, y = frame.to_map(s_hat, float(np.median(c[members])))
        return x, y, int(members.sum())
