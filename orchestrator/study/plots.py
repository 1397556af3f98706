"""Figures of a recorded run, as PNG files (the paper's Fig. 4–8).

One function per figure, each ``(df, path, **options) -> Path``; :func:`plot_all` writes the
four into a folder. The paper's side-by-side layouts of several runs (Fig. 4–8 as the paper
prints them, ``compare``) are :mod:`orchestrator.study.figures`, built from this module's axes-level
pieces (``_draw_track``, ``_draw_thrust``). ``df`` is a recorded run (``time`` plus
``<instance>.<variable>`` columns, see :mod:`orchestrator.study.metrics`). Each function names the
columns it needs in a :class:`~orchestrator.study.metrics.MissingColumnsError` (a ValueError) and
draws its optional ones only when recorded.

Headless and free of global state: figures are :class:`matplotlib.figure.Figure` objects
rendered by the Agg canvas, never registered with ``pyplot`` (nothing to close, nothing
leaked, no backend switch, safe in threads and under a GUI session).

Axis convention of the track: the plain mathematical one, x of {I} horizontal and y of {I}
vertical, labelled "x [m]" and "y [m]" (with equal scales). The paper's {I} has z down, so with
x north and y east this view is a map seen from below (mirrored); headings ψ turn x toward y,
i.e. counter-clockwise in this view.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.collections import PathCollection
from matplotlib.figure import Figure
from matplotlib.legend import Legend
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch
from numpy.typing import NDArray

from .metrics import (
    HEADING_TOLERANCE_DEG,
    JETS,
    TIME_COLUMN,
    TUL_LIMIT_COLUMN,
    MissingColumnsError,
    entry_index,
    require_columns,
    thrust_column,
    wrap_angle,
)

__all__ = [
    "DPI",
    "columns_read",
    "plot_all",
    "plot_environment",
    "plot_heading",
    "plot_thrusts",
    "plot_track",
]

logger = logging.getLogger(__name__)

DPI = 120
_JET_COLOURS = {"A": "tab:blue", "B": "tab:orange", "C": "tab:green"}
_ENV_FORCES = (("Fx", "tab:blue", "Fx (along x_b)"), ("Fy", "tab:orange", "Fy (along y_b)"))
TRACK_COLUMNS = ("plant.pose.x", "plant.pose.y")


def _series(df: pd.DataFrame, name: str) -> NDArray[np.float64]:
    return np.asarray(df[name].to_numpy(dtype=np.float64))


def _figure(width: float, height: float) -> Figure:
    return Figure(figsize=(width, height), layout="constrained")


def _save(fig: Figure, path: Path | str, dpi: int) -> Path:
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi, format="png")
    return out


def _title(fig: Figure, default: str, title: str | None, run_label: str | None) -> None:
    text = title if title is not None else default
    if title is None and run_label:
        text = f"{run_label}: {default}"
    fig.suptitle(text, fontsize="large")


def _shade(
    ax: Axes,
    t: NDArray[np.float64],
    flag: NDArray[np.float64],
    label: str = "",
    colour: str = "tab:red",
) -> bool:
    """Shade the spans where ``flag`` is false (0), the first labelled; True if any."""
    off = flag < 0.5
    if not np.any(off):
        return False
    edges = np.diff(np.concatenate([[0], off.astype(np.int8), [0]]))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    for i, (a, b) in enumerate(zip(starts, stops, strict=True)):
        ax.axvspan(
            t[a], t[b], color=colour, alpha=0.15, lw=0, label=label if i == 0 and label else None
        )
    return True


def _time_marks(
    t: NDArray[np.float64], x: NDArray[np.float64], y: NDArray[np.float64]
) -> list[int]:
    """Indices of round instants to label along the track, legibly apart.

    Tries round steps (…, 100, 50, 20, 10, 5 s, …) from about a third of the run down and keeps
    the first that gives at least 4 labels at least 8 % of the track's extent from the start,
    the end and each other (a long station keeping would otherwise pile them up on the target).
    """
    span = float(t[-1] - t[0])
    if span <= 0.0:
        return []
    top = 10.0 ** math.ceil(math.log10(span / 3.0))
    steps = [top * f / 10.0**e for e in range(4) for f in (1.0, 0.5, 0.2)]
    best: list[int] = []
    for step in steps:
        if step > span / 2.0:
            continue
        times = np.arange(math.floor(t[0] / step + 1.0) * step, t[-1], step)
        marks = _spaced(np.searchsorted(t, times).clip(0, t.size - 1), x, y)
        if len(marks) > len(best):
            best = marks
        if len(marks) >= 4:
            break
    return best


def _spaced(marks: NDArray[np.intp], x: NDArray[np.float64], y: NDArray[np.float64]) -> list[int]:
    """The marks at least 8 % of the track's extent from the start, the end and each other."""
    extent = max(float(np.ptp(x)), float(np.ptp(y)), 1e-9)
    kept: list[int] = []
    for k in (int(m) for m in marks):
        others = [0, x.size - 1, *kept]
        if all(math.hypot(x[k] - x[o], y[k] - y[o]) >= 0.08 * extent for o in others):
            kept.append(k)
    return kept


