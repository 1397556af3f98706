"""The track of a vessel in another vendor's OSP case, north up, with its reference.

OSP's marine cases (the dp-ship demo among them) give positions in NED: ``x`` north, ``y``
east. The left panel draws the track east across and north up, the reference dashed; the right
one the distance to the reference against time.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

__all__ = ["plot_osp_track"]


def plot_osp_track(
    signals: pd.DataFrame,
    track: tuple[str, str],
    path: Path | str,
    reference: tuple[str, str] | None = None,
    title: str = "",
) -> Path:
    """Write the figure to ``path``; ``track`` and ``reference`` name the north and east
    columns of ``signals`` [m]."""
    north, east = signals[track[0]].to_numpy(), signals[track[1]].to_numpy()
    panels = 2 if reference is not None else 1
    fig = Figure(figsize=(6.0 * panels, 5.2), layout="constrained")  # headless, no pyplot
    axes = fig.subplots(1, panels, squeeze=False)
    ax = axes[0][0]
    ax.plot(east, north, lw=1.4, label=f"track ({track[0]}, {track[1]})")
    ax.plot(east[:1], north[:1], "o", color="C0", label="start")
    if reference is not None:
        ref_n, ref_e = signals[reference[0]].to_numpy(), signals[reference[1]].to_numpy()
        ax.plot(ref_e, ref_n, "--", color="C1", lw=1.2, label="reference")
        gap = np.hypot(north - ref_n, east - ref_e)
        right = axes[0][1]
        right.plot(signals["time"], gap, lw=1.0)
        right.set_xlabel("time [s]")
        right.set_ylabel("distance to the reference [m]")
        right.set_title(f"max {gap.max():.2f} m, RMS {np.sqrt(np.mean(gap**2)):.2f} m")
        right.grid(alpha=0.3)
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.suptitle(title or "track, north up")
    out = Path(path)
    fig.savefig(out, dpi=110)
    return out
