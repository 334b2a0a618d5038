"""Benchmark of Source-Verification: verify() frames/s at 640×480 on one core (best round of several)."""

from __future__ import annotations

import math
import time

KEYS = ["vision_fps"]


def _rate(fn, frames, min_s: float, min_rounds: int = 5) -> float:
    """Frames/s of the best round over the frames (the machine may be shared: best-of-N, not the mean)."""
    best, rounds, t_start = math.inf, 0, time.perf_counter()
    while rounds < min_rounds or time.perf_counter() - t_start < min_s:
        t0 = time.perf_counter()
        for f in frames:
            fn(f)
        best = min(best, time.perf_counter() - t0)
        rounds += 1
    return len(frames) / best


def run(quick: bool = False) -> dict:
    import cv2
    import numpy as np

    from cpt_vision.core.baseline import crisp_verify
    from cpt_vision.core.evaluate import EvalSpec, generate
    from cpt_vision.core.verify import verify

    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)  # the one-core figure
    try:
        from cpt_sim.core.camera import _seabed_tile

        for seed in range(4):  # the evaluation's seabed tiles are made once per process; not render time
            _seabed_tile(seed)
        t0 = time.perf_counter()
        samples = list(generate(EvalSpec(n=4 if quick else 12, seed=7)))
        render_ms = 1e3 * (time.perf_counter() - t0) / len(samples)
        frames = [s.image for s in samples]
        for f in frames:  # warm the tables
            verify(f)
        min_s = 0.5 if quick else 2.0
        fps = _rate(verify, frames, min_s)
        base_fps = _rate(crisp_verify, frames, min_s)
    finally:
        cv2.setNumThreads(threads)
    h, w = frames[0].shape[:2]
    return {"vision_fps": round(fps, 1), "vision_baseline_fps": round(base_fps, 1),
            "vision_render_ms": round(render_ms, 1), "vision_frame_px": f"{w}x{h}",
            "vision_frames": int(np.size(frames, 0))}