def plot_track(
    df: pd.DataFrame,
    path: Path | str,
    *,
    target: tuple[float, float, float] = (0.0, 0.0, 0.0),
    radius: float = 5.0,
    show_measured: bool = True,
    title: str | None = None,
    run_label: str | None = None,
    dpi: int = DPI,
    outline: Sequence[tuple[float, float]] | None = None,
) -> Path:
    """The track of the true position, the target circle, start and target (Fig. 7/8).

    Needs ``plant.pose.x``, ``plant.pose.y``; draws ``plant.pose_meas.x/y`` (lighter dots) when
    recorded and ``show_measured``, time labels along the track when ``time`` is there, the
    platform's ``outline`` at its heading at those marks, and the sea's directions as arrows.
    North up (x of {I} vertical), east to the right (y horizontal), equal scales.
    """
    require_columns(df, TRACK_COLUMNS, "plot_track")
    fig = _figure(7.0, 7.0)
    ax = fig.add_subplot()
    _draw_track(ax, df, target, radius, show_measured, outline)
    ax.set_aspect("equal", adjustable="datalim")
    _readable_dots(ax.legend(loc="best", fontsize="small", framealpha=0.9))
    _title(fig, "Track of the platform (true position, {I} frame)", title, run_label)
    return _save(fig, path, dpi)


def _readable_dots(legend: Legend) -> None:
    """The measured dots' legend entry drawn larger and opaque, so it can be read."""
    for handle in legend.legend_handles:
        if isinstance(handle, PathCollection):
            handle.set_sizes([20.0])
            handle.set_alpha(0.8)


_SEA_ARROWS = (
    ("plant.sea.wind_direction", "wind", "tab:purple"),
    ("plant.sea.current_direction", "current", "tab:cyan"),
    ("plant.sea.wave_direction", "waves", "tab:brown"),
)


