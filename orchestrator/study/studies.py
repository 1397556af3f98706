"""The study layer's analyses: what a sweep's rows are for, registered by name.

A :class:`Study` is a small registered object: the grid key it analyses, the report printed at
the end of its sweep, and its figure. A sweep file names its study (``study = "table2"``); the
CLI asks the registry (:data:`STUDIES`) what to do with the rows, never the rows' columns.

- ``table2``: the paper's Table II, the worst mass error tolerated (:func:`table_two`);
- ``directions``: the sea-direction study, the directions done cleanly (:func:`direction_table`);
- ``tul-a``: the energy against the TUL parameter a (its figure).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

__all__ = [
    "DIRECTION_KEY",
    "STUDIES",
    "DirectionTable",
    "Study",
    "direction_table",
    "format_direction_table",
    "table_two",
]


def table_two(rows: pd.DataFrame, key: str = "controller.mass_error") -> pd.DataFrame:
    """Per variant: the success rate over seeds at each mass error, and the worst mass error
    tolerated — the most negative e such that every grid point from e up to 0 succeeds on every
    seed (the paper's "max error in mass that the controller tolerates")."""
    ok = rows[rows["status"] == "ok"].copy()
    ok["success"] = ok["success"].astype(str).str.lower().isin(("true", "1", "1.0"))
    out = []
    for variant, group in ok.groupby("variant", sort=False):
        rate = group.groupby(key)["success"].mean().sort_index()
        worst = None
        for e in sorted((e for e in rate.index if e <= 0), reverse=True):
            if rate[e] < 1.0:
                break
            worst = e
        out.append(
            {
                "variant": variant,
                "worst_tolerated": worst,
                "cases": len(group),
                "seeds": group["seed"].nunique(),
                "success_rate_by_error": rate.to_dict(),
            }
        )
    columns = ["variant", "worst_tolerated", "cases", "seeds", "success_rate_by_error"]
    return pd.DataFrame(out, columns=columns)  # no completed case: no row, the same columns


DIRECTION_KEY = "plant.sea_rotation"


def _true(values: pd.Series) -> pd.Series:
    """A flag column as read back from cases.csv (True, "True", 1, …) as booleans."""
    return values.astype(str).str.lower().isin(("true", "1", "1.0"))


def _degrees(rotation: float) -> float:
    return round(math.degrees(rotation) % 360.0, 6)


@dataclass(frozen=True)
class DirectionTable:
    """The analysis of a sweep over the sea's direction (:func:`direction_table`)."""

    key: str
    directions_deg: tuple[float, ...]
    """Every direction of the rows [deg], ascending."""
    clean: pd.DataFrame
    """Per variant: ``clean_directions`` of ``directions``, ``clean_deg`` (which), ``successes``
    of ``cases``."""
    by_direction: pd.DataFrame
    """Per variant and direction (module docstring of :func:`direction_table`)."""
    cases: int
    failed: int


def direction_table(rows: pd.DataFrame, key: str = DIRECTION_KEY) -> DirectionTable:
    """Per variant, how many of the sea's directions it does cleanly, and how it does at each.

    A direction is *clean* for a variant when every one of its cases there completed and none
    has weak positioning (the spec's "no weak positioning on any seed"; the heading is in
    ``successes``). Per variant and direction (``by_direction``): ``cases``, ``completed``,
    ``successes`` (no weak positioning and the heading within ±10°), ``weak``, ``clean``; over
    the completed cases the median entry time t_in (of those with one), the median energy
    (thrust squared), the median first entry time, and the worst seed's exits after the first
    entry and peak distance after it. Failed cases count in ``cases`` only.
    """
    if key not in rows.columns:
        raise ValueError(f"the rows have no {key} column: not a sweep over the sea's direction")
    rows = rows.copy()
    rows["direction_deg"] = pd.to_numeric(rows[key], errors="coerce").map(_degrees)
    completed = rows["status"].astype(str) == "ok"
    rows["completed"] = completed
    rows["successes"] = completed & _true(rows.get("success", pd.Series(False, rows.index)))
    rows["weak"] = completed & _true(rows.get("weak_positioning", pd.Series(False, rows.index)))
    numbers = {
        "entry_time": "entry_time_median_s",
        "energy_thrust_squared_kN2s": "energy_median_kN2s",
        "first_entry_time": "first_entry_median_s",
        "exits_after_first_entry": "exits_max",
        "peak_distance_after_first_entry_m": "peak_after_first_entry_max_m",
    }
    for column in numbers:
        values = rows[column] if column in rows.columns else pd.Series(math.nan, rows.index)
        rows[column] = pd.to_numeric(values, errors="coerce").where(completed)
    directions = tuple(sorted(rows["direction_deg"].dropna().unique()))
    detail = []
    for (variant, direction), group in rows.groupby(["variant", "direction_deg"], sort=False):
        detail.append(
            {
                "variant": variant,
                "direction_deg": direction,
                "cases": len(group),
                "completed": int(group["completed"].sum()),
                "successes": int(group["successes"].sum()),
                "weak": int(group["weak"].sum()),
                "clean": bool(group["completed"].all() and not group["weak"].any()),
                "entry_time_median_s": group["entry_time"].median(),
                "energy_median_kN2s": group["energy_thrust_squared_kN2s"].median(),
                "first_entry_median_s": group["first_entry_time"].median(),
                "exits_max": group["exits_after_first_entry"].max(),
                "peak_after_first_entry_max_m": group["peak_distance_after_first_entry_m"].max(),
            }
        )
    counts = ["cases", "completed", "successes", "weak", "clean"]
    by_direction = pd.DataFrame(
        detail, columns=["variant", "direction_deg", *counts, *numbers.values()]
    )
    if len(by_direction):
        order = {v: i for i, v in enumerate(dict.fromkeys(rows["variant"]))}
        by_direction = by_direction.sort_values(
            ["variant", "direction_deg"], key=lambda c: c.map(order) if c.name == "variant" else c
        ).reset_index(drop=True)
    summary = []
    for variant, group in by_direction.groupby("variant", sort=False):
        clean = group.loc[group["clean"], "direction_deg"]
        summary.append(
            {
                "variant": variant,
                "clean_directions": len(clean),
                "directions": len(directions),
                "clean_deg": ", ".join(f"{d:g}" for d in clean) or "none",
                "successes": int(group["successes"].sum()),
                "cases": int(group["cases"].sum()),
            }
        )
    clean_table = pd.DataFrame(
        summary,
        columns=["variant", "clean_directions", "directions", "clean_deg", "successes", "cases"],
    )
    return DirectionTable(
        key=key,
        directions_deg=directions,
        clean=clean_table,
        by_direction=by_direction,
        cases=len(rows),
        failed=int((~completed).sum()),
    )


def format_direction_table(table: DirectionTable) -> str:
    """:func:`direction_table` as text: the clean directions per variant, then the detail."""
    if table.cases == table.failed:
        return (
            f"direction table: none of the {table.cases} case(s) completed "
            f"({table.failed} failed): nothing to tabulate"
        )
    directions = ", ".join(f"{d:g}°" for d in table.directions_deg)
    summary, detail = table.clean, table.by_direction
    lines = [
        f"Sea directions ({table.key} = {directions}): a direction is clean when every seed "
        "completed without weak positioning"
        + (f"; {table.failed} case(s) failed" if table.failed else ""),
        "",
        pd.DataFrame(
            {
                "variant": summary["variant"],
                "clean": _ratio(summary["clean_directions"], summary["directions"]),
                "clean directions [deg]": summary["clean_deg"],
                "success": _ratio(summary["successes"], summary["cases"]),
            }
        ).to_string(index=False),
        "",
    ]
    shown = pd.DataFrame(
        {
            "variant": detail["variant"],
            "sea [deg]": detail["direction_deg"].map("{:g}".format),
            "success": _ratio(detail["successes"], detail["cases"]),
            "weak": detail["weak"],
            "t_in med [s]": detail["entry_time_median_s"].map(_fmt(".1f")),
            "energy med [kN²·s]": detail["energy_median_kN2s"].map(_fmt(".4g")),
            "1st entry med [s]": detail["first_entry_median_s"].map(_fmt(".1f")),
            "exits max": detail["exits_max"].map(_fmt(".0f")),
            "peak max [m]": detail["peak_after_first_entry_max_m"].map(_fmt(".1f")),
        }
    )
    lines.append(shown.to_string(index=False))
    return "\n".join(lines)


def _ratio(part: pd.Series, whole: pd.Series) -> pd.Series:
    return part.astype(str) + "/" + whole.astype(str)


def _fmt(spec: str) -> Callable[[float], str]:
    return lambda value: "—" if pd.isna(value) else format(value, spec)


@dataclass(frozen=True)
class Study:
    """A registered analysis of a sweep's rows: the grid key it reads, the report printed at the
    end of its sweep (None: none), and its figure, written into the sweep's folder."""

    name: str
    key: str
    report: Callable[[pd.DataFrame], str] | None = None
    figure: Callable[[pd.DataFrame, Path], Path] | None = None


def _table_two_report(rows: pd.DataFrame) -> str:
    return str(table_two(rows).drop(columns="success_rate_by_error").to_string(index=False))


def _tul_figure(rows: pd.DataFrame, out: Path) -> Path:
    from .plots import plot_sweep_curve  # noqa: PLC0415 - matplotlib only when plotting

    return plot_sweep_curve(rows, out / "tul-a.png")


STUDIES: dict[str, Study] = {
    "table2": Study("table2", "controller.mass_error", report=_table_two_report),
    "directions": Study(
        "directions",
        DIRECTION_KEY,
        report=lambda rows: format_direction_table(direction_table(rows)),
    ),
    "tul-a": Study("tul-a", "allocator.tul.a", figure=_tul_figure),
}
"""Every study a sweep file may name, by name."""
