"""Run a scenario and leave a run folder: signals, run.json, plots, report.

The run folder holds ``signals.csv`` (streamed while the run goes), ``run.json`` (the scenario,
the FMUs' GUIDs and generation tools, the seed, the status — ``running``, ``completed``,
``failed`` or ``interrupted`` — the wall time and the metrics), ``plots/*.png`` and
``report.md``. If an FMU fails, what was recorded up to that time is on disk and ``run.json``
says failed with the error.

The scenario's start values (its ``seed`` as the plant's ``seed``, its ``target`` as the
``reference`` inputs of the controller and the allocator and the allocator's ``tul.radius``)
come from :func:`orchestrator.engine.scenario.start_values`, the same for a run and an export.
"""

from __future__ import annotations

import datetime
import functools
import json
import logging
import math
import subprocess
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd
from tqdm import tqdm

from ..engine.master import Execution, Interrupted, SimulationError
from ..engine.recording import Recorder, units_of
from ..engine.scenario import Scenario, load_scenario, start_values
from .metrics import Metrics, compute_metrics
from .metrics import columns_read as metrics_columns
from .report import write_report

__all__ = ["RunError", "RunInterrupted", "RunResult", "run_scenario"]

log = logging.getLogger(__name__)
_THRUST_MAX_DEFAULT = 20_000.0


class RunError(RuntimeError):
    """The co-simulation failed; the run folder keeps what was recorded."""

    def __init__(self, run_dir: Path, cause: SimulationError) -> None:
        self.run_dir, self.cause = run_dir, cause
        super().__init__(f"{cause}\n  (signals up to the failure and run.json in {run_dir})")


class RunInterrupted(KeyboardInterrupt):
    """The run was stopped by SIGINT or SIGTERM; the run folder keeps what was recorded."""

    def __init__(self, run_dir: Path, signal: str, time: float) -> None:
        self.run_dir, self.signal, self.time = run_dir, signal, time
        super().__init__(
            f"interrupted by {signal} at t = {time:g} s "
            f"(signals up to then and run.json in {run_dir})"
        )


@dataclass(frozen=True)
class RunResult:
    """What a run returns: its folder, the metrics and the wall time; :attr:`signals` loads
    every recorded column from ``run_dir/signals.csv`` when asked (a long run's file can be
    large: read only some columns with ``pandas.read_csv(..., usecols=...)``)."""

    run_dir: Path
    metrics: Metrics
    wall_time: float

    @functools.cached_property
    def signals(self) -> pd.DataFrame:
        """Every recorded signal: ``time`` and one ``<instance>.<variable>`` column each."""
        return pd.read_csv(self.run_dir / "signals.csv")


def software() -> dict[str, str | None]:
    """What ran: the package's version and, in a git checkout, its commit (``+dirty`` when the
    tree has changes), for the record of a run."""
    from importlib.metadata import PackageNotFoundError, version  # noqa: PLC0415

    try:
        package = version("vereniki-cosim")
    except PackageNotFoundError:
        package = None
    commit = None
    root = Path(__file__).resolve().parents[2]
    if (root / ".git").exists():
        try:
            head = subprocess.run(
                ["git", "-C", str(root), "rev-parse", "HEAD"],
                capture_output=True, text=True, timeout=10, check=True,
            ).stdout.strip()  # fmt: skip
            dirty = subprocess.run(
                ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                capture_output=True, text=True, timeout=10, check=True,
            ).stdout.strip()  # fmt: skip
            commit = head + ("+dirty" if dirty else "")
        except (OSError, subprocess.SubprocessError):
            commit = None
    return {"package": "vereniki-cosim", "version": package, "git_commit": commit}


def _outline(scenario: Scenario) -> tuple[tuple[float, float], ...] | None:
    """The platform's corners in {B} [m] for the track (the columns A, B, C, A at the bow),
    from the plant's ``d_AG``, ``d_DG``, ``d_DC``; None for a plant without them."""
    try:
        d_AG, d_DG, d_DC = (
            _start(scenario, "plant", v, math.nan) for v in ("d_AG", "d_DG", "d_DC")
        )
    except (TypeError, ValueError):
        return None
    if any(math.isnan(d) for d in (d_AG, d_DG, d_DC)):
        return None
    return ((d_AG, 0.0), (-d_DG, d_DC), (-d_DG, -d_DC))


def _start(scenario: Scenario, inst: str, var: str, default: float) -> float:
    given = scenario.parameters.get(inst, {}).get(var)
    if given is not None:
        return float(given)
    try:
        sim = scenario.system.simulator(inst)
    except KeyError:
        return default
    v = next((v for v in sim.model.modelVariables if v.name == var), None)
    return float(v.start) if v is not None and v.start is not None else default


PLOT_ROWS = 20_000
"""Most rows a plot draws: a figure is ~1 000 pixels wide, and a 6 h run at 20 Hz has 432 001."""


def _read_columns(path: Path, columns: set[str], every: int = 1) -> pd.DataFrame:
    """``columns`` of a signals file (those present), every ``every``-th row from the first
    and always the last, read in chunks: memory holds only what is kept."""
    parts, offset, last = [], 0, None
    for chunk in pd.read_csv(path, usecols=lambda c: c in columns, chunksize=100_000):
        start = (-offset) % every
        parts.append(chunk.iloc[start::every])
        last, offset = chunk.iloc[-1:], offset + len(chunk)
    if not parts:
        return pd.read_csv(path, usecols=lambda c: c in columns)
    if every > 1 and last is not None and (offset - 1) % every:
        parts.append(last)
    return pd.concat(parts, ignore_index=True)


