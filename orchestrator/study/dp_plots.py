"""The figures a DP engineer looks at beside the track and the thrusts.

- :func:`plot_jet_angles`: each jet's commanded and actual azimuth. A pump-jet turns at a
  limited rate: the gap between the two is where thrust goes the wrong way (most visible after a
  jet fails and the others take its load);
- :func:`plot_energy`: the cumulative energy ∫ΣJ_i² dt against time (Table I's metric);
- :func:`plot_forces`: the commanded load τ_cmd against the load the jets deliver, τ_c;
- :func:`plot_estimate`: with the observer on, the controller's estimate of the pose against the
  truth (and the measurement it filters).

Each takes the recorded DataFrame (``time`` plus ``<instance>.<variable>`` columns) and a path,
names the columns it needs and does not find in a :class:`~.metrics.MissingColumnsError`, and
draws headless like :mod:`.plots`.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from .metrics import JETS, TIME_COLUMN, require_columns
from .plots import DPI, _figure, _save, _series, _shade, _title

__all__ = ["columns_read", "plot_energy", "plot_estimate", "plot_forces", "plot_jet_angles"]

_AXES = (("Fx", "Fx [kN]", 1e3), ("Fy", "Fy [kN]", 1e3), ("Nz", "Nz [kN·m]", 1e3))
_POSE = (("x", "x (north) [m]", 1.0), ("y", "y (east) [m]", 1.0), ("psi", "ψ [deg]", None))


def columns_read() -> tuple[str, ...]:
    """Every column these figures may read."""
    return (
        TIME_COLUMN,
        *(f"plant.jet_angle.{j}" for j in JETS),
        *(f"allocator.jet_angle_cmd.{j}" for j in JETS),
        *(f"plant.jet_ok.{j}" for j in JETS),
        "plant.energy.thrust_squared",
        *(f"controller.tau_cmd.{a}" for a, _, _ in _AXES),
        *(f"plant.tau_c.{a}" for a, _, _ in _AXES),
        *(f"controller.estimate.{a}" for a, _, _ in _POSE),
        *(f"plant.pose.{a}" for a, _, _ in _POSE),
        *(f"plant.pose_meas.{a}" for a, _, _ in _POSE),
    )


_LEGEND: dict[str, Any] = {
    "loc": "lower center",
    "bbox_to_anchor": (0.5, 1.0),
    "fontsize": "small",
    "frameon": False,
}


def _finish(
    fig: Figure,
    axes: Any,
    t: np.ndarray,
    title: str,
    run_label: str | None,
    path: Path | str,
    dpi: int,
) -> Path:
    """Time on the last axes, from the first sample to the last; the title; saved."""
    axes[-1].set_xlabel("time [s]")
    axes[-1].set_xlim(t[0], t[-1])
    _title(fig, title, None, run_label)
    return _save(fig, path, dpi)


def _panels(
    df: pd.DataFrame, groups: tuple[str, ...], rows: tuple[tuple[Any, ...], ...], what: str
) -> tuple[np.ndarray, Figure, Any]:
    """The time, and a figure of one axes per row, for the ``groups``' columns of every row's
    axis (``<group>.<axis>``), which must all be recorded."""
    needed = [f"{group}.{row[0]}" for group in groups for row in rows]
    require_columns(df, (TIME_COLUMN, *needed), what)
    fig = _figure(9.0, 7.4)
    return _series(df, TIME_COLUMN), fig, fig.subplots(len(rows), 1, sharex=True)


def _degrees(values: np.ndarray) -> np.ndarray:
    """Angles [rad] in degrees, unwrapped so a turn through ±180° draws as one line."""
    return np.degrees(np.unwrap(values))


def plot_jet_angles(
    df: pd.DataFrame, path: Path | str, *, run_label: str | None = None, dpi: int = DPI
) -> Path:
    """Each jet's actual azimuth ``plant.jet_angle.<i>`` and the allocator's command
    ``allocator.jet_angle_cmd.<i>`` [deg] against time; a failed jet's span shaded."""
    actual = [f"plant.jet_angle.{j}" for j in JETS]
    require_columns(df, (TIME_COLUMN, *actual), "plot_jet_angles")
    t = _series(df, TIME_COLUMN)
    fig = _figure(9.0, 7.4)
    axes = fig.subplots(len(JETS), 1, sharex=True)
    failed = False
    for ax, jet in zip(axes, JETS, strict=True):
        command = f"allocator.jet_angle_cmd.{jet}"
        if command in df.columns:
            ax.plot(t, _degrees(_series(df, command)), color="0.55", lw=1.0, label="commanded")
        ax.plot(t, _degrees(_series(df, f"plant.jet_angle.{jet}")), lw=1.6, label="actual")
        ok = f"plant.jet_ok.{jet}"
        if ok in df.columns:
            failed |= _shade(ax, t, _series(df, ok))
        ax.set_ylabel(f"φ_{jet} [deg]")
        ax.grid(True, alpha=0.4)
    handles, labels = axes[0].get_legend_handles_labels()
    if failed:
        handles.append(Patch(color="tab:red", alpha=0.15, lw=0))
        labels.append("jet failed")
    axes[0].legend(handles, labels, **_LEGEND, ncol=len(labels))
    return _finish(fig, axes, t, "Jet azimuths: commanded and actual", run_label, path, dpi)


