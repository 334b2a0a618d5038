import numpy as np
import pytest

from cpt_vision.core.colour import preprocess, to_space
from cpt_vision.core.fuzzy import (
    FuzzyParams,
    Terms,
    centroid,
    defuzz_table,
    membership_luts,
    segment,
    trapezoid_terms,
)


def test_trapezoid_memberships_match_hand_values():
    t = Terms(10, 20, 30, 50)
    s, m, lg = trapezoid_terms([0, 10, 15, 20, 25, 30, 40, 50, 200], t)
    np.testing.assert_allclose(s, [1, 1, 0.5, 0, 0, 0, 0, 0, 0])
    np.testing.assert_allclose(m, [0, 0, 0.5, 1, 1, 1, 0.5, 0, 0])
    np.testing.assert_allclose(lg, [0, 0, 0, 0, 0, 0, 0.5, 1, 1])
    np.testing.assert_allclose(s + m + lg, 1.0)


def test_hue_membership_wraps_around_360_degrees():
    # pattern hue 250 (of 256): hue 4 is 10 steps away across the wrap, as close as hue 240
    p = FuzzyParams(pattern_rgb=(255, 0, 40), correct="none")
    luts = membership_luts(p)
    h0 = int(to_space(np.array([[p.pattern_rgb]], np.uint8), "hsv")[0, 0, 0])
    assert luts[0, 0, h0] == 255
    a, b = (h0 + 10) % 256, (h0 - 10) % 256
    assert luts[0, 0, a] == luts[0, 0, b]


def test_bad_breakpoints_are_rejected():
    with pytest.raises(ValueError):
        Terms(20, 10, 30, 40)


def test_centroid_matches_brute_force_integration():
    y = np.linspace(0.0, 1.0, 200001)
    for wm, wu in [(1.0, 0.0), (0.0, 1.0), (0.7, 0.2), (0.3, 0.3), (0.05, 0.9)]:
        un = np.clip((0.7 - y) / 0.4, 0, 1)
        mu = np.maximum(np.minimum(wu, un), np.minimum(wm, 1 - un))
        ref = np.trapezoid(y * mu, y) / np.trapezoid(mu, y)
        assert float(centroid(wm, wu, (0.3, 0.7))) == pytest.approx(ref, abs=1e-6)


def _reference_weights(conv, params):
    """Direct per-pixel evaluation of the rules with float memberships quantised to 8 bits (slow)."""
    pattern = params.matched_rgb
    ph = to_space(np.array([[pattern]], np.uint8), params.space)[0, 0].astype(float)
    h, w, _ = conv.shape
    wm = np.zeros((h, w))
    wu = np.zeros((h, w))
    for i in range(h):
        for j in range(w):
            S, M, L = [], [], []
            for c, t in enumerate(params.channel_terms):
                d = abs(float(conv[i, j, c]) - ph[c])
                if params.space == "hsv" and c == 0:
                    d = min(d, 256.0 - d)
                s, m, lg = (round(255 * float(v)) / 255 for v in trapezoid_terms(d, t))
                S.append(s)
                M.append(m)
                L.append(lg)
            r1 = min(S)
            r2 = max(min(M[0], S[1], S[2]), min(S[0], M[1], S[2]), min(S[0], S[1], M[2]))
            r2 = min(r2, round(255 * params.medium_weight) / 255)
            r3 = max(L)
            r4 = max(min(M[0], M[1]), min(M[0], M[2]), min(M[1], M[2]))
            wm[i, j] = max(r1, r2)
            wu[i, j] = max(r3, r4)
    return wm, wu


@pytest.mark.parametrize("space", ["hsv", "rgb", "lab"])
def test_lut_segmentation_equals_direct_reference(space):
    rng = np.random.default_rng(0)
    img = rng.integers(0, 256, (24, 32, 3), dtype=np.uint8)
    img[:8, :8] = (250, 10, 160)  # make sure some pixels match
    params = FuzzyParams(space=space)
    seg = segment(img, params)
    conv = to_space(preprocess(img, params.correct, params.background_rgb, params.dark_fraction,
                               params.contrast_gain, params.flat_field), space)
    wm, wu = _reference_weights(conv, params)
    np.testing.assert_allclose(seg.w_matched / 255.0, wm, atol=1e-6)
    np.testing.assert_allclose(seg.w_unmatched / 255.0, wu, atol=1e-6)
    y_ref = centroid(wm, wu, params.out_sets)
    y_ref[seg.w_matched == 0] = np.where(wu[seg.w_matched == 0] > 0, y_ref[seg.w_matched == 0], 0.0)
    np.testing.assert_allclose(seg.degree(), y_ref, atol=1e-6)
    np.testing.assert_array_equal(seg.mask > 0, (y_ref >= params.threshold) & (wm > 0))
    # the correction assumes a seabed, which uniform noise is not: the patch matches the raw image
    from dataclasses import replace

    assert segment(img, replace(params, correct="none")).mask[:8, :8].all()


def test_defuzzified_degree_falls_as_unmatched_weight_rises():
    for mode in ("centroid", "weighted"):
        table = defuzz_table(mode, (0.3, 0.7))
        assert np.all(np.diff(table[1:], axis=1) <= 1e-7)
        assert np.all(np.diff(table[:, 1:], axis=0) >= -1e-7)


@pytest.mark.parametrize("correct", ["restore", "contrast", "none"])
def test_staged_correction_equals_prepare_on_the_whole_frame_and_on_a_box(frame_with_source, correct):
    from cpt_vision.core.fuzzy import prepare, stages

    img = frame_with_source.image
    p = FuzzyParams(correct=correct)
    st = stages(img, p)
    full = prepare(img, p)
    np.testing.assert_array_equal(st.region(), full)
    box = (slice(37, 211), slice(101, 390))
    np.testing.assert_array_equal(st.region(box), full[box])
    assert st.half().shape == (img.shape[0] // 2, img.shape[1] // 2, 3)
