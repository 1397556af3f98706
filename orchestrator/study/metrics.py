"""The metrics every run reports (``docs/scenarios.md``, "Metrics every run reports").

Computed from a recorded run: a :class:`pandas.DataFrame` with a ``time`` column [s] and one
column ``<instance>.<variable>`` per recorded variable, one row per (decimated) communication
point, the first at t0. Everything is computed from the plant's *true* state (``plant.pose.*``),
never from the noisy measurement.

Definitions (samples k = 0 … n−1 at times t_k; d_k the distance of the true position to the
target centre; r the target radius):

- **inside**: d_k ≤ r (the boundary counts as inside).
- **crossing**: a change of the inside/outside state between consecutive samples, i.e. a k ≥ 1
  with inside_k ≠ inside_(k−1). From the paper's start (−20, −20), 28.28 m out, a run that enters
  and stays has exactly one crossing; enter–leave–enter is three.
- **entry time t_in**: the time of the first sample of the final run of inside samples, i.e. the
  first sample time from which every later sample is inside. None when the last sample is
  outside (the run ends outside, or re-exits and never comes back). A run that starts inside and
  never leaves has t_in = t0. It is resolved to one sample (no interpolation between samples): the
  true crossing lies in (t_(k_in − 1), t_(k_in)].
- **first entry time**: the time t_(k_1) of the first inside sample k_1 (t0 for a run that
  starts inside); None if no sample is inside. t_in ≥ it, equal when the platform never leaves
  after it; resolved to one sample like t_in.
- **exits after the first entry**: the number of inside → outside changes between consecutive
  samples k > k_1 (inside_(k−1) and not inside_k); 0 without an entry. Entering, overshooting
  out and coming back to stay is 1 exit (3 crossings from outside); a run that starts inside and
  never leaves has 0.
- **peak distance after the first entry**: max d_k over k ≥ k_1 [m] (None if never inside):
  how far the platform overshoots out again. ≤ r exactly when there is no exit.
- **weak positioning** (the paper's section IV), true if any of:
  (a) ``"no permanent entry"``: t_in is None;
  (b) ``"oscillation about the boundary"``: more than 2 crossings;
  (c) ``"left 2·d_init"``: max_k d_k > max(2·d_init, r), d_init = d_0. For every start at least
  r/2 from the centre (the paper's is 28.28 m away) this is exactly the spec's "the distance
  ever exceeds 2·d_init"; the floor r only keeps (c) meaningful for a start at (or next to) the
  centre, where 2·d_init → 0 would flag any motion at all. Leaving the circle from such a start
  is caught by (a) and (b).
- **heading error**: |wrap(ψ_k − ψ_R)|, wrap to (−π, π], so 179° against −179° is 2°; its
  maximum over the samples k ≥ k_in, in degrees; ``heading_ok`` is that maximum ≤ 10° (None
  without an entry).
- **time at limit** of jet i: the fraction of *all* samples with J_i ≥ (1 − ε)·L_k, J_i the
  jet's actual thrust, L_k = min(J_max, ``allocator.tul.limit``_k) (J_max alone when the TUL
  column is absent, or at a sample where it is not finite) and ε = ``at_limit_rtol`` = 5 % by
  default. Rows are equally spaced, so the fraction of samples is the fraction of time. The band
  is one-sided (anything above (1 − ε)·L counts) and 5 % wide because the actual thrust never
  sits exactly on the limit, for three reasons:
  (1) it follows its clipped command through a lag, J̇ = (L − J)/τ_J with τ_J = 1 s, so after
  every dip of the command (a jet turning, the allocation passing a singular direction) it takes
  τ_J·ln(δ/ε) to come back within ε of L: 1.4 s from a 20 % dip with ε = 5 %, 3.7 s with 0.5 %;
  (2) the TUL limit is computed from the *measured* position, so it carries the ±1 m noise,
  relative σ_d/a ≈ 2 % in case B (a = 25.41 m; measured std 2.1 %), which the lagging thrust
  averages out: a band narrower than ≈ 2σ counts noise, not saturation;
  (3) when the limit falls (p shrinking as the platform closes in) the thrust lags *above* it
  by ≈ −L̇·τ_J, still pinned by it: hence one-sided.
  Measured on the paper's case A (no TUL, 107 s, commands clipped in 98–99 % of the samples):
  ε = 0.5 % gives 67–80 %, 2 % gives 82–90 %, 5 % gives 94–96 %. A jet at 95 % of its limit
  delivers 90 % of the limit's thrust squared: for the energy it is at the limit.
- **time command at limit** of jet i (when ``allocator.jet_thrust_cmd.<i>`` is recorded): the
  fraction of samples in which the allocator clipped the jet's command, J_i,cmd ≥ L_k·(1 − 1e-6)
  (the allocator sets a clipped command to the limit itself, so this needs no physical
  tolerance): how often the limit binds, free of the jet's lag.
- A failed jet (its thrust decaying to 0, its command 0) is not at its limit.

- **window** (a scenario's ``[[windows]]``, e.g. from a jet's failure to the end): over the
  samples with start ≤ t_k ≤ end, the max and RMS distance, the max heading error, whether every
  sample is inside the circle, whether the heading stays within ±10°, and ``held``, both.

The energy integrals are the plant's cumulative outputs, read from the last row
(``docs/model.md``, "Energy metrics"): thrust-squared reported in kN²·s (N²·s / 1e6), the
impulse in N·s, the propulsion energy in J.

Only numpy and pandas: nothing here imports ``fmus``.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

__all__ = [
    "AT_LIMIT_RTOL",
    "COMMAND_AT_LIMIT_RTOL",
    "ENERGY_COLUMNS",
    "HEADING_TOLERANCE_DEG",
    "JETS",
    "POSE_COLUMNS",
    "REASON_LEFT",
    "REASON_NO_ENTRY",
    "REASON_OSCILLATION",
    "TIME_COLUMN",
    "TUL_LIMIT_COLUMN",
    "Metrics",
    "MissingColumnsError",
    "WindowMetrics",
    "columns_read",
    "command_column",
    "compute_metrics",
    "count_crossings",
    "count_exits",
    "entry_index",
    "first_entry_index",
    "require_columns",
    "thrust_column",
    "wrap_angle",
]

logger = logging.getLogger(__name__)

TIME_COLUMN = "time"
POSE_COLUMNS = ("plant.pose.x", "plant.pose.y", "plant.pose.psi")
ENERGY_COLUMNS = {
    "thrust_squared": "plant.energy.thrust_squared",
    "thrust_impulse": "plant.energy.thrust_impulse",
    "propulsion": "plant.energy.propulsion",
}
JETS = ("A", "B", "C")
TUL_LIMIT_COLUMN = "allocator.tul.limit"
HEADING_TOLERANCE_DEG = 10.0
AT_LIMIT_RTOL = 0.05  # ε of "time at limit" (module docstring: why 5 %)
COMMAND_AT_LIMIT_RTOL = 1e-6  # a clipped command equals the limit up to round-off
MAX_CROSSINGS = 2


def columns_read() -> tuple[str, ...]:
    """Every column :func:`compute_metrics` may read (a run loads only these to compute them)."""
    return (
        TIME_COLUMN,
        *POSE_COLUMNS,
        *ENERGY_COLUMNS.values(),
        *(thrust_column(j) for j in JETS),
        *(command_column(j) for j in JETS),
        TUL_LIMIT_COLUMN,
    )


REASON_NO_ENTRY = "no permanent entry"
REASON_OSCILLATION = "oscillation about the boundary"
REASON_LEFT = "left 2·d_init"


class MissingColumnsError(ValueError):
    """A recorded run lacks columns a computation needs; ``missing`` names them all."""

    def __init__(self, missing: Sequence[str], what: str) -> None:
        self.missing = tuple(missing)
        self.what = what
        super().__init__(f"{what} needs the column(s) {', '.join(self.missing)}, not recorded")


def require_columns(df: pd.DataFrame, columns: Iterable[str], what: str) -> None:
    """Raise :class:`MissingColumnsError` naming every one of ``columns`` absent from ``df``."""
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise MissingColumnsError(missing, what)


def thrust_column(jet: str) -> str:
    """The column of jet ``jet``'s actual thrust [N], e.g. ``plant.jet_thrust.A``."""
    return f"plant.jet_thrust.{jet}"


