"""Downward-looking underwater pinhole camera: renders the seabed, the source object and the dye plume.

Image formation follows the usual simplified underwater model (Jaffe 1990; McGlamery 1980;
Akkaynak & Treibitz 2018): per colour channel c and per pixel at range d,

    I_c = J_c · exp(−β_c d) + B∞_c · (1 − exp(−β_c d)),

where J_c is the radiance leaving the seabed (albedo × irradiance from ambient downwelling light
plus the vehicle's lamp, whose light is itself attenuated over d), β_c the attenuation coefficient
(red largest: red is lost first) and B∞_c the veiling light (backscatter) that grows with turbidity.
Then natural vignetting (cos⁴), auto-exposure, shot/read noise and an sRGB-like gamma give uint8.

Geometry: the camera sits at ``altitude`` m above a flat seabed (z = 0), looking straight down when
``tilt`` = 0 and pitched forward (towards the vehicle heading) by ``tilt`` rad otherwise. Image axes:
u right, v down; at tilt 0 the top of the image points along the heading. Map frame ENU, yaw CCW
from +x.

The dye is a thin layer on the seabed whose optical depth is proportional to the column integral of
the filament plume (pompy/Farrell normalised form): Σ_i Q / (2π R_i²) · exp(−|p − p_i|² / (2 R_i²)),
with R_i² the filament's r2. It is evaluated on a coarse grid of ground points and upsampled.

Pure functions; deterministic given the ``numpy.random.Generator``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from cpt_ros.fields import check, spec

__all__ = [
    "CameraParams",
    "WaterParams",
    "SceneObject",
    "Rendered",
    "CameraScene",
    "render",
    "render_view",
    "camera_pose",
    "in_view",
    "camera_info",
    "ground_points",
    "dye_column",
    "srgb_to_linear",
]


@dataclass(frozen=True)
class CameraParams:
    """Pinhole intrinsics (pixels) and mounting pose of the camera.

    Attributes
    ----------
    fx, fy : focal lengths, px.
    cx, cy : principal point, px.
    width, height : image size, px (at most 8192: one frame is width x height x 3 bytes and more
        in float32 working arrays).
    altitude : camera height above the seabed, m.
    tilt : forward pitch from nadir, rad (0 = straight down; below 90° so the seabed is in view).
    max_range : m; rays that miss the seabed see only water beyond this.
    """

    fx: float = spec(500.0, lo=0.0, hi=1e5, strict=True, unit="px")
    fy: float = spec(500.0, lo=0.0, hi=1e5, strict=True, unit="px")
    cx: float = spec(319.5, lo=-1e5, hi=1e5, unit="px")
    cy: float = spec(239.5, lo=-1e5, hi=1e5, unit="px")
    width: int = spec(640, lo=1, hi=8192, unit="px")
    height: int = spec(480, lo=1, hi=8192, unit="px")
    altitude: float = spec(3.0, lo=0.0, hi=1000.0, strict=True, unit="m")
    tilt: float = spec(0.0, lo=-1.5, hi=1.5, unit="rad")
    max_range: float = spec(40.0, lo=0.0, hi=1e4, strict=True, unit="m")

    def __post_init__(self):
        check(self)


@dataclass(frozen=True)
class WaterParams:
    """Optical properties of the water, lighting and sensor (dimensionless unless stated).

    beta: clear-water attenuation per channel R, G, B, 1/m (coastal water; red largest).
    beta_turbid: extra attenuation per unit turbidity, 1/m (particles scatter nearly neutrally).
    veil: veiling-light colour B∞ per unit light level (blue-green).
    ambient: downwelling light at the seabed, per channel (already filtered by the water above).
    lamp: vehicle lamp power (1 = unit irradiance at nadir at 2 m, before attenuation); lamp_k: spot
    sharpness, irradiance ∝ cos(angle off axis)**lamp_k.
    exposure: target mean linear intensity of auto-exposure. noise: read-noise std (linear, after
    gain); shot: shot-noise variance per unit intensity.
    """

    beta: tuple[float, float, float] = spec((0.42, 0.075, 0.055), lo=0.0, hi=100.0, unit="1/m")
    beta_turbid: tuple[float, float, float] = spec((0.22, 0.22, 0.24), lo=0.0, hi=100.0, unit="1/m")
    veil: tuple[float, float, float] = spec((0.06, 0.32, 0.40), lo=0.0, hi=100.0)
    ambient: tuple[float, float, float] = spec((0.05, 0.30, 0.40), lo=0.0, hi=100.0)
    lamp: float = spec(1.0, lo=0.0, hi=1e4)
    lamp_k: float = spec(4.0, lo=0.0, hi=1e3)
    exposure: float = spec(0.20, lo=0.0, hi=1.0, strict=True)
    noise: float = spec(0.006, lo=0.0, hi=1.0)
    shot: float = spec(0.0015, lo=0.0, hi=1.0)
    blur_sigma: float = spec(0.7, lo=0.0, hi=50.0, unit="px")  # forward scatter / optics, grows with turbidity

    def __post_init__(self):
        check(self)


@dataclass(frozen=True)
class SceneObject:
    """A flat object on the seabed: disc (``size`` = radius, m) or square (``size`` = half side, m).

    rgb: its colour in air under white light, sRGB uint8.
    """

    x: float
    y: float
    size: float
    rgb: tuple[int, int, int]
    shape: str = "disc"
    yaw: float = 0.0  # rad, squares only


@dataclass
class Rendered:
    """A rendered frame and its ground truth.

    image: H×W×3 uint8 RGB. source_mask / plume_mask: H×W bool (pixels showing the source object,
    pixels where the dye opacity ≥ ``plume_alpha``). dye_alpha: H×W float32 opacity in [0, 1].
    range_m: H×W float32 distance from the camera to the seen point, m.
    """

    image: np.ndarray
    source_mask: np.ndarray
    plume_mask: np.ndarray
    dye_alpha: np.ndarray
    range_m: np.ndarray = field(repr=False)


DEFAULT_SOURCE_RGB = (255, 0, 170)  # saturated magenta: rare on sand, rocks, weed
DEFAULT_DYE_RGB = (150, 230, 40)  # fluorescein-like yellow-green


def srgb_to_linear(rgb) -> np.ndarray:
    """sRGB uint8 (…, 3) → linear [0, 1] float32."""
    c = np.asarray(rgb, dtype=np.float32) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4).astype(np.float32)


_GAMMA_LUT = None


def _encode_srgb(lin: np.ndarray) -> np.ndarray:
    """Linear [0, 1] float32 → sRGB uint8 via a 4096-entry table (fast and exact to 1/255)."""
    global _GAMMA_LUT
    if _GAMMA_LUT is None:
        x = np.linspace(0.0, 1.0, 4096)
        s = np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055)
        _GAMMA_LUT = np.clip(np.round(s * 255.0), 0, 255).astype(np.uint8)
    idx = np.clip(lin * 4095.0 + 0.5, 0, 4095).astype(np.int32)
    return _GAMMA_LUT[idx]


def camera_info(params: CameraParams) -> dict:
    """sensor_msgs/CameraInfo-style dict: K (3×3), D (plumb_bob, zeros), R, P (3×4), width, height."""
    K = [params.fx, 0.0, params.cx, 0.0, params.fy, params.cy, 0.0, 0.0, 1.0]
    P = [params.fx, 0.0, params.cx, 0.0, 0.0, params.fy, params.cy, 0.0, 0.0, 0.0, 1.0, 0.0]
    return {
        "width": params.width,
        "height": params.height,
        "distortion_model": "plumb_bob",
        "D": [0.0] * 5,
        "K": K,
        "R": [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        "P": P,
    }


@functools.lru_cache(maxsize=16)
def _rays(params: CameraParams, step: int = 1):
    """Ground offsets in the body frame (forward, left; m), range (m), hit flag, cos(off-axis angle).

    For every ``step``-th pixel centre. Depends only on the params, hence cached.
    """
    u = np.arange(0, params.width, step, dtype=np.float32) + (step - 1) / 2.0
    v = np.arange(0, params.height, step, dtype=np.float32) + (step - 1) / 2.0
    a = ((u - params.cx) / params.fx)[None, :]
    b = ((v - params.cy) / params.fy)[:, None]
    st, ct = math.sin(params.tilt), math.cos(params.tilt)
    # camera axes in the body frame (x forward, y left, z up): x_c = −y, y_c = (−cos t, 0, −sin t),
    # z_c = (sin t, 0, −cos t); ray = a·x_c + b·y_c + z_c
    down = b * st + ct  # −z component of the ray
    norm = np.sqrt(1.0 + a * a + b * b)
    hit = down > 1e-6
    t = np.where(hit, params.altitude / np.where(hit, down, 1.0), np.inf)
    rng_m = np.minimum(t * norm, params.max_range)
    hit = hit & (t * norm <= params.max_range)
    t = np.minimum(t, params.max_range / norm)
    fwd = (t * (st - b * ct)) * np.ones_like(a)
    left = (-t * a) * np.ones_like(b)
    cos_axis = np.broadcast_to(1.0 / norm, fwd.shape)
    out = tuple(np.ascontiguousarray(x, dtype=np.float32) for x in (fwd, left, rng_m * np.ones_like(a), cos_axis))
    hit = np.ascontiguousarray(np.broadcast_to(hit, fwd.shape))
    for x in out:
        x.setflags(write=False)
    hit.setflags(write=False)
    return out[0], out[1], out[2], hit, out[3]


def ground_points(params: CameraParams, pose, step: int = 1):
    """Map-frame ground points (X, Y; m) seen by each ``step``-th pixel, their range (m) and hit flag."""
    x, y, yaw = pose
    fwd, left, rng_m, hit, _ = _rays(params, step)
    c, s = math.cos(yaw), math.sin(yaw)
    X = (x + c * fwd - s * left).astype(np.float32)
    Y = (y + s * fwd + c * left).astype(np.float32)
    return X, Y, rng_m, hit


def dye_column(X: np.ndarray, Y: np.ndarray, filaments, q: float, chunk: int = 256) -> np.ndarray:
    """Column-integrated filament concentration Σ Q/(2π R²)·exp(−r²/(2R²)) at points (X, Y) (units of Q per m²).

    filaments: (x, y, r2) arrays in the map frame (r2 = R², m²). Filaments more than 4 R beyond the
    points' bounding box are culled first (they contribute < e⁻⁸).
    """
    fx, fy, fr2 = (np.asarray(f, dtype=np.float64).ravel() for f in filaments)
    out = np.zeros(X.shape, dtype=np.float64)
    if fx.size == 0:
        return out.astype(np.float32)
    pad = 4.0 * np.sqrt(fr2)
    keep = (fx + pad >= X.min()) & (fx - pad <= X.max()) & (fy + pad >= Y.min()) & (fy - pad <= Y.max())
    fx, fy, fr2 = fx[keep], fy[keep], fr2[keep]
    px = X.ravel().astype(np.float64)[:, None]
    py = Y.ravel().astype(np.float64)[:, None]
    acc = out.ravel()
    for i in range(0, fx.size, chunk):
        r2 = fr2[i:i + chunk][None, :]
        d2 = (px - fx[i:i + chunk][None, :]) ** 2 + (py - fy[i:i + chunk][None, :]) ** 2
        acc += (np.exp(-d2 / (2.0 * r2)) * (q / (2.0 * np.pi * r2))).sum(axis=1)
    return acc.reshape(X.shape).astype(np.float32)


@functools.lru_cache(maxsize=8)
def _seabed_tile(seed: int, size: int = 1024):
    """Periodic sand albedo tile (size×size×3, linear float32) at 1 cm per texel; deterministic in ``seed``."""
    rng = np.random.default_rng(seed)
    fy = np.fft.fftfreq(size)[:, None]
    fx = np.fft.fftfreq(size)[None, :]
    f = np.sqrt(fx * fx + fy * fy) + 1e-9

    def band(scale_texels: float, amp: float) -> np.ndarray:
        spec = np.fft.fft2(rng.standard_normal((size, size)))
        filt = np.exp(-0.5 * (f * scale_texels) ** 2) - np.exp(-0.5 * (f * scale_texels * 3.0) ** 2)
        g = np.real(np.fft.ifft2(spec * filt))
        return amp * g / (g.std() + 1e-12)

    lum = 1.0 + band(2.0, 0.10) + band(8.0, 0.08) + band(40.0, 0.10) + band(150.0, 0.08)
    theta = rng.uniform(0, np.pi)
    yy, xx = np.mgrid[0:size, 0:size].astype(np.float32)
    k = np.round(size / rng.uniform(12.0, 20.0))  # ripples ≈ 12–20 cm, an integer number per tile
    ripple = np.sin(2 * np.pi * k * (xx * np.cos(theta) + yy * np.sin(theta)) / size + band(60.0, 1.5))
    lum = lum + 0.06 * ripple
    # pebbles and shell fragments: darker or lighter specks of 1–4 cm
    n = int(size * size / 2500)
    px, py = rng.integers(0, size, n), rng.integers(0, size, n)
    specks = np.zeros((size, size), np.float32)
    for x0, y0, r, val in zip(px, py, rng.uniform(0.6, 2.0, n), rng.uniform(-0.45, 0.35, n), strict=True):
        cv2.circle(specks, (int(x0), int(y0)), int(round(r)), float(val), -1)
    lum = np.clip(lum + specks, 0.25, 1.8)
    tint = 1.0 + band(120.0, 0.02)
    base = srgb_to_linear((190, 174, 132))
    tile = np.stack([base[0] * lum * tint, base[1] * lum, base[2] * lum / tint], axis=-1).astype(np.float32)
    tile.setflags(write=False)
    return tile


def _object_mask(obj: SceneObject, X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    dx, dy = X - np.float32(obj.x), Y - np.float32(obj.y)
    if obj.shape == "disc":
        return dx * dx + dy * dy <= np.float32(obj.size * obj.size)
    if obj.shape == "square":
        c, s = math.cos(obj.yaw), math.sin(obj.yaw)
        return (np.abs(c * dx + s * dy) <= obj.size) & (np.abs(-s * dx + c * dy) <= obj.size)
    raise ValueError(f"unknown object shape {obj.shape!r} (disc | square)")


def render(
    params: CameraParams,
    pose,
    source: SceneObject | None,
    filaments=None,
    q: float = 8.3e8,
    rng: np.random.Generator | None = None,
    *,
    water: WaterParams = WaterParams(),
    turbidity: float = 0.0,
    dye_rgb=DEFAULT_DYE_RGB,
    dye_kappa: float = 3e-10,
    dye_alpha_max: float = 0.7,
    plume_alpha: float = 0.25,
    clutter: tuple[SceneObject, ...] = (),
    seabed_seed: int = 0,
    seabed_tint: tuple[float, float, float] = (1.0, 1.0, 1.0),
    coarse_step: int = 8,
) -> Rendered:
    """Render one RGB frame (H×W×3 uint8) and its ground-truth masks.

    pose: vehicle (x, y, yaw) in the map frame (m, m, rad). source: the source object (None: absent).
    filaments: (x, y, r2) arrays (m, m, m²) in the map frame, e.g. ``world.filaments()``; q: release per
    filament (same units as the plume model's Q). turbidity: ≥ 0, 0 = clear coastal water, 1 = murky.
    dye_kappa: optical depth per unit column density (m²/Q); opacity = dye_alpha_max·(1 − exp(−τ)).
    clutter: other objects on the seabed (rocks, rusty debris). The dye column is evaluated every
    ``coarse_step`` pixels and upsampled bilinearly. ``rng`` drives only the sensor noise.
    """
    rng = np.random.default_rng(0) if rng is None else rng
    H, W = params.height, params.width
    X, Y, rng_m, hit = ground_points(params, pose, 1)
    cos_axis = _rays(params, 1)[4]

    # seabed albedo from the periodic tile (1 cm texels)
    tile = _seabed_tile(int(seabed_seed))
    n = tile.shape[0]
    mx = np.mod(X * np.float32(100.0), np.float32(n))
    my = np.mod(Y * np.float32(100.0), np.float32(n))
    albedo = cv2.remap(tile, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_WRAP)
    albedo *= np.asarray(seabed_tint, np.float32)

    for obj in clutter:
        m = _object_mask(obj, X, Y)
        albedo[m] = srgb_to_linear(obj.rgb) * (0.85 + 0.3 * albedo[m, 1:2] / max(float(tile[..., 1].mean()), 1e-6))
    src_geom = np.zeros((H, W), bool)
    if source is not None:
        src_geom = _object_mask(source, X, Y) & hit
        albedo[src_geom] = srgb_to_linear(source.rgb)

    # dye: coarse grid of ground points → opacity → bilinear upsample
    if filaments is not None and len(filaments[0]) > 0:
        Xc, Yc, _, _ = ground_points(params, pose, coarse_step)
        col = dye_column(Xc, Yc, filaments, q)
        alpha_c = (dye_alpha_max * (1.0 - np.exp(-dye_kappa * col))).astype(np.float32)
        alpha = cv2.resize(alpha_c, (W, H), interpolation=cv2.INTER_LINEAR)
        alpha[~hit] = 0.0
    else:
        alpha = np.zeros((H, W), np.float32)
    dye = srgb_to_linear(dye_rgb)
    albedo += alpha[..., None] * (dye - albedo)

    # light: ambient + lamp (spot on the optical axis, inverse-square, cosine incidence), both attenuated
    beta = np.asarray(water.beta, np.float32) + np.float32(turbidity) * np.asarray(water.beta_turbid, np.float32)
    d = rng_m[..., None]
    trans = np.exp(-beta * d)
    incidence = np.clip(params.altitude / np.maximum(rng_m, 1e-3), 0.0, 1.0)
    lamp = water.lamp * cos_axis ** water.lamp_k * incidence * (2.0 / np.maximum(rng_m, 0.3)) ** 2
    irradiance = np.asarray(water.ambient, np.float32) + lamp[..., None] * trans
    direct = albedo * irradiance * trans
    direct[~hit] = 0.0
    light_level = float(np.mean(water.ambient)) + 0.35 * water.lamp
    veil = np.asarray(water.veil, np.float32) * np.float32(light_level * (0.6 + 1.0 * turbidity))
    img = direct + veil * (1.0 - trans)

    # natural vignetting, forward-scatter blur, auto-exposure, noise, gamma
    img *= (cos_axis ** 4)[..., None]
    sigma = water.blur_sigma * (1.0 + 1.5 * turbidity)
    if sigma > 0.05:
        img = cv2.GaussianBlur(img, (0, 0), sigma)
    gain = np.clip(water.exposure / max(float(img.mean()), 1e-6), 0.1, 60.0)
    img *= np.float32(gain)
    noise_std = np.sqrt(water.shot * np.clip(img, 0.0, None) + water.noise ** 2).astype(np.float32)
    img += noise_std * rng.standard_normal(img.shape, dtype=np.float32)
    image = _encode_srgb(np.clip(img, 0.0, 1.0))

    source_mask = src_geom & (alpha < 0.5)
    plume_mask = (alpha >= plume_alpha) & ~source_mask
    return Rendered(image=image, source_mask=source_mask, plume_mask=plume_mask, dye_alpha=alpha, range_m=rng_m)


@dataclass(frozen=True)
class CameraScene:
    """What the simulated camera sees besides the plume: the source object, water, seabed, clutter.

    Attributes
    ----------
    source_rgb : colour of the source object in air, sRGB 8-bit (the verifier's pattern colour).
    source_size : radius (disc) or half side (square) of the source object, m.
    source_shape : disc | square.
    source_visible : False renders the seabed without the object (a negative control).
    dye_rgb : colour of the dye in air, sRGB 8-bit.
    turbidity : >= 0; 0 = clear coastal water, 1 = murky.
    mount_forward, mount_left : camera position on the vehicle, m, body frame (x forward, y left).
    seabed_seed : which of the periodic sand tiles.
    clutter : other objects on the seabed (map frame).
    """

    source_rgb: tuple[int, int, int] = spec(DEFAULT_SOURCE_RGB, lo=0, hi=255, integer=True)
    source_size: float = spec(0.25, lo=0.0, hi=100.0, strict=True, unit="m")
    source_shape: str = spec("disc", choices=("disc", "square"))
    source_visible: bool = spec(True)
    dye_rgb: tuple[int, int, int] = spec(DEFAULT_DYE_RGB, lo=0, hi=255, integer=True)
    turbidity: float = spec(0.2, lo=0.0, hi=10.0)
    mount_forward: float = spec(0.0, lo=-100.0, hi=100.0, unit="m")
    mount_left: float = spec(0.0, lo=-100.0, hi=100.0, unit="m")
    seabed_seed: int = spec(0, lo=0, hi=2**31 - 1)
    water: WaterParams = WaterParams()
    clutter: tuple[SceneObject, ...] = ()

    def __post_init__(self):
        check(self)


def camera_pose(vehicle_pose, scene: CameraScene = CameraScene()) -> tuple[float, float, float]:
    """Camera (x, y, yaw) in the map frame from the vehicle's (x, y, yaw, ...) and the mounting offset."""
    x, y, yaw = (float(v) for v in tuple(vehicle_pose)[:3])
    c, s = math.cos(yaw), math.sin(yaw)
    return (x + c * scene.mount_forward - s * scene.mount_left, y + s * scene.mount_forward + c * scene.mount_left, yaw)


def in_view(params: CameraParams, pose, point, margin_px: float = 0.0) -> bool:
    """Whether the seabed point (x, y) (map frame, m) projects inside the image of a camera at ``pose``.

    ``margin_px`` > 0 demands that much room to the image border (e.g. the source radius in pixels).
    """
    x, y, yaw = pose
    dx, dy = float(point[0]) - x, float(point[1]) - y
    c, s = math.cos(yaw), math.sin(yaw)
    fwd, left = c * dx + s * dy, -s * dx + c * dy
    st, ct = math.sin(params.tilt), math.cos(params.tilt)
    # camera frame of _rays: x_c = −left, y_c = −(forward·cos t + up·sin t)... with the point at z = −altitude
    h = params.altitude
    xc = -left
    yc = -ct * fwd + st * h
    zc = st * fwd + ct * h
    if zc <= 1e-6 or math.hypot(math.hypot(fwd, left), h) > params.max_range:
        return False
    u = params.cx + params.fx * xc / zc
    v = params.cy + params.fy * yc / zc
    return (margin_px - 0.5 <= u <= params.width - 0.5 - margin_px) and (margin_px - 0.5 <= v <= params.height - 0.5 - margin_px)


def render_view(world, params: CameraParams = CameraParams(), scene: CameraScene = CameraScene(),
                rng: np.random.Generator | None = None) -> Rendered:
    """Render what the vehicle's camera sees now in a ``cpt_sim.core.world.World``.

    Uses the world's true vehicle pose (``world.vehicle_state()``, plus the scene's mounting
    offset), its live filaments (``world.filaments()``, release ``world.params.plume.q``) and the
    true source position (``world.params.plume.source``) for the source object. ``rng`` drives
    only the sensor noise (pass the simulator's camera stream; None = a fixed generator).
    """
    pose = camera_pose(world.vehicle_state(), scene)
    plume = world.params.plume
    sx, sy = (float(v) for v in plume.source)
    source = SceneObject(sx, sy, scene.source_size, tuple(scene.source_rgb), scene.source_shape) if scene.source_visible else None
    fx, fy, fr2 = world.filaments()
    filaments = (np.array(fx, copy=True), np.array(fy, copy=True), np.array(fr2, copy=True))
    return render(params, pose, source, filaments, float(plume.q), rng, water=scene.water,
                  turbidity=scene.turbidity, dye_rgb=scene.dye_rgb, clutter=tuple(scene.clutter),
                  seabed_seed=scene.seabed_seed)
