"""How well a vessel in an OSP case followed its reference: the figures a DP engineer compares
controllers by, from recorded signals alone (any case, any engine).

- the distance from the track to the reference (north, east) [m]: its maximum and RMS over the
  run, and its maximum after ``settle`` seconds;
- the heading error, wrapped to (−π, π] [rad], at most;
- the thrust energy ∫ Σ_i F_i² dt of the named load columns [N²·s] (the suite's energy measure,
  applied to another vendor's thruster commands), by the trapezoidal rule.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import pandas as pd

__all__ = ["TrackMetrics", "track_metrics"]


@dataclass(frozen=True)
class TrackMetrics:
    """The figures of one run (``None`` where the columns were not given)."""

    duration: float  # [s]
    max_distance: float  # [m]
    rms_distance: float  # [m]
    max_distance_settled: float | None  # [m], after ``settled_after``
    settled_after: float | None  # [s]
    max_heading_error: float | None  # [rad]
    thrust_energy: float | None  # [N²·s]
    loads: tuple[str, ...]

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready, with the heading error also in degrees."""
        out = asdict(self)
        out["loads"] = list(self.loads)
        if self.max_heading_error is not None:
            out["max_heading_error_deg"] = math.degrees(self.max_heading_error)
        return out

    def lines(self) -> list[str]:
        """The figures, one per line, for a person."""
        out = [
            f"distance to the reference: max {self.max_distance:.2f} m, "
            f"RMS {self.rms_distance:.2f} m over {self.duration:g} s"
        ]
        if self.max_distance_settled is not None:
            out.append(f"  after {self.settled_after:g} s: max {self.max_distance_settled:.2f} m")
        if self.max_heading_error is not None:
            out.append(f"heading error: max {math.degrees(self.max_heading_error):.1f} deg")
        if self.thrust_energy is not None:
            out.append(
                f"thrust energy, integral of the sum of squares of {', '.join(self.loads)}: "
                f"{self.thrust_energy / 1e6:.4g} kN2.s"
            )
        return out


def track_metrics(
    signals: pd.DataFrame,
    track: tuple[str, str],
    reference: tuple[str, str],
    heading: tuple[str, str] | None = None,
    loads: Sequence[str] = (),
    settle: float | None = None,
) -> TrackMetrics:
    """The figures of ``signals`` (a ``time`` column [s] and the named ones).

    ``track`` and ``reference`` name the north and east columns [m]; ``heading`` the vessel's
    and the reference's heading [rad]; ``loads`` the thrust columns [N] of the energy.

    Raises
    ------
    KeyError
        Naming every column ``signals`` lacks.
    """
    names = [*track, *reference, *(heading or ()), *loads]
    missing = [n for n in names if n not in signals.columns]
    if missing or "time" not in signals.columns:
        raise KeyError(f"no recorded column {', '.join(missing or ['time'])}")
    time = signals["time"].to_numpy(dtype=float)
    gap = np.hypot(
        signals[track[0]].to_numpy(dtype=float) - signals[reference[0]].to_numpy(dtype=float),
        signals[track[1]].to_numpy(dtype=float) - signals[reference[1]].to_numpy(dtype=float),
    )
    settled = gap[time >= settle] if settle is not None else None
    heading_error = None
    if heading is not None:
        error = signals[heading[0]].to_numpy(dtype=float) - signals[heading[1]].to_numpy(
            dtype=float
        )
        heading_error = float(np.max(np.abs(np.angle(np.exp(1j * error)))))
    energy = None
    if loads:
        power = np.sum([signals[n].to_numpy(dtype=float) ** 2 for n in loads], axis=0)
        energy = float(np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(time)))
    return TrackMetrics(
        duration=float(time[-1] - time[0]),
        max_distance=float(gap.max()),
        rms_distance=float(np.sqrt(np.mean(gap**2))),
        max_distance_settled=float(settled.max()) if settled is not None and settled.size else None,
        settled_after=settle,
        max_heading_error=heading_error,
        thrust_energy=energy,
        loads=tuple(loads),
    )
