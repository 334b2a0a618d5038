"""Parameters of the simulated world: plain frozen dataclasses, validated on construction.

Defaults are the paper's values where Li et al. (Sec. IV) fix them, the plume model's reference
values (Farrell et al. 2002 as pompy implements it) where the paper cites it, and documented
choices otherwise (they match ``cpt_mission/scenarios/paper.yaml``). Frames: ``map`` ENU
(REP-103), x east, y north, yaw in rad CCW from +x; SI units throughout.

Bounds and units are field metadata (:func:`cpt_ros.fields.spec`), checked in ``__post_init__``;
the scenario checks and the nodes' ROS parameter descriptors are generated from them. Every class
raises ``ValueError`` (:class:`cpt_ros.fields.FieldError`) with a one-line message naming the bad
field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from cpt_ros.fields import FieldError, check, spec

# Farrell et al. 2002 corner-noise presets, H(s) = G ω² / (s² + 2ζω s + ω²): (G, ζ, ω).
MEANDER_PRESETS: dict[str, tuple[float, float, float]] = {
    "large": (20.0, 0.1, 0.2),
    "small": (3.0, 0.071, 0.71),
    "none": (0.0, 0.1, 0.2),
}


#: m, the largest coordinate magnitude of an area, source or home (a 200 km square: far beyond any
#: mission, small enough that grids over it stay finite)
COORD = 1e5
#: nodes of the flow grid at most (1001 x 1001): more is an allocation, not a simulation
MAX_FLOW_NODES = 1_002_001


def _set(obj, name: str, value) -> None:
    object.__setattr__(obj, name, value)


@dataclass(frozen=True)
class AreaParams:
    """Operation area (paper Sec. IV: x ∈ [0, 100] m, y ∈ [−50, 50] m); filaments leaving it are removed.

    Attributes
    ----------
    x, y : [min, max] extent along x (east) and y (north), m.
    """

    x: tuple[float, float] = spec((0.0, 100.0), lo=-COORD, hi=COORD, unit="m")
    y: tuple[float, float] = spec((-50.0, 50.0), lo=-COORD, hi=COORD, unit="m")

    def __post_init__(self):
        check(self)
        for axis in ("x", "y"):
            lo, hi = getattr(self, axis)
            if not lo < hi:
                raise FieldError(axis, f"{list(getattr(self, axis))} is an empty area; allowed [min, max] with min < max",
                                 type(self))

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

    mean: tuple[float, float] = spec((2.0, 0.0), lo=-20.0, hi=20.0, unit="m/s")
    K_x: float = spec(10.0, lo=0.0, hi=100.0, unit="m^2/s")
    K_y: float = spec(10.0, lo=0.0, hi=100.0, unit="m^2/s")
    grid_spacing: float = spec(5.0, lo=0.5, hi=50.0, unit="m")
    meander: str = spec("large", choices=tuple(MEANDER_PRESETS))
    noise_gain: float | None = spec(None, lo=0.0, hi=1000.0)
    noise_damping: float | None = spec(None, lo=0.0, hi=100.0, strict=True)
    noise_bandwidth: float | None = spec(None, lo=0.0, hi=100.0, strict=True, unit="rad/s")
    noise_ref_dt: float = spec(0.01, lo=0.0, hi=1.0, strict=True, unit="s")
    update_period: float = spec(0.1, lo=0.01, hi=1.0, unit="s")
    grid_substeps: int = spec(1, lo=1, hi=1000)

    def __post_init__(self):
        check(self)
        g, z, w = MEANDER_PRESETS[self.meander]
        for name, preset in (("noise_gain", g), ("noise_damping", z), ("noise_bandwidth", w)):
            if getattr(self, name) is None:
                _set(self, name, preset)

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

    source: tuple[float, float] = spec((20.0, 0.0), lo=-COORD, hi=COORD, unit="m")
    release_rate: float = spec(10.0, lo=0.0, hi=1000.0, unit="1/s")
    sigma: float = spec(0.2, lo=0.0, hi=20.0, unit="m/sqrt(s)")
    r0_sq: float = spec(0.001, lo=1e-9, hi=100.0, unit="m^2")
    gamma: float = spec(0.001, lo=0.0, hi=10.0, unit="m^2/s")
    q: float = spec(8.3e8, lo=0.0, hi=1e30, unit="molecules")
    concentration_form: str = spec("normalised", choices=("normalised", "original"))
    dispersion_period: float = spec(0.1, lo=0.0, hi=10.0, strict=True, unit="s")
    advection_period: float | None = spec(None, lo=0.0, hi=10.0, strict=True, unit="s")

    def __post_init__(self):
        check(self)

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

    speed_mode: str = spec("ground", choices=("ground", "water"))
    max_speed: float = spec(4.0, lo=0.0, hi=20.0, unit="m/s")
    max_turn_rate: float = spec(1.0, lo=0.01, hi=100.0, unit="rad/s")
    max_accel: float = spec(math.inf, lo=0.0, strict=True, allow_inf=True, unit="m/s^2")

    def __post_init__(self):
        check(self)


@dataclass(frozen=True)
class SensorParams:
    """Sensor rates (Hz, sample-and-hold; the period is rounded to a whole number of dt) and noise.

    fluorometer: concentration at the vehicle + optional N(0, std²), clipped ≥ 0 (no threshold:
    detection belongs to the consumers). current: water velocity at the vehicle + white
    N(0, std²) per component (paper: "corrupted by additive noise that is white normal";
    std chosen 0.1 m/s). nav: pose and ground velocity + optional noise (position m, yaw rad,
    velocity m/s). Current and nav at 10 Hz, the control rate, so every control tick sees a fresh
    sample; the fluorometer at 1.2 Hz (paper scenario: an in-situ fluorometer's ~1 Hz response).

    Attributes
    ----------
    fluorometer_rate : Hz, fluorometer sample rate. Default 1.2 (with it SIZ_T reproduces Table I).
    fluorometer_noise_std : std of the additive fluorometer noise, concentration units. Default 0.
    current_rate : Hz, current-meter sample rate. Default 10.
    current_noise_std : m/s, std of the white noise on each measured flow component. Default 0.1.
    nav_rate : Hz, navigation sample rate. Default 10.
    nav_noise_std : m, std of the position noise. Default 0 (ideal navigation).
    nav_yaw_noise_std : rad, std of the yaw noise. Default 0.
    nav_velocity_noise_std : m/s, std of the ground-velocity noise. Default 0.
    """

    fluorometer_rate: float = spec(1.2, lo=0.1, hi=1000.0, unit="Hz")
    fluorometer_noise_std: float = spec(0.0, lo=0.0, hi=1e30)
    current_rate: float = spec(10.0, lo=0.1, hi=1000.0, unit="Hz")
    current_noise_std: float = spec(0.1, lo=0.0, hi=10.0, unit="m/s")
    nav_rate: float = spec(10.0, lo=0.1, hi=1000.0, unit="Hz")
    nav_noise_std: float = spec(0.0, lo=0.0, hi=10.0, unit="m")
    nav_yaw_noise_std: float = spec(0.0, lo=0.0, hi=math.pi, unit="rad")
    nav_velocity_noise_std: float = spec(0.0, lo=0.0, hi=10.0, unit="m/s")

    def __post_init__(self):
        check(self)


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
    start: tuple[float, float] = spec((80.0, -30.0), lo=-COORD, hi=COORD, unit="m")
    start_yaw: float = spec(0.0, lo=-2.0 * math.pi, hi=2.0 * math.pi, unit="rad")
    dt: float = spec(0.01, lo=1e-4, hi=0.1, unit="s")
    spin_up_s: float = spec(120.0, lo=0.0, hi=10000.0, unit="s")

    def __post_init__(self):
        for name, cls in (("area", AreaParams), ("flow", FlowParams), ("plume", PlumeParams),
                          ("vehicle", VehicleParams), ("sensors", SensorParams)):
            if not isinstance(getattr(self, name), cls):
                raise FieldError(name, f"{type(getattr(self, name)).__name__} is not a {cls.__name__}", type(self))
        check(self)
        if not self.area.contains(self.plume.source):
            raise FieldError("source", f"{list(self.plume.source)} lies outside the area x={list(self.area.x)}, "
                                       f"y={list(self.area.y)}", PlumeParams)
        nx = max(2, int(round(self.area.width / self.flow.grid_spacing))) + 1
        ny = max(2, int(round(self.area.height / self.flow.grid_spacing))) + 1
        if nx * ny > MAX_FLOW_NODES:
            raise FieldError("grid_spacing", f"{self.flow.grid_spacing!r} gives a {nx} x {ny} flow grid over the area; "
                                             f"allowed at most {MAX_FLOW_NODES} nodes", FlowParams)

    def steps(self, seconds: float) -> int:
        """Whole number of dt steps in ``seconds`` (rounded, ≥ 0)."""
        return max(0, int(round(seconds / self.dt)))

    def period_steps(self, seconds: float) -> int:
        """An interval as a whole number of dt steps (rounded, ≥ 1)."""
        return max(1, int(round(seconds / self.dt)))
