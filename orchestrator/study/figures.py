"""The paper's figures laid out as the paper lays them out (Fig. 4–8), from recorded runs.

- :func:`plot_disturbances` (Fig. 4): the sea of one run against time, wind speed and
  direction, current speed and direction, the wave-drift force and the waves' direction.
- :func:`plot_thrusts_side_by_side` (Fig. 5, 6): the three jets' thrust [kN], the run without
  TUL in the left column and the run with TUL in the right one, one row per jet, one y-axis.
- :func:`plot_tracks_side_by_side` (Fig. 7, 8): the two runs' x–y tracks with the target circle,
  without TUL left and with TUL right, on the same axis limits.
- :func:`write_paper_figures`: all of them into a folder, from the ``compare`` command's runs.

Each figure function takes recorded DataFrames (``time`` plus ``<instance>.<variable>``
columns, as :mod:`.plots`) and a path and returns the path; it names the columns it
needs and does not find in a :class:`~orchestrator.study.metrics.MissingColumnsError`. The axes'
content is :mod:`.plots`' own (the same track, the same thrust panels as a run's
figures); headless like it (a :class:`~matplotlib.figure.Figure` on the Agg canvas).

Directions are the plant's: the direction the wind, the current and the waves go *toward*, in
{I}, from x_I toward y_I, drawn in degrees in [0, 360).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, MultipleLocator

from .metrics import (
    ENERGY_COLUMNS,
    JETS,
    TIME_COLUMN,
    TUL_LIMIT_COLUMN,
    MissingColumnsError,
    compute_metrics,
    entry_index,
    require_columns,
    thrust_column,
)
from .plots import (
    DPI,
    TRACK_COLUMNS,
    _draw_thrust,
    _draw_track,
    _figure,
    _readable_dots,
    _save,
    _series,
)

__all__ = [
    "SEA_COLUMNS",
    "columns_read",
    "plot_disturbances",
    "plot_thrusts_side_by_side",
    "plot_tracks_side_by_side",
    "same_sea",
    "write_paper_figures",
]

logger = logging.getLogger(__name__)

#: The plant's sea outputs Fig. 4 draws: (column, unit) — speeds, force and directions toward.
SEA_COLUMNS = (
    "plant.sea.wind_speed",  # m/s
    "plant.sea.wind_direction",  # rad, toward, {I}
    "plant.sea.current_speed",  # m/s
    "plant.sea.current_direction",  # rad, toward, {I}
    "plant.sea.drift_force",  # N
    "plant.sea.wave_direction",  # rad, toward, {I}
)

#: Fig. 4's rows: (legend name, magnitude column, scale, unit, magnitude axis label, direction
#: column, direction axis label, colour).
_SEA_ROWS = (
    ("wind", "plant.sea.wind_speed", 1.0, "m/s", "wind speed [m/s]",
     "plant.sea.wind_direction", "wind direction [deg]", "tab:blue"),
    ("current", "plant.sea.current_speed", 1.0, "m/s", "current speed [m/s]",
     "plant.sea.current_direction", "current direction [deg]", "tab:green"),
    ("wave drift", "plant.sea.drift_force", 1e-3, "kN", "wave-drift force [kN]",
     "plant.sea.wave_direction", "wave direction [deg]", "tab:purple"),
)  # fmt: skip
_MIN_DIRECTION_SPAN = 40.0  # deg: a steady direction is drawn in a band this wide
_SIDES = ("without TUL", "with TUL")
_ENERGY = ENERGY_COLUMNS["thrust_squared"]


def _degrees(angle: np.ndarray) -> np.ndarray:
    """Directions [rad] in degrees, continuous (unwrapped), their mean moved into [0, 360)."""
    deg = np.degrees(np.unwrap(angle))
    return deg - 360.0 * math.floor(float(np.mean(deg)) / 360.0) if deg.size else deg


def plot_disturbances(
    df: pd.DataFrame,
    path: Path | str,
    *,
    note: str | None = None,
    title: str | None = None,
    run_label: str | None = None,
    dpi: int = DPI,
) -> Path:
    """Fig. 4: the sea of a run against time, magnitudes left, directions (toward) right.

    Rows: wind (speed [m/s], direction [deg]), current (speed [m/s], direction [deg]), waves
    (the slowly varying drift force [kN], direction [deg]); each magnitude with its mean and
    standard deviation in the legend. Needs ``time`` and every one of :data:`SEA_COLUMNS`.
    ``note`` is a line under the title (e.g. whose sea it is).
    """
    require_columns(df, (TIME_COLUMN, *SEA_COLUMNS), "plot_disturbances")
    t = _series(df, TIME_COLUMN)
    fig = _figure(11.0, 7.5)
    axes = fig.subplots(len(_SEA_ROWS), 2, sharex=True, width_ratios=(3, 2))
    for (name, column, scale, unit, label, direction, direction_label, colour), (
        ax_m,
        ax_d,
    ) in zip(_SEA_ROWS, axes, strict=True):
        value = _series(df, column) * scale
        stats = f"mean {np.mean(value):.3g} {unit}, σ {np.std(value):.2g} {unit}"
        ax_m.plot(t, value, color=colour, lw=1.3, label=f"{name} ({stats})")
        ax_m.set_ylabel(label)
        ax_m.set_ylim(bottom=min(0.0, float(np.min(value))), top=1.15 * float(np.max(value)))
        deg = _degrees(_series(df, direction))
        ax_d.plot(t, deg, color=colour, lw=1.6, label=f"{name} toward (mean {np.mean(deg):.0f}°)")
        middle, half = 0.5 * (np.max(deg) + np.min(deg)), 0.5 * np.ptp(deg)
        half = max(1.1 * half, 0.5 * _MIN_DIRECTION_SPAN)
        ax_d.set_ylim(middle - half, middle + half)
        ax_d.yaxis.set_major_locator(MultipleLocator(_direction_step(2.0 * half)))
        ax_d.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}°"))
        ax_d.set_ylabel(direction_label)
        for ax in (ax_m, ax_d):
            ax.grid(True, alpha=0.4)
            ax.legend(loc="lower right", fontsize="small", framealpha=0.9)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
        ax.set_xlim(t[0], t[-1])
    axes[0, 0].set_title("magnitude")
    axes[0, 1].set_title("direction toward, in {I} (from x_I toward y_I)")
    default = "Fig. 4: environmental disturbances" + (f" ({run_label} run)" if run_label else "")
    fig.suptitle(title if title is not None else default, fontsize="large")
    if note:
        fig.supxlabel(note, fontsize="small", style="italic")
    return _save(fig, path, dpi)


def _direction_step(span: float) -> float:
    """A tick step [deg] giving at most 7 ticks over ``span``."""
    return next((s for s in (5.0, 10.0, 15.0, 30.0, 45.0, 90.0) if span / s <= 6.0), 90.0)


def _require_each(
    frames: Sequence[pd.DataFrame], labels: Sequence[str], columns: Sequence[str], what: str
) -> None:
    for df, label in zip(frames, labels, strict=True):
        require_columns(df, columns, f"{what} ({label} run)")


def _caption(
    df: pd.DataFrame, label: str, target: tuple[float, float, float], radius: float
) -> str:
    """A panel's column title: the run's label, then its ∫ΣJ², entry time and verdict.

    From :func:`~orchestrator.study.metrics.compute_metrics` (the same figures as Table I), when the
    run recorded what they need; else the label alone.
    """
    try:
        m = compute_metrics(df, target=target, radius=radius)
    except ValueError:  # MissingColumnsError included: a run without its pose, or empty
        return label
    energy = m.energy_thrust_squared_kN2s
    entry = "no permanent entry" if m.entry_time is None else f"t_in = {m.entry_time:.1f} s"
    facts = [] if energy is None else [f"∫ΣJ² dt = {energy:.3g} kN²·s"]
    facts += [entry, f"{m.crossings} crossing{'' if m.crossings == 1 else 's'} of the circle"]
    verdict = "weak positioning: " + ("; ".join(m.weak_reasons) if m.weak_positioning else "no")
    lines = [label, " · ".join(facts), verdict]
    return "\n".join(lines)


def _figure_legend(fig: Figure, handles: Mapping[str, Artist]) -> None:
    fig.legend(
        list(handles.values()),
        list(handles),
        loc="outside lower center",
        ncol=min(len(handles), 7),
        fontsize="small",
        frameon=False,
    )


def plot_thrusts_side_by_side(
    without_tul: pd.DataFrame,
    with_tul: pd.DataFrame,
    path: Path | str,
    *,
    thrust_max: float = 20_000.0,
    labels: tuple[str, str] = _SIDES,
    target: tuple[float, float, float] = (0.0, 0.0, 0.0),
    radius: float = 5.0,
    show_command: bool = True,
    title: str = "Jet thrusts: without TUL (left), with TUL (right)",
    dpi: int = DPI,
) -> Path:
    """Fig. 5/6: each jet's thrust [kN], one row per jet, without TUL left and with TUL right.

    Both columns share the time and the thrust axis (−5 % … 112 % of J_max); each panel is a
    run's :func:`~orchestrator.study.plots.plot_thrusts` axes: J_max dotted, the TUL limit
    (``allocator.tul.limit``) thin black where it is below J_max, the command thin and light. The
    column titles carry the run's ∫ΣJ² and entry time (``target``, ``radius``) when recorded.
    Needs ``time`` and the three ``plant.jet_thrust.<i>`` in both runs.
    """
    frames = (without_tul, with_tul)
    columns = (TIME_COLUMN, *(thrust_column(j) for j in JETS))
    _require_each(frames, labels, columns, "plot_thrusts_side_by_side")
    fig = _figure(13.0, 2.4 * len(JETS) + 1.8)
    axes = fig.subplots(len(JETS), 2, sharex=True, sharey=True, squeeze=False)
    legend: dict[str, Artist] = {}
    for col, (df, label) in enumerate(zip(frames, labels, strict=True)):
        for row, jet in enumerate(JETS):
            _draw_thrust(axes[row, col], df, jet, thrust_max, show_command, legend)
        axes[0, col].set_title(_caption(df, label, target, radius), fontsize="medium")
    for row, jet in enumerate(JETS):
        axes[row, 0].set_ylabel(f"jet {jet}: J_{jet} [kN]")
    t_end = max(float(_series(df, TIME_COLUMN)[-1]) for df in frames)
    t_start = min(float(_series(df, TIME_COLUMN)[0]) for df in frames)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
        ax.set_xlim(t_start, t_end)
    _figure_legend(fig, legend)
    fig.suptitle(title, fontsize="large")
    return _save(fig, path, dpi)


def _track_limits(
    frames: Sequence[pd.DataFrame],
    target: tuple[float, float, float],
    radius: float,
    show_measured: bool,
) -> tuple[tuple[float, float], tuple[float, float]]:
    """Equal-scale x and y limits holding every track (and measurement) and the circle."""
    xs = [np.array([target[0] - radius, target[0] + radius])]
    ys = [np.array([target[1] - radius, target[1] + radius])]
    for df in frames:
        for prefix in ("plant.pose", "plant.pose_meas") if show_measured else ("plant.pose",):
            if {f"{prefix}.x", f"{prefix}.y"} <= set(df.columns):
                xs.append(_series(df, f"{prefix}.x"))
                ys.append(_series(df, f"{prefix}.y"))
    x, y = np.concatenate(xs), np.concatenate(ys)
    x = x[np.isfinite(x)]
    y = y[np.isfinite(y)]
    half = 0.5 * max(float(np.ptp(x)), float(np.ptp(y))) * 1.08
    cx, cy = 0.5 * (x.min() + x.max()), 0.5 * (y.min() + y.max())
    return (cx - half, cx + half), (cy - half, cy + half)


def _mark_entry(
    ax: Axes, df: pd.DataFrame, target: tuple[float, float, float], radius: float
) -> None:
    """Mark where the track enters the circle for good (at t_in), if it does."""
    x, y = _series(df, "plant.pose.x"), _series(df, "plant.pose.y")
    k = entry_index(np.hypot(x - target[0], y - target[1]) <= radius)
    if k is not None and k > 0:
        ax.plot(x[k], y[k], "D", ms=8, color="gold", mec="k", label="entry for good (t_in)",
                zorder=6)  # fmt: skip


def plot_tracks_side_by_side(
    without_tul: pd.DataFrame,
    with_tul: pd.DataFrame,
    path: Path | str,
    *,
    target: tuple[float, float, float] = (0.0, 0.0, 0.0),
    radius: float = 5.0,
    labels: tuple[str, str] = _SIDES,
    show_measured: bool = True,
    title: str = "2-D positioning: without TUL (left), with TUL (right)",
    dpi: int = DPI,
) -> Path:
    """Fig. 7/8: the two runs' x–y tracks (true position), without TUL left, with TUL right.

    Each panel is a run's :func:`~orchestrator.study.plots.plot_track` axes (target circle, start,
    end, time labels, measured positions when recorded and ``show_measured``); both have the
    same limits and equal scales. Needs ``plant.pose.x`` and ``plant.pose.y`` in both runs.
    """
    frames = (without_tul, with_tul)
    _require_each(frames, labels, TRACK_COLUMNS, "plot_tracks_side_by_side")
    fig = Figure(figsize=(13.0, 7.8), layout="compressed")  # "compressed": for equal-aspect axes
    axes = fig.subplots(1, 2)
    xlim, ylim = _track_limits(frames, target, radius, show_measured)
    handles: dict[str, Artist] = {}
    for ax, df, label in zip(axes, frames, labels, strict=True):
        _draw_track(ax, df, target, radius, show_measured)
        _mark_entry(ax, df, target, radius)
        ax.set_xlim(*xlim)
        ax.set_ylim(*ylim)
        ax.set_aspect("equal", adjustable="box")
        ax.set_title(_caption(df, label, target, radius), fontsize="medium")
        for handle, text in zip(*ax.get_legend_handles_labels(), strict=True):
            handles.setdefault(text, handle)
    _figure_legend(fig, handles)
    legend = fig.legends[-1]
    _readable_dots(legend)
    fig.suptitle(title, fontsize="large")
    return _save(fig, path, dpi)


def same_sea(frames: Sequence[pd.DataFrame]) -> bool:
    """Whether the runs' recorded sea (:data:`SEA_COLUMNS`) is identical, sample by sample."""
    first = frames[0]
    for df in frames[1:]:
        if len(df) != len(first):
            return False
        for column in SEA_COLUMNS:
            if column not in df.columns or column not in first.columns:
                return False
            if not np.array_equal(_series(df, column), _series(first, column), equal_nan=True):
                return False
    return True


