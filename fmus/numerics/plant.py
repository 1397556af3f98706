"""The plant: platform Vereniki, its three jets and its sea (``docs/model.md``).

Pure functions over an explicit, immutable state:

- :func:`initial_state` draws the realisation (gust phases, first sensor noise) from the given
  generator and returns the state at t0;
- :func:`step` integrates from ``state.t`` to ``t_end`` under constant jet commands, with RK4
  sub-steps no longer than ``max_step``, splitting at every sampling instant of the
  environment and the sensors, at jet failures and at the GNSS dropout, so that draws happen
  on their own clocks and never inside an RK4 stage;
- :func:`outputs` reads everything an FMU publishes from a state.

Equations of motion (paper eqs. 1, 5): η̇ = R(ψ)ν, M ν̇ = q(ν, ν_c) + q_dist + τ_c + c(ν).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from ..interfaces import PlantSignals as S
from .environment import GustField, WaveMotionModel, gauss_markov_step, wind_load, wmo_wave_height
from .errors import InputError, Problem, all_finite
from .geometry import column_positions, control_matrix, jet_load
from .hydrodynamics import coriolis_load, drag_load, mass_diagonal
from .jets import angle_rate_scalar, thrust_rate_scalar
from .kinematics import wrap_angle, wrap_angles
from .parameters import JETS, ParamSet, group, param, per_jet
from .platform import ADDED_MASS, D_AG, D_DC, D_DG, DRAG, INERTIA_ZZ, MASS, THRUST_MAX
from .records import evolve
from .sensors import draw_noise

__all__ = [
    "INITIAL_DEPENDENCIES",
    "REFERENCE_WAVE_HEIGHT",
    "CurrentParams",
    "InitialPose",
    "NoiseParams",
    "PlantModel",
    "PlantOutputs",
    "PlantParams",
    "PlantState",
    "SeaStateParams",
    "WavesParams",
    "WindParams",
    "apply_sea_state",
    "initial_state",
    "mean_environment_load",
    "mean_environment_parts",
    "outputs",
    "step",
]

_DEG = math.pi / 180.0
_EPS_T = 1e-9  # [s] two instants closer than this are one instant (times are t0 + k·h)


# ---------------------------------------------------------------- parameters


def toward(degrees: float, doc: str) -> Any:
    """A direction parameter [rad], shown in degrees: the direction a load travels toward."""
    return param(degrees * _DEG, unit="rad", display_unit="deg", doc=doc)


@dataclass(frozen=True)
class InitialPose(ParamSet):
    """Initial pose in {I} and body velocity; defaults are the paper's start (section V)."""

    x: float = param(-20.0, unit="m", doc="initial north position x of G in {I}")
    y: float = param(-20.0, unit="m", doc="initial east position y of G in {I}")
    psi: float = param(-20.0 * _DEG, unit="rad", display_unit="deg", doc="initial heading ψ")
    u: float = param(0.1, unit="m/s", doc="initial surge velocity u in {B}")
    v: float = param(-0.1, unit="m/s", doc="initial sway velocity v in {B}")
    r: float = param(-0.01, unit="rad/s", doc="initial yaw rate r")


@dataclass(frozen=True)
class WindParams(ParamSet):
    """Wind: mean speed toward a direction plus Harris gusts; load from the relative wind."""

    speed: float = param(7.0, unit="m/s", ge=0.0, doc="mean wind speed U (Beaufort 4)")
    direction: float = toward(30.0, "direction the wind blows toward, in {I} from x")
    gusts: bool = param(True, doc="add Harris-spectrum gusts to the mean speed")
    kappa: float = param(0.0026, ge=0.0, doc="Harris surface drag coefficient κ")
    harris_length: float = param(1800.0, unit="m", gt=0.0, doc="Harris length scale L")
    f_min: float = param(0.002, unit="Hz", gt=0.0, doc="lowest gust frequency sampled")
    f_max: float = param(0.5, unit="Hz", gt=0.0, doc="highest gust frequency sampled")
    components: int = param(64, ge=1, le=10000, doc="number of cosines in the gust sum")
    air_density: float = param(1.224, unit="kg/m3", gt=0.0, doc="air density ρ_a")
    C_w: float = param(1.0, ge=0.0, doc="wind force coefficient C_w")
    area: float = param(164.0, unit="m2", ge=0.0, doc="projected wind area A_w")
    C_N: float = param(0.05, ge=0.0, doc="wind yaw-moment coefficient C_N")
    moment_arm: float = param(45.0, unit="m", ge=0.0, doc="wind yaw-moment length L_w")


