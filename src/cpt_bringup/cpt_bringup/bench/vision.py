"""Benchmark of Source-Verification: verify() frames/s at 640×480 on one core."""

from __future__ import annotations

import time

KEYS = ["vision_fps"]


def _rate(fn, frames, min_s: float) -> float:
    n, t0 = 0, time.perf_counter()
    while True:
        for f in frames:
            fn(f)
        n += len(frames)
        dt = time.perf_counter() - t0
        if dt >= min_s:
            return n / dt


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