def _draw_track(
    ax: Axes,
    df: pd.DataFrame,
    target: tuple[float, float, float],
    radius: float,
    show_measured: bool,
    outline: Sequence[tuple[float, float]] | None = None,
) -> None:
    """Draw a run's track on ``ax`` (:func:`plot_track`'s content, without aspect or legend).

    North up, east to the right: x of {I} (north) is vertical, y (east) horizontal. With
    ``outline`` (the platform's corners in {B} [m]) the platform is drawn at its heading at the
    track's time marks; with the sea's directions recorded, an arrow for each load shows where
    it goes (its mean direction over the run)."""
    north, east = _series(df, "plant.pose.x"), _series(df, "plant.pose.y")
    x_R, y_R = float(target[0]), float(target[1])
    if show_measured and {"plant.pose_meas.x", "plant.pose_meas.y"} <= set(df.columns):
        ax.scatter(
            _series(df, "plant.pose_meas.y"),
            _series(df, "plant.pose_meas.x"),
            s=3,
            color="0.6",
            alpha=0.35,
            lw=0,
            label="measured position",
            zorder=1,
        )
    ax.add_patch(Circle((y_R, x_R), radius, facecolor="tab:green", alpha=0.08, zorder=0))
    ax.add_patch(
        Circle(
            (y_R, x_R),
            radius,
            fill=False,
            ls="--",
            lw=1.5,
            color="tab:green",
            label=f"target circle, r = {radius:g} m",
            zorder=2,
        )
    )
    ax.plot(east, north, color="tab:blue", lw=1.8, label="true position", zorder=3)
    if TIME_COLUMN in df.columns and len(df) > 1:
        t = _series(df, TIME_COLUMN)
        marks = _time_marks(t, north, east)
        ax.plot(east[marks], north[marks], "o", ms=3.5, color="tab:blue", zorder=4)
        for k in marks:
            ax.annotate(
                f"{t[k]:g} s",
                (east[k], north[k]),
                xytext=(5, -10),
                textcoords="offset points",
                fontsize="small",
                color="tab:blue",
            )
        if outline is not None and "plant.pose.psi" in df.columns:
            between = list(marks[1 : -1 : max(1, len(marks) // 3)])[:2]  # to scale: a few only
            _draw_outlines(ax, df, [0, *between, len(df) - 1], outline)
    ax.plot(east[0], north[0], "o", ms=9, color="tab:orange", mec="k", label="start", zorder=5)
    end = f"end (t = {_series(df, TIME_COLUMN)[-1]:g} s)" if TIME_COLUMN in df.columns else "end"
    ax.plot(east[-1], north[-1], "s", ms=8, color="tab:red", mec="k", label=end, zorder=5)
    ax.plot(y_R, x_R, "P", ms=11, color="tab:green", mec="k", label="target centre", zorder=5)
    _draw_sea_arrows(ax, df)
    ax.set_xlabel("E: y of {I} [m]")
    ax.set_ylabel("N: x of {I} [m]")
    ax.grid(True, alpha=0.4)


def _draw_outlines(
    ax: Axes, df: pd.DataFrame, rows: Sequence[int], outline: Sequence[tuple[float, float]]
) -> None:
    """The platform's outline at its pose at ``rows``, its bow (the first corner) marked."""
    corners = np.asarray(outline, dtype=np.float64)
    north, east = _series(df, "plant.pose.x"), _series(df, "plant.pose.y")
    psi = _series(df, "plant.pose.psi")
    for n, k in enumerate(dict.fromkeys(rows)):
        c, s = math.cos(psi[k]), math.sin(psi[k])
        xs = north[k] + c * corners[:, 0] - s * corners[:, 1]
        ys = east[k] + s * corners[:, 0] + c * corners[:, 1]
        label = "platform to scale, bow ▲" if n == 0 else None
        ax.fill(ys, xs, facecolor="none", edgecolor="0.45", lw=0.8, alpha=0.7, zorder=2,
                label=label)  # fmt: skip
        ax.plot(ys[0], xs[0], "^", ms=5, color="0.45", zorder=2)


def _draw_sea_arrows(ax: Axes, df: pd.DataFrame) -> None:
    """An arrow per recorded load, pointing where it pushes (its direction toward, in {I}),
    labelled with where it comes from, in the axes' upper left corner."""
    drawn = 0
    for column, name, colour in _SEA_ARROWS:
        if column not in df.columns:
            continue
        angle = _series(df, column)
        mean = math.atan2(float(np.mean(np.sin(angle))), float(np.mean(np.cos(angle))))
        dx, dy = 0.06 * math.sin(mean), 0.06 * math.cos(mean)  # east, north on the screen
        x0, y0 = 0.08 + 0.13 * drawn, 0.9
        ax.annotate(
            "", xy=(x0 + dx, y0 + dy), xytext=(x0 - dx, y0 - dy), xycoords="axes fraction",
            arrowprops={"arrowstyle": "-|>", "color": colour, "lw": 1.8},
        )  # fmt: skip
        ax.text(x0, y0 - 0.09, f"{name} from\n{math.degrees(mean + math.pi) % 360:.0f}°",
                transform=ax.transAxes, ha="center", va="top", fontsize="x-small",
                color=colour)  # fmt: skip
        drawn += 1


def plot_thrusts(
    df: pd.DataFrame,
    path: Path | str,
    *,
    thrust_max: float = 20_000.0,
    show_command: bool = True,
    title: str | None = None,
    run_label: str | None = None,
    dpi: int = DPI,
) -> Path:
    """Each jet's thrust [kN] over time, with the TUL limit and J_max (Fig. 5/6).

    Needs ``time`` and at least one ``plant.jet_thrust.<i>``; draws ``allocator.tul.limit``
    (thin black, where below J_max), ``allocator.jet_thrust_cmd.<i>`` (thin, light) and the
    spans where ``plant.jet_ok.<i>`` is false (shaded) when recorded. One axes per recorded jet.
    """
    thrusts = [thrust_column(j) for j in JETS]
    require_columns(df, (TIME_COLUMN,), "plot_thrusts")
    jets = [j for j in JETS if thrust_column(j) in df.columns]
    if not jets:
        raise MissingColumnsError(thrusts, "plot_thrusts (at least one of them)")
    t = _series(df, TIME_COLUMN)
    fig = _figure(9.0, 2.3 * len(jets) + 1.4)
    axes = fig.subplots(len(jets), 1, sharex=True, squeeze=False)[:, 0]
    legend: dict[str, Artist] = {}
    for ax, jet in zip(axes, jets, strict=True):
        _draw_thrust(ax, df, jet, thrust_max, show_command, legend)
        ax.set_ylabel(f"J_{jet} [kN]")
    axes[0].legend(
        list(legend.values()),
        list(legend),
        loc="lower center",
        bbox_to_anchor=(0.5, 1.0),
        ncol=len(legend),
        fontsize="small",
        frameon=False,
    )
    axes[-1].set_xlabel("time [s]")
    axes[-1].set_xlim(t[0], t[-1])
    _title(fig, "Jet thrusts", title, run_label)
    return _save(fig, path, dpi)


def _draw_thrust(
    ax: Axes,
    df: pd.DataFrame,
    jet: str,
    thrust_max: float,
    show_command: bool,
    legend: dict[str, Artist],
) -> None:
    """Draw jet ``jet``'s thrust [kN] on ``ax`` (:func:`plot_thrusts`' axes, without labels).

    The TUL limit is drawn only where it is below J_max (with TUL off it *is* J_max, and its
    dashes would hide the J_max line); ``legend`` collects the entries drawn, by label.
    """
    t = _series(df, TIME_COLUMN)
    colour = _JET_COLOURS[jet]
    cmd = f"allocator.jet_thrust_cmd.{jet}"
    if show_command and cmd in df.columns:
        ax.plot(t, _series(df, cmd) / 1e3, color=colour, lw=0.7, alpha=0.35)
        legend["command (thin, light)"] = Line2D([], [], color="0.5", lw=0.8, alpha=0.5)
    ax.plot(t, _series(df, thrust_column(jet)) / 1e3, color=colour, lw=1.6)
    legend["actual thrust (jet's colour)"] = Line2D([], [], color="0.2", lw=1.6)
    if TUL_LIMIT_COLUMN in df.columns:
        limit = _series(df, TUL_LIMIT_COLUMN)
        if np.any(limit < thrust_max * (1.0 - 1e-9)):
            (line,) = ax.plot(t, limit / 1e3, color="k", lw=0.8, alpha=0.7)
            legend["TUL limit p·J_max (p from the measured distance)"] = line
    legend[f"J_max = {thrust_max / 1e3:g} kN"] = ax.axhline(
        thrust_max / 1e3, ls=":", color="tab:red", lw=1.5
    )
    ok = f"plant.jet_ok.{jet}"
    if ok in df.columns and _shade(ax, t, _series(df, ok)):
        legend["jet failed"] = Patch(color="tab:red", alpha=0.15, lw=0)
    ax.set_ylim(-0.05 * thrust_max / 1e3, 1.12 * thrust_max / 1e3)
    ax.grid(True, alpha=0.4)


def plot_heading(
    df: pd.DataFrame,
    path: Path | str,
    *,
    target: tuple[float, float, float] = (0.0, 0.0, 0.0),
    radius: float = 5.0,
    title: str | None = None,
    run_label: str | None = None,
    dpi: int = DPI,
) -> Path:
    """Heading ψ [deg] with the ±10° band around ψ_R, and the distance to the target with r.

    Needs ``time``, ``plant.pose.x``, ``plant.pose.y``, ``plant.pose.psi``; shades the spans
    where ``plant.gnss_ok`` is false when recorded. ψ is drawn as ψ_R + wrap(ψ − ψ_R), so it is
    continuous around the reference even across ±180°. The entry time t_in (as in
    :mod:`orchestrator.study.metrics`) is marked on both axes.
    """
    require_columns(
        df, (TIME_COLUMN, "plant.pose.x", "plant.pose.y", "plant.pose.psi"), "plot_heading"
    )
    t = _series(df, TIME_COLUMN)
    x_R, y_R, psi_R = (float(v) for v in target)
    psi_R_deg = math.degrees(psi_R)
    psi_deg = psi_R_deg + np.degrees(wrap_angle(_series(df, "plant.pose.psi") - psi_R))
    distance = np.hypot(_series(df, "plant.pose.x") - x_R, _series(df, "plant.pose.y") - y_R)
    k_in = entry_index(distance <= radius)

    fig = _figure(9.0, 6.5)
    ax_psi, ax_d = fig.subplots(2, 1, sharex=True)
    tol = HEADING_TOLERANCE_DEG
    ax_psi.axhspan(
        psi_R_deg - tol, psi_R_deg + tol, color="tab:green", alpha=0.12, label=f"ψ_R ± {tol:g}°"
    )
    ax_psi.axhline(psi_R_deg, color="tab:green", lw=1.0, ls="--", label=f"ψ_R = {psi_R_deg:g}°")
    ax_psi.plot(t, psi_deg, color="tab:blue", lw=1.5, label="heading ψ (true)")
    ax_psi.set_ylabel("heading ψ [deg]")
    ax_d.axhline(radius, color="tab:green", lw=1.2, ls="--", label=f"r = {radius:g} m")
    ax_d.plot(t, distance, color="tab:purple", lw=1.5, label="distance to target centre")
    ax_d.set_ylabel("distance [m]")
    ax_d.set_ylim(bottom=0.0)
    if "plant.gnss_ok" in df.columns:
        for ax in (ax_psi, ax_d):
            _shade(ax, t, _series(df, "plant.gnss_ok"), "GNSS lost", colour="tab:gray")
    if k_in is not None:
        for ax in (ax_psi, ax_d):
            ax.axvline(t[k_in], color="k", lw=1.0, ls=":", label=f"t_in = {t[k_in]:.1f} s")
    for ax in (ax_psi, ax_d):
        ax.grid(True, alpha=0.4)
        ax.legend(loc="best", fontsize="small", framealpha=0.9)
    ax_d.set_xlabel("time [s]")
    ax_d.set_xlim(t[0], t[-1])
    _title(fig, "Heading and distance to the target (true state)", title, run_label)
    return _save(fig, path, dpi)


def plot_environment(
    df: pd.DataFrame,
    path: Path | str,
    *,
    title: str | None = None,
    run_label: str | None = None,
    dpi: int = DPI,
) -> Path:
    """The environmental load (wind + wave drift) on G in {B}: Fx, Fy [kN], Nz [kN·m] (Fig. 4).

    Needs ``time`` and at least one of ``plant.tau_env.Fx/Fy/Nz``; draws those recorded.
    """
    names = ("plant.tau_env.Fx", "plant.tau_env.Fy", "plant.tau_env.Nz")
    require_columns(df, (TIME_COLUMN,), "plot_environment")
    if not any(n in df.columns for n in names):
        raise MissingColumnsError(names, "plot_environment (at least one of them)")
    t = _series(df, TIME_COLUMN)
    fig = _figure(9.0, 6.0)
    ax_f, ax_n = fig.subplots(2, 1, sharex=True)
    for axis, colour, label in _ENV_FORCES:
        name = f"plant.tau_env.{axis}"
        if name in df.columns:
            ax_f.plot(t, _series(df, name) / 1e3, color=colour, lw=1.3, label=label)
    if "plant.tau_env.Nz" in df.columns:
        ax_n.plot(
            t,
            _series(df, "plant.tau_env.Nz") / 1e3,
            color="tab:purple",
            lw=1.3,
            label="Nz (about z_b)",
        )
    ax_f.set_ylabel("force [kN]")
    ax_n.set_ylabel("moment Nz [kN·m]")
    for ax in (ax_f, ax_n):
        ax.axhline(0.0, color="k", lw=0.6)
        ax.grid(True, alpha=0.4)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="best", fontsize="small", framealpha=0.9)
    ax_n.set_xlabel("time [s]")
    ax_n.set_xlim(t[0], t[-1])
    _title(fig, "Environmental load on G in {B} (wind + wave drift)", title, run_label)
    return _save(fig, path, dpi)


def columns_read() -> tuple[str, ...]:
    """Every column :func:`plot_all` may read."""
    from . import dp_plots  # noqa: PLC0415 - it builds on this module

    jets = [f"plant.{name}.{j}" for name in ("jet_thrust", "jet_ok") for j in JETS]
    return (
        *dp_plots.columns_read(),
        TIME_COLUMN,
        "plant.pose.x",
        "plant.pose.y",
        "plant.pose.psi",
        "plant.pose_meas.x",
        "plant.pose_meas.y",
        "plant.gnss_ok",
        *jets,
        *(f"allocator.jet_thrust_cmd.{j}" for j in JETS),
        TUL_LIMIT_COLUMN,
        "plant.tau_env.Fx",
        "plant.tau_env.Fy",
        "plant.tau_env.Nz",
        *(column for column, _, _ in _SEA_ARROWS),
    )


def plot_all(
    df: pd.DataFrame,
    out_dir: Path | str,
    *,
    target: tuple[float, float, float] = (0.0, 0.0, 0.0),
    radius: float = 5.0,
    thrust_max: float = 20_000.0,
    run_label: str | None = None,
    dpi: int = DPI,
    observer: bool = False,
    outline: Sequence[tuple[float, float]] | None = None,
) -> list[Path]:
    """Write ``track.png``, ``thrusts.png``, ``jet_angles.png``, ``heading.png``,
    ``environment.png``, ``energy.png``, ``forces.png`` and, with the ``observer`` on,
    ``estimate.png`` into ``out_dir``.

    A figure whose required columns were not recorded is skipped with a logged warning; the
    list holds the files written, in that order.
    """
    from . import dp_plots  # noqa: PLC0415 - it builds on this module

    out = Path(out_dir)
    common: dict[str, Any] = {"run_label": run_label, "dpi": dpi}
    figures: Sequence[tuple[str, Callable[..., Path], dict[str, Any]]] = (
        ("track.png", plot_track, {"target": target, "radius": radius, "outline": outline}),
        ("thrusts.png", plot_thrusts, {"thrust_max": thrust_max}),
        ("jet_angles.png", dp_plots.plot_jet_angles, {}),
        ("heading.png", plot_heading, {"target": target, "radius": radius}),
        ("environment.png", plot_environment, {}),
        ("energy.png", dp_plots.plot_energy, {}),
        ("forces.png", dp_plots.plot_forces, {}),
        *((("estimate.png", dp_plots.plot_estimate, {}),) if observer else ()),
    )
    written: list[Path] = []
    for name, func, options in figures:
        try:
            written.append(func(df, out / name, **options, **common))
        except MissingColumnsError as exc:
            logger.warning("skipping %s: %s", name, exc)
    return written


def plot_sweep_curve(
    rows: pd.DataFrame,
    path: Path | str,
    *,
    key: str = "allocator.tul.a",
    label: str = "TUL parameter a [m]",
    dpi: int = DPI,
) -> Path:
    """Energy ∫ΣJ² against a swept parameter, one line per variant, weak runs marked ×."""
    fig = Figure(figsize=(8.0, 4.8))
    ax = fig.add_subplot()
    ok = rows[rows["status"] == "ok"].sort_values(key)
    for variant, group in ok.groupby("variant", sort=False):
        ax.plot(group[key], group["energy_thrust_squared_kN2s"], "o-", label=variant)
        weak = group["weak_positioning"].astype(str).str.lower().isin(("true", "1", "1.0"))
        ax.plot(
            group[key][weak],
            group["energy_thrust_squared_kN2s"][weak],
            "x",
            color="black",
            markersize=10,
        )
    ax.plot([], [], "x", color="black", label="weak positioning")
    ax.set_xscale("log")
    ax.set_xlabel(label)
    ax.set_ylabel("energy ∫ΣJ² dt [kN²·s]")
    ax.grid(True, which="both", alpha=0.4)
    ax.legend()
    fig.suptitle(f"Energy against {key} (one seed per point)")
    return _save(fig, path, dpi)