@dataclass(frozen=True)
class CurrentParams(ParamSet):
    """Current: first-order Gauss–Markov speed toward a fixed direction, clipped."""

    speed: float = param(0.30, unit="m/s", ge=0.0, doc="mean current speed")
    direction: float = toward(120.0, "direction the current flows toward, in {I} from x")
    time_constant: float = param(300.0, unit="s", gt=0.0, doc="Gauss–Markov time constant")
    std: float = param(0.05, unit="m/s", ge=0.0, doc="stationary standard deviation of the speed")
    max: float = param(0.514, unit="m/s", ge=0.0, doc="upper clip of the speed (1 knot)")


@dataclass(frozen=True)
class WavesParams(ParamSet):
    """Waves: slowly varying drift force (always) and first-order wave motion (option)."""

    direction: float = toward(60.0, "direction the waves travel toward, in {I} from x")
    drift_mean: float = param(2000.0, unit="N", ge=0.0, doc="mean wave-drift force")
    drift_std: float = param(1000.0, unit="N", ge=0.0, doc="stationary std of the drift force")
    drift_time_constant: float = param(
        100.0, unit="s", gt=0.0, doc="Gauss–Markov time constant of the drift force"
    )
    drift_max: float = param(6000.0, unit="N", ge=0.0, doc="upper clip of the drift force")
    first_order: bool = param(False, doc="add Fossen's first-order wave motion to the pose")
    peak_period: float = param(5.6, unit="s", gt=0.0, doc="JONSWAP peak period T_p (H_s 1.2 m)")
    damping: float = param(0.1, gt=0.0, doc="relative damping λ of the wave model")
    motion_amplitude: float = param(
        0.4, unit="m", ge=0.0, doc="significant (2σ) wave-frequency motion along the waves"
    )
    yaw_amplitude: float = param(
        0.5 * _DEG,
        unit="rad",
        ge=0.0,
        display_unit="deg",
        doc="significant (2σ) wave-frequency yaw motion",
    )


@dataclass(frozen=True)
class NoiseParams(ParamSet):
    """Sensor noise (the paper's ±1 m, ±1°; velocity sensors are not in the paper)."""

    position: float = param(1.0, unit="m", ge=0.0, doc="GNSS position noise bound (uniform ±)")
    heading: float = param(
        1.0 * _DEG, unit="rad", ge=0.0, display_unit="deg", doc="heading noise bound (uniform ±)"
    )
    velocity: float = param(0.05, unit="m/s", ge=0.0, doc="std of the Doppler u, v noise")
    yaw_rate: float = param(
        0.1 * _DEG, unit="rad/s", ge=0.0, display_unit="deg/s", doc="std of the gyro r noise"
    )


REFERENCE_WAVE_HEIGHT = 1.0
"""[m] the wave height of the ``waves.drift_*`` parameters as given: the default sea, Beaufort 4."""


@dataclass(frozen=True)
class SeaStateParams(ParamSet):
    """One number for the whole sea, the DP capability convention (DNV-ST-0111): wind, waves and
    current from one direction, the wave drift scaled with the WMO wave height squared."""

    enabled: bool = param(
        False,
        doc="set the whole sea from wind_speed and from_direction (the DP capability "
        "convention); false: every load as its own parameters say",
    )
    wind_speed: float = param(
        7.0,
        unit="m/s",
        ge=0.0,
        le=24.4,
        doc="mean wind speed U that sets the whole sea: wind.speed = U, the wave drift "
        "(waves.drift_mean, drift_std, drift_max) times (H(U) / 1 m)^2, H the WMO probable wave "
        "height, wind, waves and current from from_direction (current.speed kept)",
    )
    from_direction: float = param(
        0.0,
        unit="rad",
        display_unit="deg",
        doc="where wind, waves and current come from, in {I} from x (with the platform at "
        "heading 0: relative to the bow)",
    )


def apply_sea_state(params: PlantParams) -> PlantParams:
    """``params`` with the sea that ``sea_state`` sets, and ``sea_state`` then off (so applying it
    twice changes nothing); ``params`` itself when ``sea_state.enabled`` is false."""
    sea = params.sea_state
    if not sea.enabled:
        return params
    scale = (wmo_wave_height(sea.wind_speed) / REFERENCE_WAVE_HEIGHT) ** 2
    toward = sea.from_direction + math.pi
    w = params.waves
    return params.replace(
        **{
            "wind.speed": sea.wind_speed,
            "wind.direction": toward,
            "current.direction": toward,
            "waves.direction": toward,
            "waves.drift_mean": w.drift_mean * scale,
            "waves.drift_std": w.drift_std * scale,
            "waves.drift_max": w.drift_max * scale,
            "sea_state.enabled": False,
        }
    )