def command_column(jet: str) -> str:
    """The column of the allocator's thrust command [N] of jet ``jet``."""
    return f"allocator.jet_thrust_cmd.{jet}"


def wrap_angle(angle: NDArray[np.float64]) -> NDArray[np.float64]:
    """Wrap angles [rad] to (−π, π]."""
    wrapped = np.mod(angle + math.pi, 2.0 * math.pi) - math.pi  # [−π, π)
    return np.where(wrapped == -math.pi, math.pi, wrapped)


def count_crossings(inside: NDArray[np.bool_]) -> int:
    """Changes of the inside/outside state between consecutive samples."""
    return int(np.count_nonzero(inside[1:] != inside[:-1]))


def first_entry_index(inside: NDArray[np.bool_]) -> int | None:
    """Index of the first inside sample; None if no sample is inside."""
    found = np.flatnonzero(inside)
    return int(found[0]) if found.size else None


def count_exits(inside: NDArray[np.bool_]) -> int:
    """Inside → outside changes between consecutive samples."""
    return int(np.count_nonzero(inside[:-1] & ~inside[1:]))


def entry_index(inside: NDArray[np.bool_]) -> int | None:
    """Index of the first sample of the final run of inside samples; None if the last is out."""
    if inside.size == 0 or not inside[-1]:
        return None
    outside = np.flatnonzero(~inside)
    return 0 if outside.size == 0 else int(outside[-1]) + 1


