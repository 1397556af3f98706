"""A top-view replay of a run as an animated GIF (``vereniki-cosim animate RUN_DIR``).

North up, east to the right, to scale: the platform at its pose, each jet an arrow along its
thrust (length ∝ thrust, J_max = ``ARROW_AT_J_MAX`` metres), the track so far, the target
circle, and an arrow for each load showing where it comes from. Drawn with matplotlib's
animation and its Pillow writer (Pillow comes with matplotlib: nothing more to install).

A jet's force in {B} is J·(sin φ, −cos φ) (φ = 0 pushes toward −y_b: the plant's convention,
``docs/model.md``), turned into {I} by the heading ψ.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.animation import FuncAnimation, PillowWriter
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon

from ..engine.scenario import UsageError
from .metrics import JETS, TIME_COLUMN
from .plots import _draw_sea_arrows

__all__ = ["ARROW_AT_J_MAX", "animate_run"]

ARROW_AT_J_MAX = 25.0
"""[m] the length of a jet's arrow at J_max."""

_NEEDED = ("time", "plant.pose.x", "plant.pose.y", "plant.pose.psi")


def _load(run_dir: Path) -> tuple[pd.DataFrame, dict[str, Any]]:
    signals, record = run_dir / "signals.csv", run_dir / "run.json"
    problems = []
    if not signals.is_file():
        problems.append((str(run_dir), "no signals.csv: not a run folder (vereniki-cosim run …)"))
    if not record.is_file():
        problems.append((str(run_dir), "no run.json: not a run folder"))
    if problems:
        raise UsageError("animate", problems)
    df = pd.read_csv(signals)
    missing = [c for c in _NEEDED if c not in df.columns]
    if missing or len(df) < 2:
        what = f"lacks {', '.join(missing)}" if missing else "holds fewer than two rows"
        raise UsageError("animate", [(str(signals), f"{what}: nothing to animate")])
    return df, json.loads(record.read_text())


def animate_run(
    run_dir: Path | str, out: Path | str | None = None, frames: int = 150, fps: int = 15
) -> Path:
    """Write the GIF of the run in ``run_dir`` (default ``run_dir/replay.gif``); return its path.

    ``frames`` samples of the run, evenly spaced in time, played at ``fps`` frames a second.
    """
    run_dir = Path(run_dir)
    if frames < 2 or fps < 1:
        raise UsageError("animate", [("--frames/--fps", "need at least 2 frames and 1 fps")])
    df, record = _load(run_dir)
    path = Path(out) if out is not None else run_dir / "replay.gif"
    rows = np.unique(np.linspace(0, len(df) - 1, frames).round().astype(int))
    t = df[TIME_COLUMN].to_numpy(float)
    north, east = df["plant.pose.x"].to_numpy(float), df["plant.pose.y"].to_numpy(float)
    psi = df["plant.pose.psi"].to_numpy(float)
    target = record.get("target") or [0.0, 0.0, 0.0]
    radius = float(record.get("radius") or 5.0)
    if not record.get("outline"):
        raise UsageError(
            "animate",
            [(str(run_dir / "run.json"), "has no platform outline (a run of an older version, "
              "or a plant without d_AG, d_DG, d_DC): run it again")],
        )  # fmt: skip
    outline = np.asarray(record["outline"], dtype=float)
    thrust_max = float(record.get("thrust_max") or 20_000.0)

    fig = Figure(figsize=(6.4, 6.4), dpi=90)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    reach = float(np.max(np.abs(outline))) + ARROW_AT_J_MAX
    ax.set_xlim(min(east.min(), target[1]) - reach, max(east.max(), target[1]) + reach)
    ax.set_ylim(min(north.min(), target[0]) - reach, max(north.max(), target[0]) + reach)
    ax.set_aspect("equal")
    ax.set_xlabel("E: y of {I} [m]")
    ax.set_ylabel("N: x of {I} [m]")
    ax.grid(True, alpha=0.3)
    ax.add_patch(Circle((target[1], target[0]), radius, fill=False, ls="--", color="tab:green",
                        lw=1.5, zorder=5))  # fmt: skip
    _draw_sea_arrows(ax, df)
    (track,) = ax.plot([], [], color="tab:blue", lw=1.6, zorder=6)
    hull = Polygon(np.zeros((3, 2)), closed=True, facecolor="0.8", edgecolor="0.3", alpha=0.6,
                   zorder=3)  # fmt: skip
    ax.add_patch(hull)
    arrows = [ax.annotate("", xy=(0, 0), xytext=(0, 0), zorder=7,
                          arrowprops={"arrowstyle": "-|>", "color": "tab:red", "lw": 1.8})
              for _ in JETS]  # fmt: skip
    clock = ax.text(0.98, 0.02, "", transform=ax.transAxes, ha="right", fontsize="small")
    fig.suptitle(f"{record.get('scenario', run_dir.name)}: replay (jets: arrows ∝ thrust)")

    def corners(k: int) -> np.ndarray:
        c, s = math.cos(psi[k]), math.sin(psi[k])
        n = north[k] + c * outline[:, 0] - s * outline[:, 1]
        e = east[k] + s * outline[:, 0] + c * outline[:, 1]
        return np.column_stack([e, n])

    def draw(k: int) -> list[Any]:
        track.set_data(east[: k + 1], north[: k + 1])
        at = corners(k)
        hull.set_xy(at)
        for i, jet in enumerate(JETS):
            thrust = float(df.get(f"plant.jet_thrust.{jet}", pd.Series(0.0, df.index)).iloc[k])
            phi = float(df.get(f"plant.jet_angle.{jet}", pd.Series(0.0, df.index)).iloc[k])
            fx, fy = math.sin(phi), -math.cos(phi)  # {B}, per unit thrust
            c, s = math.cos(psi[k]), math.sin(psi[k])
            length = ARROW_AT_J_MAX * thrust / thrust_max
            dn, de = length * (c * fx - s * fy), length * (s * fx + c * fy)
            arrows[i].xy = (at[i, 0] + de, at[i, 1] + dn)
            arrows[i].set_position((at[i, 0], at[i, 1]))
        clock.set_text(f"t = {t[k]:.1f} s")
        return [track, hull, *arrows, clock]

    animation = FuncAnimation(fig, draw, frames=rows, blit=False)
    path.parent.mkdir(parents=True, exist_ok=True)
    animation.save(path, writer=PillowWriter(fps=fps))
    return path