@dataclass(frozen=True)
class DropoutParams(ParamSet):
    """GNSS dropout: position outputs hold their last value over [start, start + duration)."""

    start: float = param(-1.0, unit="s", doc="time the GNSS position is lost (with duration > 0)")
    duration: float = param(0.0, unit="s", ge=0.0, doc="length of the dropout (0 = none)")


_SEA = ("sea_state.*", "sea_rotation")  # a sea state or a rotation sets every direction
INITIAL_DEPENDENCIES = {
    "pose": ("initial.{axis}",),
    "velocity": ("initial.{axis}",),
    # the first noise draw comes after the gust phases from one generator
    "pose_meas": ("initial.{axis}", "seed", "wind.components", "noise.position", "noise.heading"),
    "velocity_meas": (
        "initial.{axis}", "seed", "wind.components", "noise.velocity", "noise.yaw_rate",
    ),
    "gnss_ok": ("gnss_dropout.*",),
    "jet_thrust": ("jet_thrust0.{axis}",),
    "jet_angle": ("jet_angle0.{axis}",),
    "jet_ok": ("jet_fail_time.{axis}",),
    "tau_c": ("jet_thrust0.*", "jet_angle0.*", "d_AG", "d_DG", "d_DC"),
    "tau_env": (
        "initial.psi", "initial.u", "initial.v", "seed", "wind.*", "waves.direction",
        "waves.drift_mean", *_SEA,
    ),
    "energy": (),
    "sea.wind_speed": (
        "seed", "wind.speed", "wind.gusts", "wind.kappa", "wind.harris_length", "wind.f_min",
        "wind.f_max", "wind.components", "sea_state.enabled", "sea_state.wind_speed",
    ),
    "sea.wind_direction": ("wind.direction", *_SEA),
    "sea.current_speed": ("current.speed",),
    "sea.current_direction": ("current.direction", *_SEA),
    "sea.drift_force": ("waves.drift_mean", "sea_state.enabled", "sea_state.wind_speed"),
    "sea.wave_direction": ("waves.direction", *_SEA),
}  # fmt: skip
"""What :func:`initial_state` and :func:`outputs` compute each output from at t0."""


