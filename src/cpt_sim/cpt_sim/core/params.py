"""Parameters of the simulated world: plain frozen dataclasses, validated on construction.

Defaults are the paper's values where Li et al. (Sec. IV) fix them, the plume model's reference
values (Farrell et al. 2002 as pompy implements it) where the paper cites it, and documented
choices otherwise (they match ``cpt_bringup/scenarios/paper.yaml``). Frames: ``map`` ENU
(REP-103), x east, y north, yaw in rad CCW from +x; SI units throughout.

Every class raises ``ValueError`` with a one-line message naming the bad field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

# Farrell et al. 2002 corner-noise presets, H(s) = G ω² / (s² + 2ζω s + ω²): (G, ζ, ω).
MEANDER_PRESETS: dict[str, tuple[float, float, float]] = {
    "large": (20.0, 0.1, 0.2),
    "small": (3.0, 0.071, 0.71),
    "none": (0.0, 0.1, 0.2),
}


def _pair(name: str, value) -> tuple[float, float]:
    try:
        a, b = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a pair of numbers, got {value!r}") from None
    if not (math.isfinite(a) and math.isfinite(b)):
        raise ValueError(f"{name} must be finite, got ({a}, {b})")
    return a, b


def _finite(name: str, value, lo: float | None = None, strict: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {v}")
    if lo is not None and (v <= lo if strict else v < lo):
        raise ValueError(f"{name} must be {'>' if strict else '>='} {lo}, got {v}")
    return v


def _set(obj, name: str, value) -> None:
    object.__setattr__(obj, name, value)


@dataclass(frozen=True)
class AreaParams:
    """Operation area (paper Sec. IV: x ∈ [0, 100] m, y ∈ [−50, 50] m); filaments leaving it are removed."""

    x: tuple[float, float] = (0.0, 100.0)
    y: tuple[float, float] = (-50.0, 50.0)

    def __post_init__(self):
        for axis in ("x", "y"):
            lo, hi = _pair(f"area.{axis}", getattr(self, axis))
            if not lo < hi:
                raise ValueError(f"area.{axis} must be (min, max) with min < max (empty area), got ({lo}, {hi})")
            _set(self, axis, (lo, hi))

    @property
    def width(self) -> float:
        return self.x[1] - self.x[0]

    @property
    def height(self) -> float:
        return self.y[1] - self.y[0]

    def contains(self, p: tuple[float, float]) -> bool:
        return self.x[0] <= p[0] <= self.x[1] and self.y[0] <= p[1] <= self.y[1]


@dataclass(frozen=True)
class FlowParams:
    """Stochastic flow field after Farrell et al. 2002, Sec. 3 (pompy ``WindModel``).

    Attributes
    ----------
    mean : (u, v) mean water velocity, m/s, map frame (paper: 2 m/s "left to right"). Any direction.
    K_x, K_y : diffusivities of the interior equation ∂u/∂t = −u u_x − v u_y + ½K_x u_xx + ½K_y u_yy,
        m²/s (ref 10; paper range 1–30).
    grid_spacing : target node spacing Δ, m (ref 5 m ⇒ 21×21 nodes over 100×100 m); the actual
        spacing is the area extent divided evenly.
    meander : corner-noise preset "large" (G=20, ζ=0.1, ω=0.2), "small" (G=3, ζ=0.071, ω=0.71)
        or "none" (G=0: steady uniform flow); ``noise_gain`` / ``noise_damping`` /
        ``noise_bandwidth`` override single values (None = from the preset).
    noise_ref_dt : s. The authors integrate the filter as x += dt·(A x + B n) with n ~ N(0, 1)
        at dt = 0.01 s, which is the Euler–Maruyama form of dx = A x dt + (G√dt_ref) ω² dW.
        We integrate that SDE (exactly, so it is dt-free) with input gain G·√noise_ref_dt, which
        reproduces the authors' corner-noise std at their step (≈ 1.41 m/s for the large meander).
    update_period : s, interval at which the corner noise and the grid are stepped (a multiple of
        dt; 0.1 s default, test_flow shows the flow statistics are unchanged vs. 0.01 s).
    grid_substeps : explicit-Euler steps of the interior per update (1 default).
    """

    mean: tuple[float, float] = (2.0, 0.0)
    K_x: float = 10.0
    K_y: float = 10.0
    grid_spacing: float = 5.0
    meander: str = "large"
    noise_gain: float | None = None
    noise_damping: float | None = None
    noise_bandwidth: float | None = None
    noise_ref_dt: float = 0.01
    update_period: float = 0.1
    grid_substeps: int = 1

    def __post_init__(self):
        _set(self, "mean", _pair("flow.mean", self.mean))
        for name in ("K_x", "K_y"):
            _set(self, name, _finite(f"flow.{name}", getattr(self, name), 0.0))
        _set(self, "grid_spacing", _finite("flow.grid_spacing", self.grid_spacing, 0.0, strict=True))
        if self.meander not in MEANDER_PRESETS:
            raise ValueError(f"flow.meander must be one of {', '.join(MEANDER_PRESETS)}, got {self.meander!r}")
        g, z, w = MEANDER_PRESETS[self.meander]
        _set(self, "noise_gain", _finite("flow.noise_gain", g if self.noise_gain is None else self.noise_gain, 0.0))
        _set(self, "noise_damping", _finite("flow.noise_damping", z if self.noise_damping is None else self.noise_damping,
                                            0.0, strict=True))
        _set(self, "noise_bandwidth", _finite("flow.noise_bandwidth",
                                              w if self.noise_bandwidth is None else self.noise_bandwidth,
                                              0.0, strict=True))
        _set(self, "noise_ref_dt", _finite("flow.noise_ref_dt", self.noise_ref_dt, 0.0, strict=True))
        _set(self, "update_period", _finite("flow.update_period", self.update_period, 0.0, strict=True))
        if int(self.grid_substeps) != self.grid_substeps or self.grid_substeps < 1:
            raise ValueError(f"flow.grid_substeps must be an integer >= 1, got {self.grid_substeps!r}")
        _set(self, "grid_substeps", int(self.grid_substeps))

    @property
    def input_gain(self) -> float:
        """SDE input gain b = G·√dt_ref·ω² of dx₂ = (−ω² x₁ − 2ζω x₂) dt + b dW, m/s^(3/2)."""
        return self.noise_gain * math.sqrt(self.noise_ref_dt) * self.noise_bandwidth**2

    @property
    def corner_noise_std(self) -> float:
        """Stationary std of each corner-noise channel, m/s: b / √(4ζω³) (= G√dt_ref·√(ω/4ζ))."""
        return self.input_gain / math.sqrt(4.0 * self.noise_damping * self.noise_bandwidth**3)


@dataclass(frozen=True)
class PlumeParams:
    """Filament plume after Farrell et al. 2002 (pompy ``PlumeModel``).

    Attributes
    ----------
    source : (x, y) release point, m (paper's true source (20, 0)).
    release_rate : mean Poisson release rate, filaments/s (paper: 10).
    sigma : centre-line relative dispersion, m/√s; each filament gets a Brownian increment
        σ·√Δt·N(0, 1) per axis. Default 0.2: pompy's ``centre_rel_diff_scale`` = 2 is a white
        velocity noise multiplied by dt (x += (u + 2·n)·dt), whose spread at the paper's dt = 0.01 s
        is that of the dt-free SDE with σ = 2·√0.01 = 0.2 m/√s — the same equivalence as the corner
        noise gain G·√dt. (σ = 2 in the SDE form would spread filaments 2 m up-flow of the source
        within a second against the 2 m/s flow, unlike the paper's plume.)
    r0_sq, gamma : growth R² = R₀² + γ t, m² and m²/s (ref 0.001, 0.001; "Model 2").
    q : filament content Q (ref 8.3e8).
    concentration_form : "normalised" (pompy, default): C = Σ Q/((2π)^{3/2} R³)·exp(−r²/(2R²)),
        a 3-D Gaussian of std R holding Q; "original" (the authors' PlumeOdor code):
        the same prefactor with exp(−r²/R²).
    dispersion_period : s, interval at which the Brownian increment is applied, with std
        σ·√(elapsed time) so the spread does not depend on it (a multiple of dt; default 0.1 s,
        test_plume shows the spread is unchanged vs. every step).
    advection_period : s or None, interval at which each filament's advection velocity is
        re-interpolated from the grid (None = at every flow update, when the grid changes;
        ``dt`` = every step). See :mod:`cpt_sim.core.plume`.
    """

    source: tuple[float, float] = (20.0, 0.0)
    release_rate: float = 10.0
    sigma: float = 0.2
    r0_sq: float = 0.001
    gamma: float = 0.001
    q: float = 8.3e8
    concentration_form: str = "normalised"
    dispersion_period: float = 0.1
    advection_period: float | None = None

    def __post_init__(self):
        _set(self, "source", _pair("plume.source", self.source))
        _set(self, "release_rate", _finite("plume.release_rate", self.release_rate, 0.0))
        _set(self, "sigma", _finite("plume.sigma", self.sigma, 0.0))
        _set(self, "r0_sq", _finite("plume.r0_sq", self.r0_sq, 0.0, strict=True))
        _set(self, "gamma", _finite("plume.gamma", self.gamma, 0.0))
        _set(self, "q", _finite("plume.q", self.q, 0.0))
        if self.concentration_form not in ("normalised", "original"):
            raise ValueError(f"plume.concentration_form must be 'normalised' or 'original', got {self.concentration_form!r}")
        _set(self, "dispersion_period", _finite("plume.dispersion_period", self.dispersion_period, 0.0, strict=True))
        if self.advection_period is not None:
            _set(self, "advection_period", _finite("plume.advection_period", self.advection_period, 0.0, strict=True))

    @property
    def exponent_scale(self) -> float:
        """a in exp(−a r²/R²): ½ for the normalised form, 1 for the original code's."""
        return 0.5 if self.concentration_form == "normalised" else 1.0


@dataclass(frozen=True)
class VehicleParams:
    """Kinematic vehicle following heading/speed commands (the paper's guidance interface).

    Attributes
    ----------
    speed_mode : "ground" (default): the commanded speed is over ground, as a DVL-aided speed
        loop holds it; "water": speed through water, the current at the vehicle is added.
        Ground is the default because the paper's 2 m/s mean flow equals a typical AUV's cruise
        speed: through water the vehicle could barely make way up-flow, yet the paper's
        missions reach a source 60 m up-flow in T_T ≈ 388 s on average.
    max_speed : m/s, commands are clipped to [0, max_speed] (4 m/s: above any behavior's speed).
    max_turn_rate : rad/s (1 rad/s ≈ 57°/s, a small AUV's yaw rate).
    max_accel : m/s², speed slew limit (inf = the speed follows the command at once).
    """

    speed_mode: str = "ground"
    max_speed: float = 4.0
    max_turn_rate: float = 1.0
    max_accel: float = math.inf

    def __post_init__(self):
        if self.speed_mode not in ("ground", "water"):
            raise ValueError(f"vehicle.speed_mode must be 'ground' or 'water', got {self.speed_mode!r}")
        _set(self, "max_speed", _finite("vehicle.max_speed", self.max_speed, 0.0))
        _set(self, "max_turn_rate", _finite("vehicle.max_turn_rate", self.max_turn_rate, 0.0, strict=True))
        a = float(self.max_accel)
        if math.isnan(a) or a <= 0.0:
            raise ValueError(f"vehicle.max_accel must be > 0 (inf allowed), got {self.max_accel!r}")
        _set(self, "max_accel", a)


@dataclass(frozen=True)
class SensorParams:
    """Sensor rates (Hz, sample-and-hold; the period is rounded to a whole number of dt) and noise.

    fluorometer: concentration at the vehicle + optional N(0, std²), clipped ≥ 0 (no threshold:
    detection belongs to the consumers). current: water velocity at the vehicle + white
    N(0, std²) per component (paper: "corrupted by additive noise that is white normal";
    std chosen 0.1 m/s). nav: pose and ground velocity + optional noise (position m, yaw rad,
    velocity m/s). All 10 Hz by default, the control rate, so every control tick sees a fresh sample.
    """

    fluorometer_rate: float = 10.0
    fluorometer_noise_std: float = 0.0
    current_rate: float = 10.0
    current_noise_std: float = 0.1
    nav_rate: float = 10.0
    nav_noise_std: float = 0.0
    nav_yaw_noise_std: float = 0.0
    nav_velocity_noise_std: float = 0.0

    def __post_init__(self):
        for name in ("fluorometer_rate", "current_rate", "nav_rate"):
            _set(self, name, _finite(f"sensors.{name}", getattr(self, name), 0.0, strict=True))
        for name in ("fluorometer_noise_std", "current_noise_std", "nav_noise_std", "nav_yaw_noise_std",
                     "nav_velocity_noise_std"):
            _set(self, name, _finite(f"sensors.{name}", getattr(self, name), 0.0))


@dataclass(frozen=True)
class WorldParams:
    """Everything a :class:`cpt_sim.core.world.World` needs.

    Attributes
    ----------
    start : vehicle start (= home), m (paper (80, −30)).
    start_yaw : rad, ENU (0 = east).
    dt : integration step, s (paper: 0.01).
    spin_up_s : plume/flow warm-up before mission time 0, s. 120 s = 3 × the 40 s a filament
        needs to travel from the source to the down-flow edge at 2 m/s and 2.4 × the 50 s the
        mean flow needs to cross the area, so the plume count has reached steady state
        (test_world). Scale it with area length / |flow.mean| for other scenarios.
    """

    area: AreaParams = field(default_factory=AreaParams)
    flow: FlowParams = field(default_factory=FlowParams)
    plume: PlumeParams = field(default_factory=PlumeParams)
    vehicle: VehicleParams = field(default_factory=VehicleParams)
    sensors: SensorParams = field(default_factory=SensorParams)
    start: tuple[float, float] = (80.0, -30.0)
    start_yaw: float = 0.0
    dt: float = 0.01
    spin_up_s: float = 120.0

    def __post_init__(self):
        for name, cls in (("area", AreaParams), ("flow", FlowParams), ("plume", PlumeParams),
                          ("vehicle", VehicleParams), ("sensors", SensorParams)):
            if not isinstance(getattr(self, name), cls):
                raise ValueError(f"{name} must be a {cls.__name__}, got {type(getattr(self, name)).__name__}")
        _set(self, "dt", _finite("dt", self.dt, 0.0, strict=True))
        _set(self, "start", _pair("start", self.start))
        _set(self, "start_yaw", _finite("start_yaw", self.start_yaw))
        _set(self, "spin_up_s", _finite("spin_up_s", self.spin_up_s, 0.0))
        if not self.area.contains(self.plume.source):
            raise ValueError(f"plume.source {self.plume.source} lies outside the area x={self.area.x}, y={self.area.y}")

    def steps(self, seconds: float) -> int:
        """Whole number of dt steps in ``seconds`` (rounded, ≥ 0)."""
        return max(0, int(round(seconds / self.dt)))

    def period_steps(self, seconds: float) -> int:
        """An interval as a whole number of dt steps (rounded, ≥ 1)."""
        return max(1, int(round(seconds / self.dt)))