@dataclass(frozen=True)
class WindowMetrics:
    """How the platform held its target over one time window (module docstring: "window")."""

    name: str
    start_s: float  # s
    end_s: float  # s
    samples: int  # count
    max_distance_m: float  # m
    rms_distance_m: float  # m
    max_heading_error_deg: float  # deg
    inside: bool  # every sample within the radius
    heading_ok: bool  # every sample within ±10°

    @property
    def held(self) -> bool:
        """Inside the circle and within the heading tolerance for the whole window."""
        return self.inside and self.heading_ok


@dataclass(frozen=True)
class Metrics:
    """What a run achieved, from the plant's true state (module docstring: the definitions).

    Attributes
    ----------
    energy_thrust_squared_kN2s, energy_thrust_impulse_Ns, energy_propulsion_J
        The plant's energy integrals at the end of the run (None if the column was not recorded).
    entry_time
        t_in, the first time from which the platform stays inside the circle to the end; None if
        it ends outside.
    crossings
        Changes of the inside/outside state between consecutive samples.
    first_entry_time
        The time of the first sample inside the circle (None if never inside).
    exits_after_first_entry
        Inside → outside changes after the first entry (0 if never inside).
    peak_distance_after_first_entry_m
        Max distance to the target centre from the first entry on (None if never inside): the
        overshoot's peak when the platform leaves again.
    weak_positioning, weak_reasons
        The paper's weak positioning, and which of its three conditions hold.
    max_heading_error_deg_after_entry, heading_ok
        max |wrap(ψ − ψ_R)| over the samples from t_in on, and whether it is ≤ 10° (None
        without an entry).
    max_distance_after_entry_m, rms_distance_after_entry_m
        Max and RMS distance to the target centre from t_in on (None without an entry).
    final_distance_m, d_init_m
        Distance to the target centre at the last and the first sample.
    time_at_limit
        Jet → fraction of samples whose actual thrust is at its limit (J_max or the TUL limit,
        within ``at_limit_rtol``); jets whose thrust was not recorded are absent.
    time_command_at_limit
        Jet → fraction of samples whose allocator command was clipped to the limit; jets whose
        command was not recorded are absent.
    duration_s, radius_m, at_limit_rtol
        t_last − t0, and the target radius and at-limit band ε the metrics were computed with.
    windows
        One :class:`WindowMetrics` per window the scenario asked for.
    """

    energy_thrust_squared_kN2s: float | None  # kN²·s: ∫ Σ J_i² dt / 1e6
    energy_thrust_impulse_Ns: float | None  # N·s: ∫ Σ J_i dt
    energy_propulsion_J: float | None  # J: ∫ Σ J_i^1.5 / √(2ρA_n) dt
    entry_time: float | None  # s
    crossings: int  # count
    first_entry_time: float | None  # s
    exits_after_first_entry: int  # count
    peak_distance_after_first_entry_m: float | None  # m
    weak_positioning: bool
    weak_reasons: tuple[str, ...]
    max_heading_error_deg_after_entry: float | None  # deg
    heading_ok: bool | None
    max_distance_after_entry_m: float | None  # m
    rms_distance_after_entry_m: float | None  # m
    final_distance_m: float  # m
    time_at_limit: dict[str, float]  # jet → fraction in [0, 1]
    time_command_at_limit: dict[str, float]  # jet → fraction in [0, 1]
    d_init_m: float  # m
    duration_s: float  # s
    radius_m: float  # m
    at_limit_rtol: float  # fraction: ε of time_at_limit
    windows: tuple[WindowMetrics, ...] = ()

    @property
    def success(self) -> bool:
        """The paper's task: no weak positioning and the heading within ±10° after entry."""
        return not self.weak_positioning and self.heading_ok is True

    def as_dict(self) -> dict[str, Any]:
        """Plain JSON-serialisable values (tuples become lists, None stays None)."""
        out = asdict(self)
        out["weak_reasons"] = list(self.weak_reasons)
        out["time_at_limit"] = {k: float(v) for k, v in self.time_at_limit.items()}
        out["time_command_at_limit"] = {k: float(v) for k, v in self.time_command_at_limit.items()}
        out["success"] = self.success
        out["windows"] = [{**asdict(w), "held": w.held} for w in self.windows]
        return out


