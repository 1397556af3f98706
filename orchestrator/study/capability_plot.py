"""The DP capability plot: the limiting wind speed against the direction the sea comes from.

As on every DP capability plot (DNV-ST-0111, IMCA M 140): 0° on the bow at the top, clockwise
like a compass rose; the radius the limiting mean wind speed [m/s] with the Beaufort classes as
rings; one closed curve per failure case, the time-domain limit solid with its trials' points,
the static limit dashed in the same colour; the platform and its jets drawn in the centre, bow
up. Headless (a :class:`~matplotlib.figure.Figure` on the Agg canvas).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle
from matplotlib.projections.polar import PolarAxes

from .metrics import HEADING_TOLERANCE_DEG

if TYPE_CHECKING:
    from .capability import CapabilityResult

__all__ = ["plot_capability"]

_COLOURS = {"intact": "tab:blue", "A": "tab:red", "B": "tab:orange", "C": "tab:green"}


def _label(case: str) -> str:
    return "intact" if case == "intact" else f"jet {case} lost"


def _closed(degrees: list[float], values: list[float]) -> tuple[np.ndarray, np.ndarray]:
    theta = np.radians([*degrees, degrees[0]])
    return theta, np.array([*values, values[0]])


def plot_capability(result: CapabilityResult, path: Path | str) -> Path:
    """Write the polar capability plot of ``result`` to ``path`` (PNG); return the path."""
    path = Path(path)
    options, static, limits = result.options, result.static, result.limits
    fig = Figure(figsize=(8.6, 8.2), dpi=110)
    FigureCanvasAgg(fig)
    ax: PolarAxes = fig.add_axes((0.08, 0.1, 0.72, 0.76), projection="polar")  # type: ignore[assignment]
    ax.set_theta_zero_location("N")
    ax.set_theta_direction(-1)
    top = float(limits["static_wind_speed"].max()) if len(limits) else 1.0
    r_max = 1.12 * max(top, 1.0)
    for case in result.failures:
        rows = limits[limits["failure"] == case].sort_values("direction_deg")
        degrees = rows["direction_deg"].tolist()
        colour = _COLOURS.get(case, "black")
        theta, radius = _closed(degrees, rows["static_wind_speed"].tolist())
        ax.plot(theta, radius, "--", color=colour, lw=1.2, label=f"{_label(case)}, static")
        if not options.static_only:
            theta, radius = _closed(degrees, rows["wind_speed"].tolist())
            ax.plot(theta, radius, "-o", color=colour, lw=2.0, ms=3.5, label=_label(case))
    ax.set_rlim(0.0, r_max)
    ax.set_thetagrids(range(0, 360, 30), [f"{d}°" for d in range(0, 360, 30)])
    ax.set_rlabel_position(112.5)
    ax.tick_params(axis="y", labelsize=8, colors="0.35")
    ax.set_ylabel("")
    # the Beaufort classes as rings, labelled on the left
    for row in static.beaufort:
        upper = float(row["wind_upper"])
        if 0.3 * r_max < upper < r_max:  # the inner ones lie under the platform
            ring = np.linspace(0.0, 2.0 * math.pi, 181)
            ax.plot(ring, np.full_like(ring, upper), color="0.6", lw=0.6, ls=":")
            ax.text(
                math.radians(292.5), upper, f"Bf {int(row['number'])}", fontsize=7,
                color="0.4", ha="center", va="bottom",
            )  # fmt: skip
    _platform(fig, ax, static.jets, result.failures)
    what = "static only"
    if not options.static_only:
        what = (
            f"time domain: R = {options.radius:g} m, ±{HEADING_TOLERANCE_DEG:g}°, "
            f"{options.window:g} s window after {options.settle:g} s, "
            f"seed{'s' if len(options.seeds) > 1 else ''} {', '.join(map(str, options.seeds))}"
        )
    fig.suptitle(
        f"DP capability of Vereniki, {options.controller} controller\n"
        f"limiting mean wind speed [m/s] against the direction the sea comes from\n"
        f"wind, waves and current co-linear, current {static.current_speed:g} m/s; {what}",
        fontsize=10,
    )
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, frameon=False)
    note = "radius: mean wind [m/s]\ndotted rings (Bf):\nBeaufort classes'\nupper bounds"
    fig.text(0.82, 0.2, note, fontsize=8, color="0.35", va="top")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path


def _platform(
    fig: Figure, ax: object, jets: dict[str, tuple[float, float]], failures: tuple[str, ...]
) -> None:
    """The platform's outline and its jets in the centre of the polar axes, bow up."""
    box = ax.get_position()  # type: ignore[attr-defined]
    size = 0.15
    cx, cy = box.x0 + box.width / 2, box.y0 + box.height / 2
    inset = fig.add_axes((cx - size / 2, cy - size / 2, size, size))
    inset.set_axis_off()
    inset.set_aspect("equal")
    span = max(*(abs(v) for xy in jets.values() for v in xy), 1.0) * 1.35
    inset.add_patch(Circle((0.0, 0.0), 1.02 * span, color="white", zorder=0))
    # {B}: x forward (up on the plot), y to starboard (right)
    xs = [jets[j][1] for j in jets] + [jets[next(iter(jets))][1]]
    ys = [jets[j][0] for j in jets] + [jets[next(iter(jets))][0]]
    inset.fill(xs, ys, color="0.85", ec="0.3", lw=1.0)
    lost = {c for c in failures if c != "intact"}
    for name, (x, y) in jets.items():
        colour = _COLOURS.get(name, "black") if name in lost else "0.2"
        inset.plot(y, x, "o", color=colour, ms=6)
        inset.annotate(name, (y, x), xytext=(0, 5 if x > 0 else -11), textcoords="offset points",
                       ha="center", fontsize=7)  # fmt: skip
    inset.set_xlim(-span, span)
    inset.set_ylim(-span, span)
    inset.text(0.0, -1.15 * span, "bow ↑", ha="center", va="bottom", fontsize=7, color="0.3")
