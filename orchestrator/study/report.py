"""A run's ``report.md``, and Table I of the paper beside ours.

:func:`write_report` writes the Markdown report of one run folder: its title, the conditions
(whatever ``summary`` holds), the metrics with their units, the weak-positioning verdict and
the figures as relative links. :func:`format_table_one` formats Table I: the thrust-squared
energy of the four paper scenarios beside the paper's; :func:`format_table_one_extended` adds
each run's entry time and weak-positioning reasons and the comparison controllers' rows, and
:func:`write_table_one` writes that table as ``table1.md`` and ``table1.csv`` (``compare``).
"""

from __future__ import annotations

import csv
import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .metrics import HEADING_TOLERANCE_DEG, Metrics

__all__ = [
    "NO_VARIANT",
    "PAPER_TABLE_ONE",
    "REPORT_NAME",
    "TABLE_ONE_CSV",
    "TABLE_ONE_MD",
    "TableOneRow",
    "format_table_one",
    "format_table_one_extended",
    "write_report",
    "write_table_one",
]

REPORT_NAME = "report.md"
TABLE_ONE_MD, TABLE_ONE_CSV = "table1.md", "table1.csv"
NO_VARIANT = "\N{EM DASH}"  # a cell with no value by construction: no TUL variant, not in the paper

#: Table I of the paper: case → (energy without TUL, with TUL) [kN²·s] (thrust-squared metric).
PAPER_TABLE_ONE: dict[str, tuple[float, float]] = {"A": (1.28e5, 1.04e5), "B": (1.28e5, 5.18e4)}

_MINUS = "\N{MINUS SIGN}"
_ENERGY_COLUMNS = (
    "case",
    "without TUL [kN²·s]",
    "with TUL [kN²·s]",
    "reduction",
    "paper without TUL",
    "paper with TUL",
    "paper reduction",
)  # Table I's first columns: ours, then the paper's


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
    entry_no_tul, entry_tul
        Each run's entry time t_in [s] (None: no permanent entry, or unknown).
    reasons_no_tul, reasons_tul
        Each run's weak-positioning reasons (:attr:`~.metrics.Metrics.weak_reasons`).
    scenarios
        The runs' scenario names: (without TUL, with TUL), or (the one run,) without a variant.
    has_tul
        False for a comparison controller (the PID): one run, no TUL variant, no paper values;
        its with-TUL, reduction and paper cells read "—".
    """

    case: str
    energy_no_tul: float | None  # kN²·s
    energy_tul: float | None  # kN²·s
    weak_no_tul: bool | None
    weak_tul: bool | None
    entry_no_tul: float | None = None  # s
    entry_tul: float | None = None  # s
    reasons_no_tul: tuple[str, ...] = ()
    reasons_tul: tuple[str, ...] = ()
    scenarios: tuple[str, ...] = ()
    has_tul: bool = True

    @classmethod
    def from_metrics(
        cls,
        case: str,
        without_tul: Metrics,
        with_tul: Metrics | None = None,
        scenarios: tuple[str, ...] = (),
    ) -> TableOneRow:
        """The row of a case from its runs' metrics; ``with_tul`` None: no TUL variant."""
        tul = with_tul
        return cls(
            case,
            without_tul.energy_thrust_squared_kN2s,
            None if tul is None else tul.energy_thrust_squared_kN2s,
            without_tul.weak_positioning,
            None if tul is None else tul.weak_positioning,
            entry_no_tul=without_tul.entry_time,
            entry_tul=None if tul is None else tul.entry_time,
            reasons_no_tul=tuple(without_tul.weak_reasons),
            reasons_tul=() if tul is None else tuple(tul.weak_reasons),
            scenarios=scenarios,
            has_tul=tul is not None,
        )

    def paper(self) -> tuple[float | None, float | None]:
        """The paper's energies (without, with TUL) [kN²·s] for this case; None, None if none."""
        key = _paper_key(self.case) if self.has_tul else None
        return PAPER_TABLE_ONE.get(key, (None, None)) if key is not None else (None, None)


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
    header = (*_ENERGY_COLUMNS, "weak positioning (without / with TUL)")
    body = [
        [*_energy_cells(row), f"{_flag(row.weak_no_tul)} / {_tul(row, _flag(row.weak_tul))}"]
        for row in rows
    ]
    return "\n".join(_table(header, body))


def _tul(row: TableOneRow, text: str) -> str:
    """A with-TUL (or reduction, or paper) cell: ``text``, or "—" for a row without TUL."""
    return text if row.has_tul else NO_VARIANT


def _energy_cells(row: TableOneRow) -> list[str]:
    """Case, our energies and reduction, the paper's: Table I's first seven cells."""
    p_before, p_after = row.paper()
    return [
        _cell(row.case),
        _number(row.energy_no_tul, ".2e"),
        _tul(row, _number(row.energy_tul, ".2e")),
        _tul(row, _percent(_reduction(row.energy_no_tul, row.energy_tul))),
        _tul(row, _number(p_before, ".2e")),
        _tul(row, _number(p_after, ".2e")),
        _tul(row, _percent(_reduction(p_before, p_after))),
    ]