def columns_read() -> tuple[str, ...]:
    """Every column :func:`write_paper_figures` may read."""
    return (
        TIME_COLUMN,
        *TRACK_COLUMNS,
        "plant.pose_meas.x",
        "plant.pose_meas.y",
        *(f"plant.{name}.{j}" for name in ("jet_thrust", "jet_ok") for j in JETS),
        *(f"allocator.jet_thrust_cmd.{j}" for j in JETS),
        TUL_LIMIT_COLUMN,
        _ENERGY,
        *SEA_COLUMNS,
    )


def write_paper_figures(
    runs: Mapping[str, pd.DataFrame],
    out_dir: Path | str,
    cases: Sequence[tuple[str, str, str]],
    *,
    target: tuple[float, float, float] = (0.0, 0.0, 0.0),
    radius: float = 5.0,
    thrust_max: float = 20_000.0,
    seed: int | None = None,
    dpi: int = DPI,
) -> list[Path]:
    """Write the paper's Fig. 4–8 into ``out_dir``; returns the files written, in that order.

    ``runs`` maps a scenario name to its recorded signals; ``cases`` are Table I's cases,
    ``(case, scenario without TUL, scenario with TUL)``, in the paper's order (A, B). Files:
    ``fig4_disturbances.png`` (the sea of the first case's run without TUL; the note says
    whether it is the same in every run), then per case ``fig<5+i>_thrusts_case_<c>.png`` and,
    after them, ``fig<5+n+i>_track_case_<c>.png``. A figure whose columns were not recorded
    is skipped with a logged warning.
    """
    first = cases[0][1]
    with_sea = [df for df in runs.values() if set(SEA_COLUMNS) <= set(df.columns)]
    seeded = f"seed {seed}: " if seed is not None else ""
    if len(with_sea) > 1 and same_sea(with_sea):
        note = f"{seeded}the same sea, sample for sample, in all {len(with_sea)} runs of compare"
    else:
        note = f"{seeded}the sea of the {first} run (not the same in every run)"
    jobs: list[tuple[str, Callable[..., Path], tuple[pd.DataFrame, ...], dict[str, Any]]] = [
        ("fig4_disturbances.png", plot_disturbances, (runs[first],),
         {"note": note, "run_label": first}),
    ]  # fmt: skip
    n, sides = len(cases), "without TUL (left), with TUL (right)"
    for i, (case, plain, tul) in enumerate(cases):
        pair = (runs[plain], runs[tul])
        labels = (f"without TUL ({plain})", f"with TUL ({tul})")
        common = {"labels": labels, "target": target, "radius": radius}
        thrusts = f"Fig. {5 + i}: case {case}, jet thrusts: {sides}"
        tracks = f"Fig. {5 + n + i}: case {case}, 2-D positioning: {sides}"
        jobs += [
            (f"fig{5 + i}_thrusts_case_{case.lower()}.png", plot_thrusts_side_by_side, pair,
             {**common, "thrust_max": thrust_max, "title": thrusts}),
            (f"fig{5 + n + i}_track_case_{case.lower()}.png", plot_tracks_side_by_side, pair,
             {**common, "title": tracks}),
        ]  # fmt: skip
    jobs.sort(key=lambda job: int(job[0][3 : job[0].index("_")]))  # by figure number
    out = Path(out_dir)
    written: list[Path] = []
    for name, draw, frames, options in jobs:
        try:
            written.append(draw(*frames, out / name, **options, dpi=dpi))
        except MissingColumnsError as exc:
            logger.warning("skipping %s: %s", name, exc)
    return written
