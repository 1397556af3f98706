"""The sea: wind with Harris gusts, Gauss–Markov current and wave drift, first-order waves.

References: Fossen, *Handbook of Marine Craft Hydrodynamics and Motion Control* (2011),
ch. 8 (wind 8.1, waves 8.2, current 8.3). Directions are the direction a load travels toward,
in {I} from the x axis [rad]. Every random draw takes the ``numpy.random.Generator`` it is given.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "WMO_BEAUFORT",
    "GustField",
    "WaveMotionModel",
    "gauss_markov_step",
    "harris_spectrum",
    "wind_load",
    "wmo_wave_height",
]

WMO_BEAUFORT = (
    # (Beaufort number, upper bound of its mean wind [m/s], probable wave height H [m]), WMO.
    (0, 0.2, 0.0),
    (1, 1.5, 0.1),
    (2, 3.3, 0.2),
    (3, 5.4, 0.6),
    (4, 7.9, 1.0),
    (5, 10.7, 2.0),
    (6, 13.8, 3.0),
    (7, 17.1, 4.0),
    (8, 20.7, 5.5),
    (9, 24.4, 7.0),
)
"""The WMO Beaufort scale as the DP capability convention uses it (DNV-ST-0111 practice)."""

_MEMO_SIZE = 4


def wmo_wave_height(wind_speed: float) -> float:
    """The WMO probable wave height H [m] of a mean wind speed [m/s]: linear in the wind speed
    between the upper bounds of the Beaufort classes (:data:`WMO_BEAUFORT`), 0 at calm.

    Raises ``ValueError`` beyond Beaufort 9 (24.4 m/s), where the table ends.
    """
    if not 0.0 <= wind_speed <= WMO_BEAUFORT[-1][1]:
        raise ValueError(f"wind speed {wind_speed} m/s is outside 0 … {WMO_BEAUFORT[-1][1]} m/s")
    speeds = [0.0] + [v for _, v, _ in WMO_BEAUFORT]
    heights = [0.0] + [h for _, _, h in WMO_BEAUFORT]
    return float(np.interp(wind_speed, speeds, heights))


def harris_spectrum(
    f: NDArray[np.float64] | float, mean_speed: float, kappa: float, length: float
) -> NDArray[np.float64]:
    """Harris gust spectrum S(f) = 4κLU / (2 + (Lf/U)²)^(5/6) [(m/s)²/Hz] (Fossen 2011, 8.1.2).

    Its integral over 0 < f < ∞ is 4κU²·1.669: σ_g = 0.92 m/s at U = 7 m/s.
    """
    f = np.asarray(f, dtype=float)
    if mean_speed <= 0.0:
        return np.zeros_like(f)
    return 4.0 * kappa * length * mean_speed / (2.0 + (length * f / mean_speed) ** 2) ** (5.0 / 6.0)


@dataclass(frozen=True)
class GustField:
    """A gust realisation V_g(t) = Σ_k a_k cos(2π f_k t + θ_k) [m/s].

    Frequencies are the centres of ``n`` logarithmic bins over [f_min, f_max], amplitudes
    a_k = √(2 S(f_k) Δf_k), so Var V_g = Σ a_k²/2 ≈ ∫ S df over the band; phases θ_k are uniform.
    """

    omega: NDArray[np.float64]
    amplitude: NDArray[np.float64]
    phase: NDArray[np.float64]
    # V_g of the last few times asked: an RK4 step asks for t + h/2 twice, and its end time
    # again for the outputs and the next step (a pure function of t: the memo changes nothing).
    _memo: dict[float, float] = field(default_factory=dict, init=False, repr=False, compare=False)

    @classmethod
    def draw(
        cls,
        mean_speed: float,
        kappa: float,
        length: float,
        f_min: float,
        f_max: float,
        n: int,
        rng: np.random.Generator,
    ) -> GustField:
        """Sample the Harris spectrum; draws ``n`` phases from ``rng``."""
        edges = np.geomspace(f_min, f_max, n + 1)
        f = np.sqrt(edges[1:] * edges[:-1])
        amplitude = np.sqrt(2.0 * harris_spectrum(f, mean_speed, kappa, length) * np.diff(edges))
        phase = rng.uniform(0.0, 2.0 * math.pi, size=n)
        return cls(omega=2.0 * math.pi * f, amplitude=amplitude, phase=phase)

    def std(self) -> float:
        """The standard deviation of this realisation's process, √(Σ a_k²/2) [m/s]."""
        return float(np.sqrt(np.sum(self.amplitude**2) / 2.0))

    def __call__(self, t: float) -> float:
        """V_g(t) [m/s]."""
        memo = self._memo
        value = memo.get(t)
        if value is None:
            if len(memo) >= _MEMO_SIZE:
                memo.clear()
            value = memo[t] = float(self.amplitude @ np.cos(self.omega * t + self.phase))
        return value


