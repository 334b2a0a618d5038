"""Rendered test frames shared by the tests of every package (like ``numpy.testing``).

A downward camera 2 m above the seabed: the source object in view with its plume, the plume alone
(its source 6 m behind the view) and an empty seabed. Seeded, so every test sees the same pixels.
"""

from __future__ import annotations

import math

import numpy as np

from cpt_sim.core.camera import CameraParams, SceneObject, render
from cpt_vision.core.evaluate import meander_filaments

CAM = CameraParams(altitude=2.0, tilt=0.2)
POSE = (0.0, 0.0, 0.3)
SOURCE = SceneObject(0.6 * math.cos(0.3), 0.6 * math.sin(0.3), 0.22, (255, 0, 170))


def frame_with_source():
    fil = meander_filaments((SOURCE.x, SOURCE.y), 0.3 + 0.2, 8.0, 150, np.random.default_rng(5))
    out = render(CAM, POSE, SOURCE, fil, 8.3e8, np.random.default_rng(1), turbidity=0.2)
    assert out.image.shape == (CAM.height, CAM.width, 3) and out.image.dtype == np.uint8
    assert out.source_mask.any(), "the frame must show the source"
    return out


def frame_plume_only():
    rng = np.random.default_rng(5)
    d = rng.uniform(0.0, 14.0, 200)
    lat = rng.normal(0.0, 0.02 + 0.02 * d)
    x = (d - 6.0) * math.cos(0.3) - lat * math.sin(0.3)
    y = (d - 6.0) * math.sin(0.3) + lat * math.cos(0.3)
    return render(CAM, POSE, None, (x, y, 0.004 + 0.004 * d), 8.3e8, np.random.default_rng(2), turbidity=0.2)


def frame_empty():
    out = render(CAM, POSE, None, None, 8.3e8, np.random.default_rng(3), turbidity=0.2)
    assert not out.source_mask.any(), "the empty seabed must not show the source"
    return out