def _column(df: pd.DataFrame, name: str) -> NDArray[np.float64]:
    values = df[name].to_numpy(dtype=np.float64)
    if not np.all(np.isfinite(values)):
        raise ValueError(f"column {name} has non-finite values (NaN or inf)")
    return values


def _final_energy(df: pd.DataFrame, name: str) -> float | None:
    if name not in df.columns:
        return None
    values = df[name].to_numpy(dtype=np.float64)
    finite = values[np.isfinite(values)]
    return float(finite[-1]) if finite.size else None


def _limit(df: pd.DataFrame, thrust_max: float) -> NDArray[np.float64]:
    """L_k = min(J_max, TUL limit) per sample, J_max where the TUL limit is absent or not finite."""
    if TUL_LIMIT_COLUMN not in df.columns:
        logger.info("no %s column: every jet's limit is thrust_max", TUL_LIMIT_COLUMN)
        return np.full(len(df), thrust_max)
    tul = df[TUL_LIMIT_COLUMN].to_numpy(dtype=np.float64)
    return np.where(np.isfinite(tul), np.minimum(tul, thrust_max), thrust_max)


def _time_at_limit(
    df: pd.DataFrame, limit: NDArray[np.float64], column: Callable[[str], str], rtol: float
) -> dict[str, float]:
    """Jet → fraction of samples with ``df[column(jet)] ≥ (1 − rtol)·limit``."""
    fractions: dict[str, float] = {}
    for jet in JETS:
        name = column(jet)
        if name in df.columns:
            thrust = df[name].to_numpy(dtype=np.float64)
            at_limit = np.isfinite(thrust) & (thrust >= (1.0 - rtol) * limit)
            fractions[jet] = float(np.mean(at_limit))
    return fractions


