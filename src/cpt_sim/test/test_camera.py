import numpy as np
import pytest

from cpt_sim.core.camera import CameraParams, SceneObject, camera_info, dye_column, ground_points, render

SRC = SceneObject(0.0, 0.0, 0.3, (255, 255, 255))


def _source_mean(params, turbidity=0.0):
    out = render(params, (0.0, 0.0, 0.0), SRC, None, 8.3e8, np.random.default_rng(0), turbidity=turbidity)
    return out.image[out.source_mask].astype(float).mean(axis=0), out


def test_red_attenuates_faster_than_blue_with_range():
    near, _ = _source_mean(CameraParams(altitude=1.0))
    far, _ = _source_mean(CameraParams(altitude=5.0))
    # a white target: the red/blue ratio falls with range (auto-exposure rescales the overall level)
    assert far[0] / far[2] < 0.7 * near[0] / near[2]


def test_render_is_deterministic_given_the_generator():
    p = CameraParams(altitude=2.0, tilt=0.3)
    fil = (np.array([0.5, 1.0]), np.array([0.0, 0.1]), np.array([0.02, 0.05]))
    a = render(p, (1.0, 2.0, 0.4), SRC, fil, 8.3e8, np.random.default_rng(7), turbidity=0.3)
    b = render(p, (1.0, 2.0, 0.4), SRC, fil, 8.3e8, np.random.default_rng(7), turbidity=0.3)
    c = render(p, (1.0, 2.0, 0.4), SRC, fil, 8.3e8, np.random.default_rng(8), turbidity=0.3)
    np.testing.assert_array_equal(a.image, b.image)
    assert not np.array_equal(a.image, c.image)
    assert a.image.dtype == np.uint8 and a.image.shape == (480, 640, 3) and a.image.flags.c_contiguous


def test_nadir_camera_sees_the_point_below_at_the_principal_point():
    p = CameraParams(altitude=3.0)
    X, Y, rng_m, hit = ground_points(p, (5.0, -2.0, 1.0))
    v, u = int(round(p.cy)), int(round(p.cx))
    assert X[v, u] == pytest.approx(5.0, abs=0.01) and Y[v, u] == pytest.approx(-2.0, abs=0.01)
    assert rng_m[v, u] == pytest.approx(3.0, abs=0.01) and hit.all()
    # the top of the image looks along the heading (yaw 1 rad)
    assert np.hypot(X[0, u] - 5.0 - np.cos(1.0), Y[0, u] + 2.0 - np.sin(1.0)) < 2.0


def test_turbidity_lowers_contrast_of_the_source():
    clear, a = _source_mean(CameraParams(altitude=3.0), 0.0)
    murky, b = _source_mean(CameraParams(altitude=3.0), 1.0)
    bg_a = a.image[~a.source_mask].astype(float).mean(axis=0)
    bg_b = b.image[~b.source_mask].astype(float).mean(axis=0)
    assert np.abs(murky - bg_b).sum() < np.abs(clear - bg_a).sum()


def test_dye_column_is_the_2d_gaussian_integral_of_a_filament():
    q, r2 = 1.0, 0.04
    x = np.array([[0.0, 0.2]])
    col = dye_column(x, np.zeros_like(x), (np.array([0.0]), np.array([0.0]), np.array([r2])), q)
    assert col[0, 0] == pytest.approx(q / (2 * np.pi * r2), rel=1e-5)
    assert col[0, 1] == pytest.approx(q / (2 * np.pi * r2) * np.exp(-0.04 / (2 * r2)), rel=1e-5)


def test_plume_mask_follows_the_filaments():
    s = np.linspace(0.0, 1.0, 40)
    fil = (s, np.zeros_like(s), np.full_like(s, 0.01))
    out = render(CameraParams(altitude=2.0), (0.0, 0.0, 0.0), None, fil, 8.3e8, np.random.default_rng(0))
    assert out.plume_mask.sum() > 1000
    vs, us = np.nonzero(out.plume_mask)
    assert vs.mean() < 240  # ahead of the vehicle = the top half of the image


def test_camera_info_has_k_d_p_and_size():
    info = camera_info(CameraParams())
    assert info["width"] == 640 and info["height"] == 480
    assert len(info["K"]) == 9 and len(info["P"]) == 12 and len(info["D"]) == 5
    assert info["K"][0] == 500.0 and info["K"][2] == 319.5


def test_in_view_agrees_with_the_rays_of_the_pixels():
    from cpt_sim.core.camera import in_view

    p = CameraParams(altitude=2.0, tilt=0.3)
    pose = (1.0, 2.0, 0.7)
    X, Y, _, _ = ground_points(p, pose)
    for v, u in [(0, 0), (100, 500), (479, 639), (240, 320)]:
        assert in_view(p, pose, (X[v, u], Y[v, u]))
    assert not in_view(p, pose, (X[0, 0], Y[0, 0]), margin_px=2.0)
    assert not in_view(p, pose, (1.0 - 5.0 * np.cos(0.7), 2.0 - 5.0 * np.sin(0.7)))  # 5 m behind


def test_render_view_shows_the_worlds_source_and_plume_from_the_vehicle_pose():
    from dataclasses import replace

    from cpt_sim.core.camera import CameraScene, camera_pose, in_view, render_view
    from cpt_sim.core.params import WorldParams
    from cpt_sim.core.world import World

    wp = WorldParams()
    sx, sy = wp.plume.source
    w = World(replace(wp, start=(sx + 0.5, sy), spin_up_s=5.0), np.random.default_rng(1))
    w.spin_up()
    cam = CameraParams(altitude=2.0)
    assert in_view(cam, camera_pose(w.vehicle_state()), (sx, sy))
    out = render_view(w, cam, CameraScene(), np.random.default_rng(0))
    assert out.image.shape == (480, 640, 3) and out.source_mask.sum() > 1000
    vs, us = np.nonzero(out.source_mask)
    assert abs(us.mean() - 319.5) < 10 and vs.mean() > 240  # behind the vehicle: lower half (dye hides a part)
    assert out.plume_mask.sum() > 0  # the filaments released at the source
    again = render_view(w, cam, CameraScene(), np.random.default_rng(0))
    np.testing.assert_array_equal(out.image, again.image)
    hidden = render_view(w, cam, CameraScene(source_visible=False), np.random.default_rng(0))
    assert not hidden.source_mask.any()
    # a camera mounted 1 m forward sees the source 1 m further back
    fwd = render_view(w, cam, CameraScene(mount_forward=1.0), np.random.default_rng(0))
    assert not fwd.source_mask.any()