@dataclass(frozen=True)
class PlantParams(ParamSet):
    """Every number of the plant (``docs/model.md``); defaults reproduce the paper's setting."""

    _root: ClassVar[bool] = True

    initial: InitialPose = group(InitialPose, "initial state")
    seed: int = param(1, ge=0, le=2**31 - 1, doc="seed of the one generator behind every draw")
    mass: float = param(MASS, unit="kg", gt=0.0, doc="platform mass m")
    added_mass: float = param(
        ADDED_MASS,
        unit="kg",
        ge=0.0,
        doc="added mass of one column, C_a ρ V_col (C_a 0.8, V_col m/3ρ)",
    )
    inertia_zz: float = param(INERTIA_ZZ, unit="kg.m2", gt=0.0, doc="yaw moment of inertia I_zz")
    d_AG: float = param(D_AG, unit="m", gt=0.0, doc="distance from G to column A")
    d_DG: float = param(D_DG, unit="m", gt=0.0, doc="distance from G to D, the BC midpoint")
    d_DC: float = param(D_DC, unit="m", gt=0.0, doc="distance from D to columns B and C")
    drag: float = param(
        DRAG, unit="N.s2/m2", ge=0.0, doc="Morison drag constant k_d = ½ρ C_d A_p of one column"
    )
    coriolis: bool = param(True, doc="include the Coriolis load c(ν) (the paper neglects it)")
    water_density: float = param(1025.0, unit="kg/m3", gt=0.0, doc="sea-water density ρ")
    nozzle_area: float = param(
        math.pi * 0.35**2, unit="m2", gt=0.0, doc="jet nozzle area A_n, for the propulsion energy"
    )
    tau_thrust: float = param(1.0, unit="s", gt=0.0, doc="jet thrust time constant τ_J")
    tau_angle: float = param(1.25, unit="s", gt=0.0, doc="jet angle time constant τ_φ")
    thrust_max: float = param(THRUST_MAX, unit="N", gt=0.0, doc="jet thrust limit J_max")
    angle_rate_max: float = param(
        0.84, unit="rad/s", gt=0.0, display_unit="deg/s", doc="jet angle-rate limit"
    )
    jet_thrust0: tuple[float, float, float] = per_jet(
        0.0, unit="N", ge=0.0, doc="initial jet thrust"
    )
    jet_angle0: tuple[float, float, float] = per_jet(
        0.0, unit="rad", display_unit="deg", doc="initial jet angle"
    )
    jet_fail_time: tuple[float, float, float] = per_jet(
        -1.0, unit="s", doc="time the jet fails, its thrust decaying to 0 (negative = never)"
    )
    wind: WindParams = group(WindParams, "wind")
    current: CurrentParams = group(CurrentParams, "current")
    waves: WavesParams = group(WavesParams, "waves")
    noise: NoiseParams = group(NoiseParams, "sensor noise")
    gnss_dropout: DropoutParams = group(DropoutParams, "GNSS dropout")
    sea_state: SeaStateParams = group(SeaStateParams, "one number for the whole sea")
    sea_rotation: float = param(
        0.0,
        unit="rad",
        display_unit="deg",
        doc="turns the wind, current and wave directions together by this angle (0 = as given)",
    )
    sensor_period: float = param(0.1, unit="s", gt=0.0, doc="sampling period of the sensor noise")
    environment_period: float = param(
        0.1, unit="s", gt=0.0, doc="sampling period of the current, drift and wave noise"
    )
    max_step: float = param(0.05, unit="s", gt=0.0, doc="longest internal RK4 step")

    def _cross_checks(self) -> list[Problem]:
        problems = []
        for jet, j0 in zip(JETS, self.jet_thrust0, strict=True):
            if j0 > self.thrust_max:
                problems.append(
                    Problem(
                        f"jet_thrust0.{jet}", j0, f"must be <= thrust_max = {self.thrust_max:g}"
                    )
                )
        if self.wind.f_max <= self.wind.f_min:
            problems.append(
                Problem(
                    "wind.f_max", self.wind.f_max, f"must be > wind.f_min = {self.wind.f_min:g}"
                )
            )
        limit = min(self.tau_thrust, self.tau_angle)
        if self.max_step > limit:
            problems.append(
                Problem(
                    "max_step",
                    self.max_step,
                    f"must be <= min(tau_thrust, tau_angle) = {limit:g} (RK4 stability)",
                )
            )
        return problems


# ---------------------------------------------------------------- model and state

# Layout of the integrated state vector.
_ETA, _NU, _J, _PHI, _E, _XI = (
    slice(0, 3),
    slice(3, 6),
    slice(6, 9),
    slice(9, 12),
    slice(12, 15),
    slice(15, 19),
)
_N_STATE = 19
_WAVE_X, _WAVE_PSI = 16, 18  # ξ₂ of each wave axis: the displacement along the waves, the yaw


@dataclass(frozen=True)
class PlantModel:
    """Constants derived once from :class:`PlantParams` (M, B, column positions, wave gains)."""

    params: PlantParams
    m11: float
    m33: float
    positions: NDArray[np.float64]
    B: NDArray[np.float64]
    waves: WaveMotionModel
    fail_time: NDArray[np.float64]
    fail_times: list[float]  # fail_time.tolist()
    position_rows: list[list[float]]  # positions.tolist(), for the derivative
    B_rows: list[list[float]]  # B.tolist()
    nozzle_factor: float  # √(2ρA_n) of the propulsion energy
    wind_direction: float  # [rad] wind.direction + sea_rotation
    current_direction: float  # [rad] current.direction + sea_rotation
    wave_direction: float  # [rad] waves.direction + sea_rotation

    @classmethod
    def from_params(cls, params: PlantParams) -> PlantModel:
        """Derive the model constants; ``params`` was validated on construction. The model's
        ``params`` are the ones it runs with: those given, with the sea ``sea_state`` sets."""
        params = apply_sea_state(params)
        positions = column_positions(params.d_AG, params.d_DG, params.d_DC)
        m11, m33 = mass_diagonal(params.mass, params.added_mass, params.inertia_zz, positions)
        w = params.waves
        waves = WaveMotionModel.from_amplitudes(
            w.peak_period, w.damping, (w.motion_amplitude, w.yaw_amplitude)
        )
        B = control_matrix(params.d_AG, params.d_DG, params.d_DC)
        return cls(
            params=params,
            m11=m11,
            m33=m33,
            positions=positions,
            B=B,
            waves=waves,
            fail_time=np.array(params.jet_fail_time),
            fail_times=[float(tf) for tf in params.jet_fail_time],
            position_rows=positions.tolist(),
            B_rows=B.tolist(),
            nozzle_factor=math.sqrt(2.0 * params.water_density * params.nozzle_area),
            wind_direction=params.wind.direction + params.sea_rotation,
            current_direction=params.current.direction + params.sea_rotation,
            wave_direction=params.waves.direction + params.sea_rotation,
        )

    def jets_failed(self, t: float) -> list[bool]:
        """Which jets have failed by time ``t``."""
        return [tf >= 0.0 and t >= tf - _EPS_T for tf in self.fail_times]

    def gnss_lost(self, t: float) -> bool:
        """Whether ``t`` lies in the GNSS dropout [start, start + duration)."""
        d = self.params.gnss_dropout
        return d.duration > 0.0 and d.start - _EPS_T <= t < d.start + d.duration - _EPS_T