def _write_json(path: Path, data: dict[str, Any]) -> None:
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(data, indent=2, default=str) + "\n")
    tmp.replace(path)


def _progress_bar() -> tuple[tqdm, Callable[[int, int], None]]:
    """A tqdm bar over simulated time (standard error, only on a terminal), updated each 1 %."""
    bar = tqdm(total=100, unit="%", desc="simulating", disable=None, leave=False)

    def show(k: int, n: int) -> None:
        percent = 100 * k // n
        if percent > bar.n:
            bar.update(percent - bar.n)

    return bar, show


def run_scenario(
    scenario: Scenario | str | Path,
    out: Path | str | None = None,
    overrides: dict[str, Any] | None = None,
    progress: bool = False,
    plots: bool = True,
) -> RunResult:
    """Run a scenario (a :class:`Scenario`, a built-in name or a TOML file).

    Returns the run folder, the signals as a DataFrame and the metrics.

    Raises
    ------
    ScenarioError
        For a bad scenario (every problem listed), before anything runs.
    RunError
        If an FMU fails mid-run (instance, time, FMI call, status, the FMU's log).
    """
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario, overrides=overrides)
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    run_dir = Path(out) if out is not None else Path("runs") / f"{scenario.name}-{stamp}"
    run_dir.mkdir(parents=True, exist_ok=True)
    fmus = {
        s.name: {
            "fmu": str(s.source),
            "model": s.model.modelName,
            "guid": s.model.guid,
            "generation_tool": s.model.generationTool,
            "generated": s.model.generationDateAndTime,
        }
        for s in scenario.system.simulators
    }
    record: dict[str, Any] = {
        "scenario": scenario.name,
        "title": scenario.title,
        "source": str(scenario.source),
        "system": str(scenario.system.path),
        "duration": scenario.duration,
        "step": scenario.step,
        "algorithm": scenario.algorithm,
        "seed": scenario.seed,
        "target": scenario.target,
        "radius": scenario.radius,
        "start_values": start_values(scenario),
        "events": [e.__dict__ for e in scenario.events],
        "fmus": fmus,
        "status": "running",
        "started": datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
        "software": software(),
        "outline": _outline(scenario),  # the platform's corners in {B} [m], for the replay
        "thrust_max": _start(scenario, "plant", "thrust_max", _THRUST_MAX_DEFAULT),
    }
    _write_json(run_dir / "run.json", record)

    execution = Execution(
        scenario.system,
        scenario.step,
        scenario.algorithm,
        scenario.order,
        start_values(scenario),
        scenario.steps,
    )
    recorder = Recorder(
        run_dir / "signals.csv",
        scenario.record,
        scenario.record_every,
        units=units_of(scenario.system, scenario.record),
    )
    execution.add_observer(recorder)
    for event in scenario.events:
        execution.add_event(event)
    bar, show = _progress_bar() if progress else (None, None)
    wall = time.perf_counter()
    try:
        execution.run(scenario.duration, show)
    except SimulationError as err:
        record.update(
            status="failed", error=str(err), failed_at=err.time, failed_instance=err.instance
        )
        raise RunError(run_dir, err) from None
    except KeyboardInterrupt as err:
        signal = err.signal if isinstance(err, Interrupted) else "SIGINT"
        at = execution.time(execution.k)
        record.update(status="interrupted", interrupted_at=at, signal=signal)
        raise RunInterrupted(run_dir, signal, at) from None
    finally:
        if bar is not None:
            bar.close()
        recorder.flush()
        record["wall_time"] = time.perf_counter() - wall
        record["macro_steps_done"] = execution.k
        if record["status"] != "running":
            _write_json(run_dir / "run.json", record)
    wall_time = record["wall_time"]
    # Only the columns the metrics read, every row; the plots get theirs thinned to at most
    # PLOT_ROWS rows. A 6 h run at 20 Hz keeps the rest on disk (benchmarks/soak.py).
    signals = _read_columns(run_dir / "signals.csv", set(metrics_columns()))
    thrust_max = _start(scenario, "plant", "thrust_max", _THRUST_MAX_DEFAULT)
    metrics = compute_metrics(
        signals,
        target=scenario.target,
        radius=scenario.radius,
        thrust_max=thrust_max,
        windows=scenario.windows,
    )
    record.update(
        status="completed",
        metrics=metrics.as_dict(),
        real_time_factor=scenario.duration / wall_time if wall_time > 0 else None,
    )
    figures: list[Path] = []
    if plots:
        from .plots import columns_read as plot_columns  # noqa: PLC0415 - matplotlib
        from .plots import plot_all  # noqa: PLC0415 - matplotlib only when a run wants plots

        every = max(1, -(-len(signals) // PLOT_ROWS))  # ceil
        shown = _read_columns(run_dir / "signals.csv", set(plot_columns()), every)

        figures = plot_all(
            shown,
            run_dir / "plots",
            target=scenario.target,
            radius=scenario.radius,
            thrust_max=thrust_max,
            run_label=scenario.name,
            observer=bool(scenario.parameters.get("controller", {}).get("observer")),
            outline=_outline(scenario),
        )
    summary = {
        "scenario": scenario.name,
        "seed": scenario.seed,
        "duration [s]": scenario.duration,
        "step [s]": scenario.step,
        "algorithm": scenario.algorithm,
        "wall time [s]": round(wall_time, 2),
    }
    write_report(run_dir, title=scenario.title, summary=summary, metrics=metrics, plots=figures)
    _write_json(run_dir / "run.json", record)
    return RunResult(run_dir, metrics, wall_time)
