import math

import numpy as np
import pytest

from cpt_vision.core.baseline import crisp_verify
from cpt_vision.core.evaluate import EvalSpec, evaluate
from cpt_vision.core.image import ImageError, check_rgb
from cpt_vision.core.verify import VerifyParams, verify


def test_verdict_true_on_a_rendered_frame_with_the_source(frame_with_source):
    v = verify(frame_with_source.image)
    assert v.verified
    assert 0.3 < v.confidence <= 1.0
    gt = frame_with_source.source_mask
    iou = np.count_nonzero((v.mask > 0) & gt) / np.count_nonzero((v.mask > 0) | gt)
    assert iou > 0.8
    vs, us = np.nonzero(gt)
    assert v.blob_centroid == pytest.approx((us.mean(), vs.mean()), abs=5.0)


def test_verdict_false_without_the_source(frame_empty):
    v = verify(frame_empty.image)
    assert not v.verified
    assert v.confidence < 0.3


def test_verdict_false_with_the_plume_only(frame_plume_only):
    assert frame_plume_only.plume_mask.sum() > 5000  # the dye really is in view
    v = verify(frame_plume_only.image)
    assert not v.verified


def test_require_plume_needs_dye_touching_the_source(frame_with_source, frame_empty):
    p = VerifyParams(require_plume=True)
    v = verify(frame_with_source.image, p)
    assert v.plume_touches and v.verified
    assert v.plume_mask is not None and v.plume_mask.any()
    assert not verify(frame_empty.image, p).verified


def test_as_dict_is_json_ready(frame_empty):
    d = verify(frame_empty.image).as_dict()
    assert set(d) >= {"verified", "confidence", "matched_fraction", "blob_area_px", "blob_u", "blob_v"}
    assert d["blob_u"] is None or not math.isnan(d["blob_u"])


@pytest.mark.parametrize(
    "bad",
    [
        np.zeros((10, 10, 3), np.float32),
        np.zeros((10, 10), np.uint8),
        np.zeros((10, 10, 4), np.uint8),
        np.zeros((0, 10, 3), np.uint8),
        np.zeros((10, 20, 3), np.uint8)[:, ::2],
        [[1, 2, 3]],
    ],
    ids=["float", "mono", "rgba", "empty", "strided", "list"],
)
def test_bad_images_raise_a_clear_image_error(bad):
    with pytest.raises(ImageError):
        verify(bad)
    with pytest.raises(ValueError):  # ImageError is a ValueError for callers that catch that
        check_rgb(bad)


def test_crisp_baseline_runs_on_the_same_frames(frame_with_source, frame_empty):
    assert crisp_verify(frame_with_source.image).verified
    assert not crisp_verify(frame_empty.image).verified


def test_small_evaluation_fuzzy_beats_the_crisp_baseline():
    r = evaluate(EvalSpec(n=40, seed=3))
    assert r["n"] == 40 and r["n_source"] > 10
    assert r["accuracy"] >= 0.9
    assert r["accuracy"] + r["iou"] > r["baseline_accuracy"] + r["baseline_iou"]
    assert r["iou"] > r["baseline_raw_iou"]


def test_image_buffer_conversion_handles_encodings_and_rejects_bad_ones(frame_empty):
    from cpt_vision.core.image import rgb_from_buffer

    rgb = frame_empty.image
    h, w, _ = rgb.shape
    np.testing.assert_array_equal(rgb_from_buffer(rgb.tobytes(), h, w, "rgb8", 3 * w), rgb)
    np.testing.assert_array_equal(rgb_from_buffer(rgb[..., ::-1].tobytes(), h, w, "bgr8", 3 * w), rgb)
    padded = np.zeros((h, 3 * w + 4), np.uint8)
    padded[:, : 3 * w] = rgb.reshape(h, -1)
    np.testing.assert_array_equal(rgb_from_buffer(padded.tobytes(), h, w, "rgb8", 3 * w + 4), rgb)
    for args in [(b"", 0, 0, "rgb8", 0), (rgb.tobytes()[:100], h, w, "rgb8", 3 * w), (rgb.tobytes(), h, w, "16UC1", 2 * w)]:
        with pytest.raises(ImageError):
            rgb_from_buffer(*args)


def _iou(mask, gt):
    return np.count_nonzero((mask > 0) & gt) / np.count_nonzero((mask > 0) | gt)


def test_mask_grows_into_the_part_of_the_source_the_dye_veils():
    from dataclasses import replace

    from cpt_sim.core.camera import CameraParams, SceneObject, render
    from cpt_vision.core.evaluate import meander_filaments

    src = SceneObject(0.0, 0.0, 0.25, (255, 0, 170))
    fil = meander_filaments((0.0, 0.0), 0.0, 6.0, 150, np.random.default_rng(2))
    out = render(CameraParams(altitude=1.5), (0.0, 0.0, 0.0), src, fil, 8.3e8, np.random.default_rng(4), turbidity=0.1)
    veiled = out.source_mask & (out.dye_alpha > 0.1)
    assert veiled.sum() > 0.2 * out.source_mask.sum()  # the dye really covers a good part of the object
    plain = verify(out.image, replace(VerifyParams(), veil_alpha=0.0))
    grown = verify(out.image)
    assert grown.verified and plain.verified
    assert _iou(grown.mask, out.source_mask) > _iou(plain.mask, out.source_mask) + 0.05
    assert np.count_nonzero((grown.mask > 0) & veiled) > 1.4 * np.count_nonzero((plain.mask > 0) & veiled)


def test_background_sample_leaves_out_a_dye_plume_covering_most_of_the_frame():
    from cpt_vision.core.colour import background_sample

    # sand under water; a dye plume of varying opacity (so of varying colour) over two thirds of it
    sand, dye = np.array([120.0, 150.0, 140.0]), np.array([110.0, 200.0, 110.0])
    alpha = np.zeros((240, 320, 1))
    alpha[:, 100:, 0] = np.linspace(0.15, 0.9, 220)
    img = np.round(sand + alpha * (dye - sand)).astype(np.uint8)
    sub = background_sample(img)
    everything = background_sample(img, dye_margin=None)
    assert np.abs(np.median(everything, axis=0) - sand).max() > 15  # the plain median is dye
    assert np.abs(np.median(sub, axis=0) - sand).max() <= 2  # the sample's median is the sand
    assert sub[:, 1].max() < 170  # only faint dye (opacity < ~0.4) stays in


def test_two_stage_verdict_matches_the_full_frame_one(frame_with_source, frame_empty, frame_plume_only):
    from dataclasses import replace

    full = replace(VerifyParams(), two_stage=False)
    for f in (frame_with_source, frame_empty, frame_plume_only):
        a, b = verify(f.image), verify(f.image, full)
        assert a.verified == b.verified
        assert a.blob_area_px == b.blob_area_px and a.mean_degree == pytest.approx(b.mean_degree)
        if b.blob_area_px:
            assert a.blob_centroid == pytest.approx(b.blob_centroid)
            np.testing.assert_array_equal(a.mask, b.mask)


def test_large_blobs_need_a_higher_mean_degree():
    from cpt_vision.core.verify import required_degree

    p = VerifyParams()
    assert required_degree(100, p) == p.min_degree
    assert required_degree(p.large_to_px * 2, p) == pytest.approx(p.min_degree_large)
    mid = required_degree(0.5 * (p.large_from_px + p.large_to_px), p)
    assert p.min_degree < mid < p.min_degree_large
