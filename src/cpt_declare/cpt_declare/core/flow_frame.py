"""The mean-flow frame used by up-flow-aware declarators (joe2005, refined).

s = p·ê_up is the up-flow distance (larger = further up-flow), c = p·ê_cross the cross-flow
coordinate, with ê_up = −(mean flow)/|mean flow| from the LCDPs' low-pass filtered measured flows.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .types import LcdpRecord

__all__ = ["FlowFrame"]


class FlowFrame:
    """Rotation into the (up-flow, cross-flow) frame of the mean measured flow."""

    def __init__(self, flow_heading: float) -> None:
        """``flow_heading``: rad, ENU direction the mean flow goes *to*."""
        self.flow_heading = float(flow_heading)
        a = self.flow_heading + math.pi
        self.up = np.array([math.cos(a), math.sin(a)])
        self.cross = np.array([-self.up[1], self.up[0]])

    @classmethod
    def from_lcdps(cls, lcdps: Sequence[LcdpRecord], fallback: float | None, window: int = 0) -> FlowFrame:
        """Frame of the vector mean of the LCDPs' flows (the last ``window`` with a flow; 0 = all).

        Raises ValueError if no LCDP has a flow and no ``fallback`` heading is configured.
        """
        flows = [(p.flow_u, p.flow_v) for p in lcdps if p.has_flow]
        if window > 0:
            flows = flows[-window:]
        if flows:
            u, v = np.mean(np.asarray(flows), axis=0)
            if math.hypot(u, v) > 1e-9:
                return cls(math.atan2(v, u))
        if fallback is not None:
            return cls(fallback)
        raise ValueError(
            "up-flow-aware declaration needs the measured flow: LCDPs carry no flow_u/flow_v and "
            "declare.flow_heading is not set"
        )

    def to_frame(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(s, c) of map points, m."""
        return x * self.up[0] + y * self.up[1], x * self.cross[0] + y * self.cross[1]

    def to_map(self, s: float, c: float) -> tuple[float, float]:
        """Map point of frame coordinates (s, c), m."""
        p = s * self.up + c * self.cross
        return float(p[0]), float(p[1])
