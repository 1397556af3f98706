"""``report.md`` of a DP capability analysis: limits, environment, criterion and cost."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import pandas as pd

from .metrics import HEADING_TOLERANCE_DEG

if TYPE_CHECKING:
    from .capability import CapabilityResult

__all__ = ["format_limits", "write_report"]


def _case(case: str) -> str:
    return "intact" if case == "intact" else f"jet {case} lost"


def format_limits(result: CapabilityResult) -> str:
    """The table of limits: one row per direction, per case the time-domain limit [m/s] and
    Beaufort number, and the static limit."""
    limits = result.limits
    static_only = result.options.static_only
    head = ["from [deg]"]
    for case in result.failures:
        head += [f"{_case(case)}: static"] if static_only else [
            f"{_case(case)}: time domain", "static"
        ]  # fmt: skip
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for d in result.options.directions_deg:
        cells = [f"{d:g}"]
        for case in result.failures:
            row = limits[(limits["failure"] == case) & ((limits["direction_deg"] - d).abs() < 1e-6)]
            r = row.iloc[0]
            static = f"{r['static_wind_speed']:.2f} (Bf {int(r['static_beaufort'])})"
            if static_only:
                cells.append(static)
            else:
                cells += [f"**{r['wind_speed']:.2f}** (Bf {int(r['beaufort'])})", static]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def summary_lines(result: CapabilityResult) -> list[str]:
    """The headline: per case the weakest direction, and the worst single failure."""
    limits, lines = result.limits, []
    column = "static_wind_speed" if result.options.static_only else "wind_speed"
    for case in result.failures:
        rows = limits[limits["failure"] == case]
        worst = rows.loc[rows[column].idxmin()]
        lines.append(
            f"- {_case(case)}: lowest limit {worst[column]:.2f} m/s with the sea from "
            f"{worst['direction_deg']:g}° (static {rows['static_wind_speed'].min():.2f} m/s "
            f"at its lowest); highest {rows[column].max():.2f} m/s"
        )
    failures = [c for c in result.failures if c != "intact"]
    if failures:
        rows = limits[limits["failure"].isin(failures)]
        worst = rows.loc[rows[column].idxmin()]
        lines.append(
            f"- worst single failure here: jet {worst['failure']} lost, sea from "
            f"{worst['direction_deg']:g}°: {worst[column]:.2f} m/s"
        )
    jet, direction, speed = result.static.worst_failure()
    lines.append(
        f"- worst single failure of the static analysis (all jets, every direction analysed): "
        f"jet {jet} lost, sea from {direction:g}°, {speed:.2f} m/s"
    )
    return lines


def write_report(result: CapabilityResult, path: Path | str, written: str = "") -> Path:
    """Write the report; return its path."""
    path = Path(path)
    o, static, trials = result.options, result.static, result.trials
    drift = static.drift_mean
    env = [
        "| Beaufort | mean wind up to [m/s] | wave height H [m] | mean drift [kN] |",
        "|---|---|---|---|",
    ]
    env += [
        f"| {int(b['number'])} | {b['wind_upper']:g} | {b['wave_height']:g} | "
        f"{b['drift_mean'] / 1000.0:.3g} |"
        for b in static.beaufort
    ]
    failed = trials[trials["status"] != "ok"] if len(trials) else pd.DataFrame()
    wall = trials["wall_time_s"].astype(float).sum() if len(trials) else 0.0
    lines = [
        f"# DP capability of Vereniki: {o.controller} controller",
        "",
        *summary_lines(result),
        "",
        "![capability](capability.png)",
        "",
        "## Limits [m/s] (Beaufort number)",
        "",
        format_limits(result),
        "",
        "Direction: where wind, waves and current come from, relative to the bow (0° = on the "
        "bow, 90° = from starboard), the platform holding heading 0°.",
        "",
        "## Environment",
        "",
        f"One number, the mean wind speed U, sets the sea: the wind at U (Harris gusts), the mean "
        f"wave drift {drift / 1000.0:g} kN × (H(U) / 1 m)² with H the WMO probable wave height "
        f"(interpolated linearly in U between the classes' upper bounds), its fluctuation "
        f"likewise, and the current at the site value **{static.current_speed:g} m/s**; all "
        "from one direction.",
        "",
        *env,
        "",
        "## Criterion",
        "",
    ]
    if o.static_only:
        lines += [
            "Static: the largest U whose mean load (wind at U, mean drift, current drag at rest) "
            f"the available jets balance with every jet within J_max = {static.thrust_max:g} N "
            f"(an exact convex problem, bisection on U to {static.tolerance:g} m/s).",
        ]
    else:
        lines += [
            f"Time domain: per direction and case, bisection on U between 0 and the static limit "
            f"to {o.resolution:g} m/s. Each trial starts at the target at rest, with the jet "
            f"lost from t = 0, and runs {o.settle:g} s to settle, then a {o.window:g} s "
            f"assessment window. It holds when every seed ({', '.join(map(str, o.seeds))}) "
            f"stays within R = {o.radius:g} m and ±{HEADING_TOLERANCE_DEG:g}° of heading for the "
            "whole window. The time-domain limit is the highest U that held (0: none did); the "
            "lowest that failed is within the resolution above it. The static limit (dashed on "
            "the plot) bounds it: dynamics, gusts and noise only take away.",
            "",
            f"Controller: `{o.controller}` (its scenario's controller and allocator settings)"
            + (
                "; with " + ", ".join(f"`{k} = {v!r}`" for k, v in o.overrides.items())
                if o.overrides
                else ""
            )
            + ".",
        ]
    lines += [
        "",
        "## Cost",
        "",
        f"- static analysis: {static.wall_time_s:.2f} s ({o.directions} directions × 4 cases)",
    ]
    if not o.static_only:
        lines += [
            f"- trials: {len(trials)} runs of {o.duration:g} s (their wall times add up to "
            f"{wall:.0f} s); {len(failed)} failed to run"
            + (f" (see `capability.csv`: {failed['error'].iloc[0][:200]})" if len(failed) else ""),
        ]
    lines += [
        f"- this command: {result.wall_time_s:.0f} s of wall time"
        + (
            f", running {result.ran} of the {len(trials)} trials (the others were in "
            "`capability.csv` already)"
            if result.ran < len(trials)
            else ""
        ),
        "",
        "Every trial is a scenario file in `trials/` (`capability.csv` names it): rerun one alone "
        "with `vereniki-cosim run trials/<id>.toml --set plant.seed=<seed>`.",
    ]
    if written:
        lines += ["", f"Written {written}."]
    path.write_text("\n".join(lines) + "\n")
    return path