@dataclass(frozen=True)
class PlantState:
    """Everything that evolves; never changed in place.

    ``x`` stacks η (3), ν (3), J (3), φ (3), the energy integrals (3) and the wave-motion state
    (4). The environment values and sensor noise are held between their samples, taken at
    t0 + k·period with the integer counters ``k_env`` and ``k_sensor``.
    """

    t: float
    t0: float
    x: NDArray[np.float64]
    gusts: GustField
    current_speed: float
    drift_force: float
    wave_noise: NDArray[np.float64]
    noise: NDArray[np.float64]
    k_env: int
    k_sensor: int
    held_xy: NDArray[np.float64] | None = None


@dataclass(frozen=True)
class PlantOutputs:
    """What the plant FMU publishes (``docs/interfaces.md``); arrays in (A, B, C) or (x, y, ψ)."""

    pose: NDArray[np.float64]
    velocity: NDArray[np.float64]
    pose_meas: NDArray[np.float64]
    velocity_meas: NDArray[np.float64]
    gnss_ok: bool
    jet_thrust: NDArray[np.float64]
    jet_angle: NDArray[np.float64]
    jet_ok: NDArray[np.bool_]
    tau_c: NDArray[np.float64]
    tau_env: NDArray[np.float64]
    energy: NDArray[np.float64]  # thrust_squared [N²·s], thrust_impulse [N·s], propulsion [J]
    sea: NDArray[np.float64]  # wind speed [m/s] and direction [rad], current speed [m/s] and
    # direction [rad], wave-drift force [N] and direction [rad]: the disturbances (Fig. 4)


# ---------------------------------------------------------------- dynamics


def _pow15(j: float) -> float:
    """j^1.5, inf where it overflows (a float's ** raises OverflowError; numpy's gives inf)."""
    try:
        return j**1.5
    except OverflowError:
        return math.inf


def _env_load(
    model: PlantModel,
    env: tuple[float, float],
    t: float,
    psi: float,
    u: float,
    v: float,
    gusts: GustField,
) -> tuple[float, float, float]:
    """Wind + wave-drift load in {B} at time t [N, N, N·m] (q_dist)."""
    w = model.params.wind
    return _wind_and_drift(model, w.speed + (gusts(t) if w.gusts else 0.0), env[1], psi, u, v)


def _wind_and_drift(
    model: PlantModel, wind_speed: float, drift: float, psi: float, u: float, v: float
) -> tuple[float, float, float]:
    """The load in {B} of the wind at ``wind_speed`` and of the wave drift ``drift`` [N]."""
    w = model.params.wind
    wx, wy, wn = wind_load(
        wind_speed, model.wind_direction, psi, u, v, w.air_density, w.C_w, w.area, w.C_N,
        w.moment_arm,
    ).tolist()  # fmt: skip
    ang = model.wave_direction - psi
    return wx + drift * math.cos(ang), wy + drift * math.sin(ang), wn


def _current_body(model: PlantModel, speed: float, psi: float) -> tuple[float, float]:
    """The current's velocity (u_c, v_c) in {B} [m/s] at heading ψ."""
    ang = model.current_direction - psi
    return speed * math.cos(ang), speed * math.sin(ang)