def wind_load(
    wind_speed: float,
    wind_direction: float,
    psi: float,
    u: float,
    v: float,
    air_density: float,
    c_w: float,
    area: float,
    c_n: float,
    moment_arm: float,
) -> NDArray[np.float64]:
    """Wind load on the platform in {B} [N, N, N·m] from the wind relative to the platform.

    The relative wind is the wind velocity minus the platform velocity, both in {B}; the force
    ½ρ_a C_w A_w V_rw² acts along it and the yaw moment is ½ρ_a C_N A_w L_w V_rw² sin(2γ_rw),
    γ_rw the relative wind angle in {B}.
    """
    rel_x = wind_speed * math.cos(wind_direction - psi) - u
    rel_y = wind_speed * math.sin(wind_direction - psi) - v
    v_rw = math.hypot(rel_x, rel_y)
    q = 0.5 * air_density * area * v_rw
    gamma = math.atan2(rel_y, rel_x)
    return np.array(
        [q * c_w * rel_x, q * c_w * rel_y, q * v_rw * c_n * moment_arm * math.sin(2.0 * gamma)]
    )


def gauss_markov_step(
    value: float,
    mean: float,
    std: float,
    time_constant: float,
    dt: float,
    rng: np.random.Generator,
    lower: float = -math.inf,
    upper: float = math.inf,
) -> float:
    """One exact step of ẋ = −(x − mean)/T + w of stationary standard deviation ``std``, clipped.

    x(t + dt) = mean + (x − mean)·e^(−dt/T) + std·√(1 − e^(−2dt/T))·N(0, 1): without the clip the
    process has the same law whatever the sampling clock; a clip that binds (the drift's lower
    bound is only 2σ below its mean) shifts the stationary mean and std a little, and slightly
    differently for different clocks. Draws one standard normal from ``rng``.
    """
    decay = math.exp(-dt / time_constant)
    nxt = (
        mean + (value - mean) * decay + std * math.sqrt(1.0 - decay * decay) * rng.standard_normal()
    )
    return min(max(nxt, lower), upper)


@dataclass(frozen=True)
class WaveMotionModel:
    """Fossen's linear wave model h(s) = K_w s / (s² + 2λω₀s + ω₀²) (2011, eq. 8.112).

    State ξ = (ξ₁, ξ₂) per axis, ξ̇₁ = ξ₂, ξ̇₂ = −ω₀²ξ₁ − 2λω₀ξ₂ + K_w w, output ξ₂, driven by unit
    white noise w held over each environment sample (variance 1/Δt). The stationary standard
    deviation of the output is K_w/√(4λω₀); K_w is set from the significant amplitude (2σ).
    """

    omega0: float
    damping: float
    gain: NDArray[np.float64]  # K_w per axis (translation along the wave direction, yaw)

    @classmethod
    def from_amplitudes(
        cls, peak_period: float, damping: float, amplitudes: tuple[float, float]
    ) -> WaveMotionModel:
        """Gains giving significant amplitudes (2σ) of ``amplitudes`` [m, rad]."""
        omega0 = 2.0 * math.pi / peak_period
        sigma = np.asarray(amplitudes, dtype=float) / 2.0
        return cls(omega0=omega0, damping=damping, gain=sigma * math.sqrt(4.0 * damping * omega0))

    def derivative(self, xi: NDArray[np.float64], w: NDArray[np.float64]) -> NDArray[np.float64]:
        """ξ̇ for the stacked state (ξ₁ᵃ, ξ₂ᵃ, ξ₁ʸ, ξ₂ʸ) and held noise ``w`` (2,)."""
        return np.array(self.derivative_scalar(np.asarray(xi).tolist(), np.asarray(w).tolist()))

    def derivative_scalar(self, xi: list[float], w: list[float]) -> list[float]:
        """:meth:`derivative` on Python floats."""
        om2, c = self.omega0**2, 2.0 * self.damping * self.omega0
        g0, g1 = self.gain.tolist()
        return [
            xi[1],
            -om2 * xi[0] - c * xi[1] + g0 * w[0],
            xi[3],
            -om2 * xi[2] - c * xi[3] + g1 * w[1],
        ]
