"""A run's ``report.md``, and Table I of the paper beside ours.

:func:`write_report` writes the Markdown report of one run folder: its title, the conditions
(whatever ``summary`` holds), the metrics with their units, the weak-positioning verdict and
the figures as relative links. :func:`format_table_one` formats the ``compare`` command's
table: the thrust-squared energy of the four paper scenarios beside the paper's Table I.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .metrics import HEADING_TOLERANCE_DEG, Metrics

__all__ = ["PAPER_TABLE_ONE", "REPORT_NAME", "TableOneRow", "format_table_one", "write_report"]

REPORT_NAME = "report.md"

#: Table I of the paper: case → (energy without TUL, with TUL) [kN²·s] (thrust-squared metric).
PAPER_TABLE_ONE: dict[str, tuple[float, float]] = {"A": (1.28e5, 1.04e5), "B": (1.28e5, 5.18e4)}

_MINUS = "\N{MINUS SIGN}"


@dataclass(frozen=True)
class TableOneRow:
    """One case of Table I as we measured it.

    Attributes
    ----------
    case
        "A" or "B" (also "case A", "paper-a": matched to the paper's row); any other name gets
        no paper values.
    energy_no_tul, energy_tul
        Thrust-squared energy [kN²·s] without and with TUL (None if the run gave none).
    weak_no_tul, weak_tul
        Whether each run showed weak positioning (None if unknown).
    """

    case: str
    energy_no_tul: float | None  # kN²·s
    energy_tul: float | None  # kN²·s
    weak_no_tul: bool | None
    weak_tul: bool | None


def _cell(value: Any) -> str:
    """One Markdown table cell: numbers compact, pipes escaped, no line breaks."""
    if value is None:
        text = "n/a"
    elif isinstance(value, bool):
        text = "yes" if value else "no"
    elif isinstance(value, float):
        text = f"{value:g}"
    elif isinstance(value, (Mapping, list, tuple)):
        text = json.dumps(value, default=str, ensure_ascii=False)
    else:
        text = str(value)
    return text.replace("|", "\\|").replace("\n", " ")


def _number(value: float | None, spec: str) -> str:
    if value is None or not math.isfinite(value):
        return "n/a"
    return format(value, spec).replace("-", _MINUS)


def _reduction(before: float | None, after: float | None) -> float | None:
    """(after − before) / before in %; None when either is missing or ``before`` is 0."""
    if before is None or after is None or before == 0.0:
        return None
    return 100.0 * (after - before) / before


def _percent(value: float | None) -> str:
    return "n/a" if value is None else f"{_number(value, '+.2f')} %"


def _flag(value: bool | None) -> str:
    return "n/a" if value is None else ("yes" if value else "no")


def _paper_key(case: str) -> str | None:
    key = case.strip().upper()
    for prefix in ("CASE", "PAPER-", "PAPER"):
        key = key.removeprefix(prefix).strip()
    return key if key in PAPER_TABLE_ONE else None


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return lines


def format_table_one(rows: Sequence[TableOneRow]) -> str:
    """Table I: our thrust-squared energies [kN²·s] and TUL reductions beside the paper's.

    Energies with three significant digits as the paper prints them (1.28e+05), reductions
    (E_TUL − E_noTUL)/E_noTUL in % with two decimals (1.28e+05 → 1.04e+05 is −18.75 %), and each
    run's weak-positioning flag. The paper's reductions are computed from its printed energies
    (they match its printed −18.75 % and −59.53 %).
    """
    header = (
        "case",
        "without TUL [kN²·s]",
        "with TUL [kN²·s]",
        "reduction",
        "paper without TUL",
        "paper with TUL",
        "paper reduction",
        "weak positioning (without / with TUL)",
    )
    body = []
    for row in rows:
        key = _paper_key(row.case)
        paper = PAPER_TABLE_ONE.get(key) if key is not None else None
        p_before, p_after = paper if paper is not None else (None, None)
        body.append(
            (
                _cell(row.case),
                _number(row.energy_no_tul, ".2e"),
                _number(row.energy_tul, ".2e"),
                _percent(_reduction(row.energy_no_tul, row.energy_tul)),
                _number(p_before, ".2e"),
                _number(p_after, ".2e"),
                _percent(_reduction(p_before, p_after)),
                f"{_flag(row.weak_no_tul)} / {_flag(row.weak_tul)}",
            )
        )
    return "\n".join(_table(header, body))


def _metric_rows(m: Metrics) -> list[tuple[str, str, str]]:
    def opt(value: float | None, spec: str) -> str:
        return _number(value, spec)

    rows = [
        (
            "energy, thrust squared ∫ΣJ_i² dt (Table I's metric)",
            opt(m.energy_thrust_squared_kN2s, ".4g"),
            "kN²·s",
        ),
        ("energy, thrust impulse ∫ΣJ_i dt", opt(m.energy_thrust_impulse_Ns, ".4g"), "N·s"),
        (
            "energy, propulsion (ideal jet power) ∫ΣJ_i^1.5/√(2ρA_n) dt",
            opt(m.energy_propulsion_J, ".4g"),
            "J",
        ),
        ("entry time t_in (stays inside from then on)", opt(m.entry_time, ".2f"), "s"),
        (f"crossings of the r = {m.radius_m:g} m circle", str(m.crossings), ""),
        ("max heading error after t_in", opt(m.max_heading_error_deg_after_entry, ".2f"), "deg"),
        (f"heading within ±{HEADING_TOLERANCE_DEG:g}° after t_in", _flag(m.heading_ok), ""),
        ("max distance after t_in", opt(m.max_distance_after_entry_m, ".3f"), "m"),
        ("RMS distance after t_in", opt(m.rms_distance_after_entry_m, ".3f"), "m"),
        ("final distance", opt(m.final_distance_m, ".3f"), "m"),
        ("initial distance d_init", opt(m.d_init_m, ".3f"), "m"),
        ("duration", opt(m.duration_s, ".2f"), "s"),
    ]
    rows += [
        (
            f"time at the thrust limit (within {100 * m.at_limit_rtol:g} %), jet {jet}",
            opt(100.0 * fraction, ".1f"),
            "%",
        )
        for jet, fraction in m.time_at_limit.items()
    ]
    rows += [
        (
            f"time with the command clipped to the limit, jet {jet}",
            opt(100.0 * fraction, ".1f"),
            "%",
        )
        for jet, fraction in m.time_command_at_limit.items()
    ]
    return rows


def write_report(
    run_dir: Path, *, title: str, summary: Mapping[str, Any], metrics: Metrics, plots: list[Path]
) -> Path:
    """Write ``run_dir/report.md`` and return its path.

    Parameters
    ----------
    run_dir
        The run folder (created if missing).
    title
        The scenario's title, the report's heading.
    summary
        The run's conditions (scenario, seed, duration, step, algorithm, …): every key is
        printed, in the given order.
    metrics
        The run's :class:`~orchestrator.metrics.Metrics`.
    plots
        Figure files, linked relative to ``run_dir`` (so the folder can be moved).
    """
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    lines = [f"# {title}", "", "## Conditions", ""]
    if summary:
        lines += _table(("condition", "value"), [(_cell(k), _cell(v)) for k, v in summary.items()])
    else:
        lines.append("(none given)")
    lines += ["", "## Metrics (true state)", ""]
    lines += _table(("metric", "value", "unit"), _metric_rows(metrics))
    if metrics.windows:
        lines += ["", "## Windows", ""]
        lines += _table(
            (
                "window",
                "from [s]",
                "to [s]",
                "max distance [m]",
                "RMS distance [m]",
                "max heading error [deg]",
                "held",
            ),
            [
                (
                    w.name,
                    f"{w.start_s:g}",
                    f"{w.end_s:g}",
                    f"{w.max_distance_m:.3f}",
                    f"{w.rms_distance_m:.3f}",
                    f"{w.max_heading_error_deg:.2f}",
                    _flag(w.held),
                )
                for w in metrics.windows
            ],
        )
    lines += ["", "## Verdict", ""]
    if metrics.weak_positioning:
        lines.append(f"**Weak positioning: yes** — {'; '.join(metrics.weak_reasons)}.")
    else:
        lines.append("**Weak positioning: no.**")
    task = "achieved" if metrics.success else "not achieved"
    lines += [
        "",
        f"Task (no weak positioning, heading within ±{HEADING_TOLERANCE_DEG:g}° after entry): "
        f"**{task}**.",
        "",
        "## Plots",
        "",
    ]
    if plots:
        for plot in plots:
            link = Path(os.path.relpath(Path(plot), run_dir)).as_posix()
            lines += [f"![{Path(plot).stem}]({link})", ""]
    else:
        lines += ["No plots were written.", ""]
    path = run_dir / REPORT_NAME
    path.write_text("\n".join(lines), encoding="utf-8")
    return path