def mean_environment_parts(
    model: PlantModel, psi: float = 0.0
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The parts of :func:`mean_environment_load` at rest, in {B} [N, N, N·m]: the wind's per
    (m/s)² of mean wind (at rest the wind load is exactly quadratic in the speed), the wave
    drift's per newton of drift force, and the mean current's drag."""
    p = model.params
    wind = _wind_and_drift(model, 1.0, 0.0, psi, 0.0, 0.0)
    drift = _wind_and_drift(model, 0.0, 1.0, psi, 0.0, 0.0)
    u_c, v_c = _current_body(model, p.current.speed, psi)
    current = drag_load(p.drag, model.position_rows, 0.0, 0.0, 0.0, u_c, v_c)
    return np.array(wind), np.array(drift), np.array(current)


def mean_environment_load(model: PlantModel, psi: float = 0.0) -> NDArray[np.float64]:
    """The mean environmental load on the platform at rest at heading ψ [N, N, N·m], {B}: the
    wind at its mean speed (no gust), the mean wave drift, and the drag of the mean current on
    the columns at zero platform velocity — what the jets must balance on average (the static
    DP capability's load). The sum of :func:`mean_environment_parts`."""
    p = model.params
    wind, drift, current = mean_environment_parts(model, psi)
    return p.wind.speed**2 * wind + p.waves.drift_mean * drift + current


def _derivative(
    model: PlantModel,
    t: float,
    x: list[float],
    thrust_cmd: list[float],
    angle_cmd: list[float],
    env: tuple[float, float],
    gusts: GustField,
    wave_noise: list[float],
) -> list[float]:
    """ẋ at time t under constant commands: kinematics, the loads on G (Morison drag relative to
    the current, wind, wave drift, jets, Coriolis), the jets' responses and the energy rates.

    On Python floats (the RK4 calls it four times a macro step): the same formulas as
    :func:`morison_drag`, :func:`wind_load`, :func:`tau_from_jets` and the jet rates, through
    their scalar forms. ``x`` and the result are the state vector as a list.
    """
    p = model.params
    psi, (u, v, r) = x[_ETA][2], x[_NU]
    thrust, angle = x[_J], x[_PHI]
    c, s = math.cos(psi), math.sin(psi)
    u_c, v_c = _current_body(model, env[0], psi)
    fx, fy, n = drag_load(p.drag, model.position_rows, u, v, r, u_c, v_c)
    ex, ey, en = _env_load(model, env, t, psi, u, v, gusts)
    jx, jy, jn = jet_load(model.B_rows, thrust, angle)
    fx, fy, n = fx + ex + jx, fy + ey + jy, n + en + jn
    if p.coriolis:
        c0, c1 = coriolis_load(model.m11, u, v, r)
        fx, fy = fx + c0, fy + c1
    jp = [max(j, 0.0) for j in thrust]
    dx = [
        c * u - s * v,
        s * u + c * v,
        r,
        fx / model.m11,
        fy / model.m11,
        n / model.m33,
        *(
            thrust_rate_scalar(j, k, p.thrust_max, p.tau_thrust)
            for j, k in zip(thrust, thrust_cmd, strict=True)
        ),
        *(
            angle_rate_scalar(a, k, p.tau_angle, p.angle_rate_max)
            for a, k in zip(angle, angle_cmd, strict=True)
        ),
        jp[0] * jp[0] + jp[1] * jp[1] + jp[2] * jp[2],
        jp[0] + jp[1] + jp[2],
        (_pow15(jp[0]) + _pow15(jp[1]) + _pow15(jp[2])) / model.nozzle_factor,
    ]
    if p.waves.first_order:
        return dx + model.waves.derivative_scalar(x[_XI], wave_noise)
    return [*dx, 0.0, 0.0, 0.0, 0.0]


def _rk4(
    model: PlantModel,
    state: PlantState,
    t0: float,
    t1: float,
    thrust_cmd: list[float],
    angle_cmd: list[float],
) -> list[float]:
    """Integrate ``state.x`` over [t0, t1] with equal RK4 steps no longer than ``max_step``.

    On Python floats, element by element in the order numpy evaluates the vector formulas.
    """
    n = max(1, math.ceil((t1 - t0) / model.params.max_step - 1e-9))
    h = (t1 - t0) / n
    half, sixth = h / 2, h / 6.0
    env = (state.current_speed, state.drift_force)
    failed = model.jets_failed(t0)
    cmd = [0.0 if off else c for off, c in zip(failed, thrust_cmd, strict=True)]
    x = state.x.tolist()
    args = (cmd, angle_cmd, env, state.gusts, state.wave_noise.tolist())
    for i in range(n):
        t = t0 + i * h
        k1 = _derivative(model, t, x, *args)
        k2 = _derivative(model, t + half, _axpy(x, half, k1), *args)
        k3 = _derivative(model, t + half, _axpy(x, half, k2), *args)
        k4 = _derivative(model, t + h, _axpy(x, h, k3), *args)
        x = [
            a + sixth * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
            for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4, strict=True)
        ]
    return x


def _axpy(x: list[float], c: float, k: list[float]) -> list[float]:
    """x + c·k, element by element."""
    return [a + c * b for a, b in zip(x, k, strict=True)]


# ---------------------------------------------------------------- events


def _env_sample(model: PlantModel, state: PlantState, rng: np.random.Generator) -> PlantState:
    p = model.params
    dt = p.environment_period
    current = gauss_markov_step(
        state.current_speed,
        p.current.speed,
        p.current.std,
        p.current.time_constant,
        dt,
        rng,
        0.0,
        p.current.max,
    )
    drift = gauss_markov_step(
        state.drift_force,
        p.waves.drift_mean,
        p.waves.drift_std,
        p.waves.drift_time_constant,
        dt,
        rng,
        0.0,
        p.waves.drift_max,
    )
    wave_noise = state.wave_noise
    if p.waves.first_order:
        wave_noise = rng.standard_normal(2) / math.sqrt(dt)
    return evolve(
        state,
        current_speed=current,
        drift_force=drift,
        wave_noise=wave_noise,
        k_env=state.k_env + 1,
    )


def _sensor_sample(model: PlantModel, state: PlantState, rng: np.random.Generator) -> PlantState:
    n = model.params.noise
    noise = draw_noise(n.position, n.heading, n.velocity, n.yaw_rate, rng)
    return evolve(state, noise=noise, k_sensor=state.k_sensor + 1)


def _measured_xy(model: PlantModel, state: PlantState) -> NDArray[np.float64]:
    return _pose(model, state.x)[:2] + state.noise[:2]


def _pose(model: PlantModel, x: NDArray[np.float64]) -> NDArray[np.float64]:
    """Pose in {I}, with the first-order wave motion when it is on (heading unwrapped)."""
    return np.array(_pose_scalar(model, x.tolist()))


def _pose_scalar(model: PlantModel, x: list[float]) -> list[float]:
    """:func:`_pose` of the state as a list."""
    pose = x[_ETA]
    if model.params.waves.first_order:
        beta = model.wave_direction
        pose[0] += math.cos(beta) * x[_WAVE_X]
        pose[1] += math.sin(beta) * x[_WAVE_X]
        pose[2] += x[_WAVE_PSI]
    return pose


def _next_times(model: PlantModel, state: PlantState) -> list[float]:
    p = model.params
    times = [
        state.t0 + state.k_env * p.environment_period,
        state.t0 + state.k_sensor * p.sensor_period,
    ]
    times += [tf for tf in model.fail_times if tf >= 0.0 and tf > state.t + _EPS_T]
    d = p.gnss_dropout
    if d.duration > 0.0:
        times += [te for te in (d.start, d.start + d.duration) if te > state.t + _EPS_T]
    return times


def _process_events(model: PlantModel, state: PlantState, rng: np.random.Generator) -> PlantState:
    """Take every sample due at ``state.t``: environment first, then sensors, then GNSS."""
    p = model.params
    t = state.t
    if abs(state.t0 + state.k_env * p.environment_period - t) <= _EPS_T:
        state = _env_sample(model, state, rng)
    if abs(state.t0 + state.k_sensor * p.sensor_period - t) <= _EPS_T:
        state = _sensor_sample(model, state, rng)
    lost = model.gnss_lost(t)
    if lost and state.held_xy is None:
        state = evolve(state, held_xy=_measured_xy(model, state))
    elif not lost and state.held_xy is not None:
        state = evolve(state, held_xy=None)
    return state


# ---------------------------------------------------------------- public API


def initial_state(model: PlantModel, t0: float, rng: np.random.Generator) -> PlantState:
    """The state at ``t0``: the paper's start by default, the environment at its means.

    Draws, in this order, the gust phases (``wind.components`` uniforms) and the first sensor
    noise sample (taken at t0).
    """
    p = model.params
    w = p.wind
    gusts = GustField.draw(w.speed, w.kappa, w.harris_length, w.f_min, w.f_max, w.components, rng)
    x = np.zeros(_N_STATE)
    i = p.initial
    x[_ETA] = (i.x, i.y, i.psi)
    x[_NU] = (i.u, i.v, i.r)
    x[_J] = p.jet_thrust0
    x[_PHI] = wrap_angles(np.array(p.jet_angle0))
    state = PlantState(
        t=t0,
        t0=t0,
        x=x,
        gusts=gusts,
        current_speed=p.current.speed,
        drift_force=p.waves.drift_mean,
        wave_noise=np.zeros(2),
        noise=np.zeros(6),
        k_env=1,
        k_sensor=0,
    )
    return _process_events(model, state, rng)


def check_commands(thrust_cmd: NDArray[np.float64], angle_cmd: NDArray[np.float64]) -> None:
    """Raise :class:`InputError` naming every non-finite command.

    Commands beyond the limits are not errors: the jets saturate them.
    """
    problems = [
        Problem(name, float(v), "must be finite")
        for signals, values in ((S.jet_thrust_cmd, thrust_cmd), (S.jet_angle_cmd, angle_cmd))
        for name, v in zip(signals.names, values, strict=True)
        if not math.isfinite(v)
    ]
    if problems:
        raise InputError(problems)


def step(
    model: PlantModel,
    state: PlantState,
    thrust_cmd: NDArray[np.float64],
    angle_cmd: NDArray[np.float64],
    t_end: float,
    rng: np.random.Generator,
) -> PlantState:
    """Advance ``state`` to ``t_end`` under constant commands (thrust [N], angle [rad], shape (3,)).

    Raises
    ------
    InputError
        If a command is not finite (the given state is untouched: it is never mutated).
    ValueError
        If ``t_end`` is before ``state.t``.
    """
    thrust = np.asarray(thrust_cmd, dtype=float).tolist()
    angle = np.asarray(angle_cmd, dtype=float).tolist()
    if not all_finite((thrust, angle)):
        check_commands(thrust_cmd, angle_cmd)
    if t_end < state.t - _EPS_T:
        raise ValueError(f"t_end = {t_end} is before the state's time {state.t}")
    while state.t < t_end - _EPS_T:
        t_next = min([t_end, *(te for te in _next_times(model, state) if te > state.t + _EPS_T)])
        if abs(t_next - t_end) <= _EPS_T:
            t_next = t_end
        x = _rk4(model, state, state.t, t_next, thrust, angle)
        x[_PHI] = map(wrap_angle, x[_PHI])  # the jet angles φ
        state = _process_events(model, evolve(state, t=t_next, x=np.array(x)), rng)
    return state


def outputs(model: PlantModel, state: PlantState) -> PlantOutputs:
    """Everything the plant publishes at ``state.t``."""
    x = state.x.tolist()  # on Python floats, element by element as the vector forms
    pose = _pose_scalar(model, x)
    pose_psi = x[_ETA][2]  # the heading of the rigid body (without wave motion)
    noise = state.noise.tolist()
    meas = [a + n for a, n in zip(pose, noise, strict=False)]  # the first 3 of 6
    gnss_ok = state.held_xy is None
    if state.held_xy is not None:
        meas[:2] = state.held_xy.tolist()
    pose[2] = wrap_angle(pose[2])
    meas[2] = wrap_angle(meas[2])
    velocity = x[_NU]
    env = (state.current_speed, state.drift_force)
    return PlantOutputs(
        pose=np.array(pose),
        velocity=np.array(velocity),
        pose_meas=np.array(meas),
        velocity_meas=np.array([v + n for v, n in zip(velocity, noise[3:], strict=True)]),
        gnss_ok=gnss_ok,
        jet_thrust=np.array(x[_J]),
        jet_angle=np.array(x[_PHI]),
        jet_ok=np.array([not failed for failed in model.jets_failed(state.t)]),
        tau_c=np.array(jet_load(model.B_rows, x[_J], x[_PHI])),
        tau_env=np.array(
            _env_load(model, env, state.t, pose_psi, velocity[0], velocity[1], state.gusts)
        ),
        energy=np.array(x[_E]),
        sea=np.array(_sea(model, state)),
    )


def _sea(model: PlantModel, state: PlantState) -> list[float]:
    """The sea at ``state.t``: wind speed (mean + gust) and direction, current speed and
    direction, wave-drift force and direction (directions toward, in {I})."""
    w = model.params.wind
    wind = w.speed + (state.gusts(state.t) if w.gusts else 0.0)
    return [
        wind,
        model.wind_direction,
        state.current_speed,
        model.current_direction,
        state.drift_force,
        model.wave_direction,
    ]