def _weak(flag: bool | None, reasons: Sequence[str]) -> str:
    return f"yes ({'; '.join(reasons)})" if flag and reasons else _flag(flag)


def _entry(value: float | None) -> str:
    return "never" if value is None else _number(value, ".2f")


def format_table_one_extended(rows: Sequence[TableOneRow]) -> str:
    """Table I as :func:`format_table_one`, with each run's entry time and weak positioning.

    Columns after the paper's: the runs (scenario names), t_in [s] without / with TUL ("never":
    no permanent entry) and the weak-positioning verdict with its reasons. A row without a TUL
    variant (a comparison controller) reads "—" in every with-TUL, reduction and paper cell.
    """
    header = (
        *_ENERGY_COLUMNS,
        "runs",
        "t_in [s] (without / with TUL)",
        "weak positioning (without / with TUL)",
    )
    body = [
        [
            *_energy_cells(row),
            _cell(" / ".join(row.scenarios) or "n/a"),
            f"{_entry(row.entry_no_tul)} / {_tul(row, _entry(row.entry_tul))}",
            f"{_weak(row.weak_no_tul, row.reasons_no_tul)} / "
            f"{_tul(row, _weak(row.weak_tul, row.reasons_tul))}",
        ]
        for row in rows
    ]
    return "\n".join(_table(header, body))


def _csv_number(value: float | None) -> str:
    return "" if value is None or not math.isfinite(value) else format(float(value), ".12g")


def _csv_flag(value: bool | None) -> str:
    return "" if value is None else str(value).lower()


def _csv_row(row: TableOneRow) -> dict[str, str]:
    p_before, p_after = row.paper()
    runs = row.scenarios
    plain = runs[0] if runs else ""
    tul = runs[1] if row.has_tul and len(runs) > 1 else ""
    return {
        "case": row.case,
        "scenario_without_tul": plain,
        "scenario_with_tul": tul,
        "energy_without_tul_kN2s": _csv_number(row.energy_no_tul),
        "energy_with_tul_kN2s": _csv_number(row.energy_tul),
        "reduction_percent": _csv_number(_reduction(row.energy_no_tul, row.energy_tul)),
        "paper_energy_without_tul_kN2s": _csv_number(p_before),
        "paper_energy_with_tul_kN2s": _csv_number(p_after),
        "paper_reduction_percent": _csv_number(_reduction(p_before, p_after)),
        "entry_time_without_tul_s": _csv_number(row.entry_no_tul),
        "entry_time_with_tul_s": _csv_number(row.entry_tul),
        "weak_without_tul": _csv_flag(row.weak_no_tul),
        "weak_with_tul": _csv_flag(row.weak_tul),
        "weak_reasons_without_tul": "; ".join(row.reasons_no_tul),
        "weak_reasons_with_tul": "; ".join(row.reasons_tul),
        "has_tul_variant": _csv_flag(row.has_tul),
    }


def write_table_one(
    out_dir: Path | str,
    rows: Sequence[TableOneRow],
    *,
    conditions: Mapping[str, Any] | None = None,
    notes: Sequence[str] = (),
) -> list[Path]:
    """Write ``table1.md`` and ``table1.csv`` into ``out_dir``; returns both paths.

    The Markdown holds :func:`format_table_one_extended`, the conditions (every key printed, in
    order), how the reductions are computed, and ``notes`` (e.g. a comparison controller not
    run) as a list. The CSV has one line per row, plain numbers (energies [kN²·s], reductions
    [%], entry times [s]; empty when there is none), the flags as true/false, the reasons
    joined by "; ".
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    lines = ["# Table I of the paper, reproduced: energy consumption", ""]
    if conditions:
        lines += [f"- {_cell(k)}: {_cell(v)}" for k, v in conditions.items()] + [""]
    lines += [
        format_table_one_extended(rows),
        "",
        "Energy is ∫ΣJ_i² dt of the three jets' actual thrust, in kN²·s. Reduction is "
        "(E_with TUL − E_without TUL) / E_without TUL; the paper's is computed from its printed "
        "energies (it matches its printed −18.75 % and −59.53 %). t_in is the time from which "
        "the true position stays inside the target circle to the end of the run. "
        f'"{NO_VARIANT}": the controller has no TUL variant, and the paper gives no energy '
        "for it.",
    ]
    if notes:
        lines += ["", *(f"- {note}" for note in notes)]
    md = out / TABLE_ONE_MD
    md.write_text("\n".join(lines) + "\n", encoding="utf-8")
    fields = list(_csv_row(TableOneRow("", None, None, None, None)))
    path = out / TABLE_ONE_CSV
    with path.open("w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=fields)
        writer.writeheader()
        writer.writerows(_csv_row(row) for row in rows)
    return [md, path]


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
        ("first entry time (first sample inside)", opt(m.first_entry_time, ".2f"), "s"),
        ("exits of the circle after the first entry", str(m.exits_after_first_entry), ""),
        (
            "peak distance after the first entry",
            opt(m.peak_distance_after_first_entry_m, ".3f"),
            "m",
        ),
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
        The run's :class:`~orchestrator.study.metrics.Metrics`.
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