def plot_energy(
    df: pd.DataFrame, path: Path | str, *, run_label: str | None = None, dpi: int = DPI
) -> Path:
    """The cumulative energy ``plant.energy.thrust_squared`` [kN²·s] against time."""
    column = "plant.energy.thrust_squared"
    require_columns(df, (TIME_COLUMN, column), "plot_energy")
    t, energy = _series(df, TIME_COLUMN), _series(df, column) / 1e6
    fig = _figure(9.0, 4.0)
    ax = fig.add_subplot()
    ax.plot(t, energy, lw=1.8)
    ax.annotate(f"{energy[-1]:.4g} kN²·s at the end", (t[-1], energy[-1]), xytext=(-8, -4),
                textcoords="offset points", ha="right", va="top")  # fmt: skip
    ax.set_xlabel("time [s]")
    ax.set_ylabel("∫ΣJ_i² dt [kN²·s]")
    ax.set_xlim(t[0], t[-1])
    ax.grid(True, alpha=0.4)
    _title(fig, "Cumulative energy", None, run_label)
    return _save(fig, path, dpi)


def plot_forces(
    df: pd.DataFrame, path: Path | str, *, run_label: str | None = None, dpi: int = DPI
) -> Path:
    """The controller's command ``controller.tau_cmd`` against the load the jets deliver,
    ``plant.tau_c`` (Fx, Fy [kN], Nz [kN·m], in {B})."""
    t, fig, axes = _panels(df, ("controller.tau_cmd", "plant.tau_c"), _AXES, "plot_forces")
    for ax, (axis, label, scale) in zip(axes, _AXES, strict=True):
        ax.plot(t, _series(df, f"controller.tau_cmd.{axis}") / scale, color="0.55", lw=1.0,
                label="commanded τ_cmd")  # fmt: skip
        ax.plot(t, _series(df, f"plant.tau_c.{axis}") / scale, lw=1.6, label="delivered τ_c")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.4)
    axes[0].legend(**_LEGEND, ncol=2)
    title = "Control load: commanded and delivered (in {B})"
    return _finish(fig, axes, t, title, run_label, path, dpi)


def plot_estimate(
    df: pd.DataFrame, path: Path | str, *, run_label: str | None = None, dpi: int = DPI
) -> Path:
    """The controller's estimate ``controller.estimate.{x,y,psi}`` minus the true pose, beside
    the measurement minus the truth (what the observer filters)."""
    t, fig, axes = _panels(df, ("controller.estimate", "plant.pose"), _POSE, "plot_estimate")
    for ax, (axis, label, _) in zip(axes, _POSE, strict=True):
        truth = _series(df, f"plant.pose.{axis}")
        error = _series(df, f"controller.estimate.{axis}") - truth
        measured = f"plant.pose_meas.{axis}"
        if axis == "psi":  # the smallest angle between them, in degrees
            error = np.degrees(np.angle(np.exp(1j * error)))
        spread = [np.abs(error)]
        if measured in df.columns:
            noise = _series(df, measured) - truth
            if axis == "psi":
                noise = np.degrees(np.angle(np.exp(1j * noise)))
            ax.plot(t, noise, ".", ms=1.5, color="0.65", label="measurement − truth")
            spread.append(np.abs(noise))
        ax.plot(t, error, lw=1.6, label="estimate − truth")
        # the scale of the steady errors: an observer's start-up transient is left off the axes
        limit = 1.25 * max(float(np.quantile(v, 0.99)) for v in spread)
        ax.set_ylim(-limit, limit)
        settled = t >= t[0] + 0.05 * (t[-1] - t[0])  # past the observer's start-up
        rms = math.sqrt(float(np.mean(error[settled] ** 2)))
        unit = "deg" if axis == "psi" else "m"
        ax.set_ylabel(label.replace(" [", " error ["))
        since = float(t[settled][0])
        ax.text(0.99, 0.95, f"estimate error RMS {rms:.3g} {unit} (from {since:.3g} s)",
                transform=ax.transAxes, ha="right", va="top", fontsize="small")  # fmt: skip
        ax.grid(True, alpha=0.4)
    axes[0].legend(**_LEGEND, ncol=2, markerscale=6)
    title = "The controller's estimate of the pose, against the truth"
    return _finish(fig, axes, t, title, run_label, path, dpi)