def compute_metrics(
    df: pd.DataFrame,
    *,
    target: tuple[float, float, float] = (0.0, 0.0, 0.0),
    radius: float = 5.0,
    thrust_max: float = 20_000.0,
    at_limit_rtol: float = AT_LIMIT_RTOL,
    windows: Sequence[tuple[str, float, float]] = (),
) -> Metrics:
    """The metrics of a recorded run.

    Parameters
    ----------
    df
        The recorded run. Required: ``time`` [s] (strictly increasing), ``plant.pose.x``,
        ``plant.pose.y`` [m] and ``plant.pose.psi`` [rad] (true pose). Optional: the three
        ``plant.energy.*`` (energies None without them), ``plant.jet_thrust.A/B/C`` [N] (time
        at limit only for the jets present), ``allocator.jet_thrust_cmd.A/B/C`` [N] (time the
        command is clipped, likewise) and ``allocator.tul.limit`` [N] (without it every jet's
        limit is ``thrust_max``).
    target
        (x_R [m], y_R [m], ψ_R [rad]): the circle's centre and the reference heading.
    radius
        r [m], the target circle's radius.
    thrust_max
        J_max [N], each jet's thrust limit.
    at_limit_rtol
        ε, the relative band below the limit that counts as "at the limit" (module docstring).
    windows
        (name, start [s], end [s]) of each window to assess (module docstring: "window").

    Raises
    ------
    MissingColumnsError
        (a ValueError) naming every required column that is absent.
    ValueError
        An empty run, a time column that does not increase, non-finite pose values, or a
        non-positive ``radius`` or ``thrust_max``.
    """
    require_columns(df, (TIME_COLUMN, *POSE_COLUMNS), "compute_metrics")
    if len(df) == 0:
        raise ValueError("compute_metrics needs at least one recorded row")
    if not (radius > 0.0 and math.isfinite(radius)):
        raise ValueError(f"radius must be a finite number > 0, got {radius}")
    if not (thrust_max > 0.0 and math.isfinite(thrust_max)):
        raise ValueError(f"thrust_max must be a finite number > 0, got {thrust_max}")
    if not 0.0 <= at_limit_rtol < 1.0:
        raise ValueError(f"at_limit_rtol must be in [0, 1), got {at_limit_rtol}")
    t = _column(df, TIME_COLUMN)
    if np.any(np.diff(t) <= 0.0):
        raise ValueError("column time must be strictly increasing")
    x, y, psi = (_column(df, name) for name in POSE_COLUMNS)
    x_R, y_R, psi_R = (float(v) for v in target)

    distance = np.hypot(x - x_R, y - y_R)
    inside = distance <= radius
    crossings = count_crossings(inside)
    k_in = entry_index(inside)
    d_init = float(distance[0])
    k_first = first_entry_index(inside)

    reasons: list[str] = []
    if k_in is None:
        reasons.append(REASON_NO_ENTRY)
    if crossings > MAX_CROSSINGS:
        reasons.append(REASON_OSCILLATION)
    if float(np.max(distance)) > max(2.0 * d_init, radius):
        reasons.append(REASON_LEFT)

    entry_time = heading_max = d_max = d_rms = None
    heading_ok = None
    if k_in is not None:
        entry_time = float(t[k_in])
        error = np.abs(wrap_angle(psi[k_in:] - psi_R))
        heading_max = math.degrees(float(np.max(error)))
        heading_ok = heading_max <= HEADING_TOLERANCE_DEG
        after = distance[k_in:]
        d_max = float(np.max(after))
        d_rms = float(np.sqrt(np.mean(after**2)))

    limit = _limit(df, thrust_max)
    missing_energy = [c for c in ENERGY_COLUMNS.values() if c not in df.columns]
    if missing_energy:
        logger.warning("energies not recorded: %s", ", ".join(missing_energy))
    squared = _final_energy(df, ENERGY_COLUMNS["thrust_squared"])

    return Metrics(
        energy_thrust_squared_kN2s=None if squared is None else squared / 1e6,
        energy_thrust_impulse_Ns=_final_energy(df, ENERGY_COLUMNS["thrust_impulse"]),
        energy_propulsion_J=_final_energy(df, ENERGY_COLUMNS["propulsion"]),
        entry_time=entry_time,
        crossings=crossings,
        first_entry_time=None if k_first is None else float(t[k_first]),
        exits_after_first_entry=0 if k_first is None else count_exits(inside[k_first:]),
        peak_distance_after_first_entry_m=(
            None if k_first is None else float(np.max(distance[k_first:]))
        ),
        weak_positioning=bool(reasons),
        weak_reasons=tuple(reasons),
        max_heading_error_deg_after_entry=heading_max,
        heading_ok=heading_ok,
        max_distance_after_entry_m=d_max,
        rms_distance_after_entry_m=d_rms,
        final_distance_m=float(distance[-1]),
        time_at_limit=_time_at_limit(df, limit, thrust_column, at_limit_rtol),
        time_command_at_limit=_time_at_limit(df, limit, command_column, COMMAND_AT_LIMIT_RTOL),
        d_init_m=d_init,
        duration_s=float(t[-1] - t[0]),
        radius_m=float(radius),
        at_limit_rtol=float(at_limit_rtol),
        windows=tuple(_window(window, t, distance, psi - psi_R, radius) for window in windows),
    )


def _window(
    window: tuple[str, float, float],
    t: NDArray[np.float64],
    distance: NDArray[np.float64],
    heading_error: NDArray[np.float64],
    radius: float,
) -> WindowMetrics:
    name, start, end = window
    chosen = (t >= start) & (t <= end)
    if not np.any(chosen):
        raise ValueError(f"window {name!r} [{start}, {end}] s holds no recorded sample")
    d = distance[chosen]
    heading = math.degrees(float(np.max(np.abs(wrap_angle(heading_error[chosen])))))
    return WindowMetrics(
        name=name,
        start_s=float(start),
        end_s=float(end),
        samples=int(np.count_nonzero(chosen)),
        max_distance_m=float(np.max(d)),
        rms_distance_m=float(np.sqrt(np.mean(d**2))),
        max_heading_error_deg=heading,
        inside=bool(np.all(d <= radius)),
        heading_ok=heading <= HEADING_TOLERANCE_DEG,
    )
