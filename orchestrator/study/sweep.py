"""Sweeps: many co-simulations of one base scenario over grids of parameters and seeds, on Dask.

A sweep is a TOML file (built-ins in ``orchestrator/sweeps/``)::

    title = "..."
    seeds = [1, 2, 3]                     # the plant's seed of every case
    [[variants]]                          # named alternatives: a base scenario + overrides
    name = "A"
    scenario = "paper-a"
    set = { "controller.variant" = 1 }
    [grid]                                # every combination of these, for every variant
    "controller.mass_error" = { start = -0.95, stop = 1.0, step = 0.05 }   # or a list

Each case runs a full co-simulation, in a fresh interpreter started by a Dask worker process
(:func:`run_case`), on the FMUs that worker unpacked once for all its cases. The FMUs (and a
user's scenario files) travel with the cases: one :class:`~orchestrator.study.shipping.Shipment`
is sent to the cluster, and each worker writes it into a folder keyed by its content, so a
worker on another machine needs only the package installed. The rows (the
case's variant, grid values, seed, status, error, metrics) are appended to ``cases.csv`` as
they finish, so an interrupted sweep keeps every finished case and a rerun skips them. A case
that fails is a row with its error, never the end of the sweep. Without a scheduler address a
``LocalCluster`` of one single-threaded worker process per core is started and shut down.

Overrides given when the sweep is loaded (the CLI's ``sweep --set``) apply to every case, over
its variant's ``set``; they are part of each case's overrides, hence of its id, so a rerun with
other values runs its own cases (and :func:`run_sweep` returns only the rows of the sweep's
cases, never those another ``--set`` left in the same ``cases.csv``).
"""

from __future__ import annotations

import atexit
import contextlib
import dataclasses
import hashlib
import importlib.util
import json
import logging
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd
from tqdm import tqdm

from ..engine.master import UNPACK_DIR_ENV
from ..engine.scenario import FMU_DIR_ENV, ScenarioError, UsageError, load_scenario
from .metrics import Metrics
from .shipping import Shipment, shipment_for, to_cluster, unpack
from .studies import (  # the analyses of the built-in studies (re-exported: their old home)
    DIRECTION_KEY,
    STUDIES,
    DirectionTable,
    direction_table,
    format_direction_table,
    table_two,
)

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = [
    "DIRECTION_KEY",
    "Case",
    "DirectionTable",
    "Sweep",
    "SweepInterrupted",
    "builtin_sweeps",
    "check_cases",
    "dask_client",
    "direction_table",
    "format_direction_table",
    "load_sweep",
    "run_case",
    "run_sweep",
    "table_two",
]

BUILTIN_DIR = Path(__file__).resolve().parent.parent / "sweeps"
logger = logging.getLogger(__name__)
_TOP = {"title", "seeds", "variants", "grid", "duration", "study"}
_VARIANT = {"name", "scenario", "set"}


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C (or SIGTERM in a case) during a sweep; every finished case is in cases.csv."""


@dataclass(frozen=True)
class Case:
    """One co-simulation of a sweep."""

    case_id: str
    variant: str
    scenario: str
    overrides: dict[str, Any]
    grid: dict[str, Any]
    seed: int
    text: str | None = None
    """The scenario file's TOML itself, for a scenario written on the fly (a capability trial):
    the case runs a copy written into its own folder, on any worker. It may name a built-in
    system (``default``, ``builtin:<file>``) but no file relative to itself."""


@dataclass(frozen=True)
class Sweep:
    """A validated sweep: its cases in a stable order."""

    name: str
    title: str
    cases: tuple[Case, ...]
    grid_keys: tuple[str, ...]
    overrides: dict[str, Any] = field(default_factory=dict)
    """The values applied to every case (``sweep --set``), over each variant's ``set``."""
    study: str | None = None
    """The registered study (:data:`~orchestrator.study.studies.STUDIES`) whose analysis the sweep's
    rows are for: the file's ``study`` key."""


def builtin_sweeps() -> dict[str, Path]:
    """{name: file} of the shipped sweeps."""
    return {p.stem: p for p in sorted(BUILTIN_DIR.glob("*.toml"))}


def _values(key: str, spec: Any, problems: list[tuple[str, str]]) -> list[Any]:
    if isinstance(spec, list) and spec:
        return spec
    if isinstance(spec, dict) and set(spec) == {"start", "stop", "step"}:
        start, stop, step = spec["start"], spec["stop"], spec["step"]
        numbers = all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in spec.values()
        )
        if numbers and step > 0 and stop >= start:
            n = math.floor((stop - start) / step + 1e-9)
            return [round(start + i * step, 12) for i in range(n + 1)]
    problems.append(
        (f"grid.{key}", "must be a non-empty list or {start, stop, step} with step > 0")
    )
    return []


def _check_overrides(
    overrides: dict[str, Any], grid: dict[str, Any], scenarios: list[str]
) -> list[tuple[str, str]]:
    """The problems of ``overrides`` for a sweep: a grid key or the seed, which the sweep sets
    itself, and whatever each variant's scenario refuses (an unknown variable, a wrong type)."""
    problems = [
        (key, "is a grid key of the sweep: every case sets it") for key in overrides if key in grid
    ]
    if "plant.seed" in overrides:
        problems.append(("plant.seed", "the sweep's seeds set it"))
    found: dict[tuple[str, str], list[str]] = {}
    for scenario in dict.fromkeys(scenarios):
        try:
            load_scenario(scenario, overrides=overrides)
        except ScenarioError as err:
            for problem in err.problems:
                found.setdefault(problem, []).append(scenario)
    for (key, message), where in found.items():
        scope = "" if len(where) == len(set(scenarios)) else f" (in {', '.join(where)})"
        problems.append((f"{key.removeprefix('parameters.')}{scope}", message))
    return problems


def check_cases(sweep: Sweep, cases: list[Case] | None = None) -> None:
    """Put the sweep's cases (or those of ``cases``) through the scenario loader before anything
    runs: every variant's scenario with its ``set``, the sweep's ``--set`` and each grid key at a
    value of each type its grid holds (cases differ only in such values and in the seed). Raises
    one :class:`ScenarioError` listing every problem, each under its variant (needs the FMUs
    built: the loader reads their model descriptions)."""
    chosen = list(sweep.cases) if cases is None else cases
    problems: list[tuple[str, str]] = []
    grid: dict[str, list[Any]] = {}
    for case in chosen:
        for key, value in case.grid.items():
            values = grid.setdefault(key, [])
            if all(type(v) is not type(value) for v in values):
                values.append(value)
    shapes = [{k: v[0] for k, v in grid.items()}]
    shapes += [{**shapes[0], k: v} for k, vs in grid.items() for v in vs[1:]]
    seen: set[str] = set()
    for case in chosen:
        if case.variant in seen:
            continue
        seen.add(case.variant)
        for shape in shapes:
            fixed = {k: v for k, v in case.overrides.items() if k not in case.grid}
            try:
                load_scenario(case.scenario, overrides={**fixed, **shape})
            except ScenarioError as err:
                for key, message in err.problems:
                    where = key.removeprefix("parameters.") or case.scenario
                    item = (f"variant {case.variant!r}: {where}", message)
                    if item not in problems:
                        problems.append(item)
    if problems:
        raise ScenarioError(sweep.name, problems)


def load_sweep(source: str | Path, overrides: dict[str, Any] | None = None) -> Sweep:
    """A built-in sweep by name, or a TOML file; every problem listed in one ScenarioError.

    ``overrides`` (``instance.variable`` → value, the CLI's ``--set``) apply to every case, over
    its variant's ``set``; they are checked against every variant's scenario (which needs the
    FMUs built) and may not set a grid key or the seed.
    """
    path = builtin_sweeps().get(str(source)) or Path(source)
    if not path.is_file():
        raise ScenarioError(
            str(source),
            [("", f"no such file or built-in sweep (built-in: {', '.join(builtin_sweeps())})")],
        )
    try:
        data = tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise ScenarioError(str(path), [("", f"not valid TOML: {err}")], kind="sweep") from None
    problems = [(k, "unknown key") for k in data if k not in _TOP]
    seeds = data.get("seeds", [1])
    if not (isinstance(seeds, list) and seeds and all(isinstance(s, int) for s in seeds)):
        problems.append(("seeds", "must be a non-empty list of integers"))
        seeds = [1]
    variants = data.get("variants", [])
    if not variants:
        problems.append(("variants", "give at least one [[variants]] with a scenario"))
    for i, v in enumerate(variants):
        problems += [(f"variants[{i}].{k}", "unknown key") for k in v if k not in _VARIANT]
        if "scenario" not in v or "name" not in v:
            problems.append((f"variants[{i}]", "needs a name and a scenario"))
    grid = {k: _values(k, spec, problems) for k, spec in data.get("grid", {}).items()}
    study = data.get("study")
    if study is not None and study not in STUDIES:
        problems.append(("study", f"unknown study {study!r}: one of {', '.join(STUDIES)}"))
    elif study is not None and STUDIES[study].key not in grid:
        problems.append(("study", f"{study} analyses the grid key {STUDIES[study].key!r}"))
    if problems:
        raise ScenarioError(str(path), problems)
    fixed = dict(overrides or {})
    if fixed:
        problems = _check_overrides(fixed, grid, [v["scenario"] for v in variants])
        if problems:
            raise UsageError("--set", problems)
    combos: list[dict[str, Any]] = [{}]
    for key, values in grid.items():
        combos = [{**c, key: v} for c in combos for v in values]
    cases = []
    extra = {"duration": data["duration"]} if "duration" in data else {}
    for v in variants:
        for combo in combos:
            for seed in seeds:
                case_set = {**extra, **v.get("set", {}), **fixed, **combo, "seed": seed}
                key = json.dumps([v["name"], v["scenario"], case_set], sort_keys=True)
                case_id = hashlib.sha256(key.encode()).hexdigest()[:16]
                cases.append(Case(case_id, v["name"], v["scenario"], case_set, combo, seed))
    title = str(data.get("title", path.stem))
    return Sweep(path.stem, title, tuple(cases), tuple(grid), fixed, study)


def _literal(value: Any) -> str:
    """A ``--set`` value as TOML reads it back."""
    if isinstance(value, bool):
        return "true" if value else "false"
    return json.dumps(value)  # numbers as they are, strings quoted


_WORKER_UNPACK: list[str] = []


def _worker_unpack_dir() -> str:
    """This worker process's folder of unpacked FMUs (made on its first case, removed at exit).

    Every case the worker starts is given it as ``$VERENIKI_UNPACK_DIR``, so the worker unpacks
    each FMU once and its later cases reuse the copy (see ``master._unzipped``). A folder set
    by the user in that variable is used as it is (and kept).
    """
    if os.environ.get(UNPACK_DIR_ENV):
        return os.environ[UNPACK_DIR_ENV]
    if not _WORKER_UNPACK:
        folder = tempfile.mkdtemp(prefix="vereniki_fmus_")
        atexit.register(shutil.rmtree, folder, True)
        _WORKER_UNPACK.append(folder)
    return _WORKER_UNPACK[0]


def run_case(
    case: Case, timeout: float = 3600.0, shipment: Shipment | None = None
) -> dict[str, Any]:
    """Run one case and return its row (never raises for a failed case).

    The case runs in a fresh interpreter (``python -m orchestrator run``) started by the worker:
    pythonfmu serves every FMU of a process from one interpreter and, in 0.7, does not survive
    several failed FMU instances in one process (measured: a segfault in the garbage collector
    after the second). A crash of one case is then that case's error, not the worker's end.

    With a ``shipment`` (a sweep on Dask), the worker unpacks it (once per content) and the
    case runs on those files: ``$VERENIKI_FMU_DIR`` is the unpacked folder, and a user's
    scenario file is its shipped copy. Without one, the case finds the FMUs as this process
    does.
    """
    row: dict[str, Any] = {
        "case_id": case.case_id,
        "variant": case.variant,
        "scenario": case.scenario,
        "seed": case.seed,
        **case.grid,
    }
    start = time.perf_counter()
    env = {**os.environ, UNPACK_DIR_ENV: _worker_unpack_dir()}
    scenario = case.scenario
    if shipment is not None:
        try:
            folder = unpack(shipment)
        except OSError as err:  # the worker's disk, not the case: still a row
            row.update(status="failed", error=f"cannot unpack the shipped files: {err}")
            row["wall_time_s"] = time.perf_counter() - start
            return row
        env[FMU_DIR_ENV] = str(folder)
        scenario = shipment.scenario_path(folder, case.scenario)
    with tempfile.TemporaryDirectory(prefix="vereniki_case_") as tmp:
        if case.text is not None:
            scenario = str(Path(tmp) / "scenario" / Path(case.scenario).name)
            Path(scenario).parent.mkdir()
            Path(scenario).write_text(case.text, encoding="utf-8")
        cmd = [
            sys.executable,
            "-m",
            "orchestrator",
            "-q",
            "run",
            scenario,
            "--out",
            str(Path(tmp) / "run"),
            "--no-plots",
        ]
        for key, value in case.overrides.items():
            if key == "duration":
                cmd += ["--duration", str(value)]
            else:
                cmd += ["--set", f"{'plant.seed' if key == 'seed' else key}={_literal(value)}"]
        try:
            proc = subprocess.run(
                cmd, capture_output=True, text=True, timeout=timeout, check=False, env=env
            )
            run = Path(tmp) / "run" / "run.json"
            record = json.loads(run.read_text()) if run.is_file() else {}
        except subprocess.TimeoutExpired:
            proc, record = None, {"status": "failed", "error": f"timed out after {timeout} s"}
        if record.get("status") == "interrupted":  # Ctrl-C reached the case: not a result
            row.update(status="interrupted", error=record.get("signal", "SIGINT"))
        elif proc is not None and proc.returncode == 0 and record.get("status") == "completed":
            metrics = record["metrics"]
            row.update(status="ok", error="")
            row.update({k: v for k, v in metrics.items() if not isinstance(v, (dict, list))})
            row["windows"] = metrics.get("windows", [])  # not columns of a sweep's table
            row["time_at_limit"] = metrics.get("time_at_limit", {})
            row["weak_reasons"] = "; ".join(metrics.get("weak_reasons") or [])
        else:
            detail = record.get("error") or (proc.stderr.strip() if proc else "")
            code = f"exit {proc.returncode}: " if proc is not None else ""
            row.update(status="failed", error=f"{code}{detail}"[:2000])
    row["wall_time_s"] = time.perf_counter() - start
    return row


def _done(path: Path) -> set[str]:
    """The cases with a row in ``path``."""
    if not path.is_file():
        return set()
    return set(pd.read_csv(path, usecols=["case_id"], dtype=str)["case_id"])


def _drop_failed(path: Path) -> None:
    """Rewrite ``path`` without its failed rows (they are run again)."""
    rows = pd.read_csv(path, dtype=str, keep_default_na=False)
    kept = rows[rows["status"] == "ok"]
    if len(kept) < len(rows):
        tmp = path.with_suffix(".tmp")
        kept.to_csv(tmp, index=False)
        tmp.replace(path)


def _header(path: Path, columns: list[str]) -> list[str]:
    """The columns to append rows to ``path`` with: ``columns`` for a new table; for a table
    written with other columns (before a metric was added, or by another grid), ``columns``
    then its other columns, the table rewritten so (blanks where its rows lack a column)."""
    if not path.is_file():
        return columns
    old = list(pd.read_csv(path, nrows=0).columns)
    merged = columns + [c for c in old if c not in columns]
    if merged != old:
        rows = pd.read_csv(path, dtype=str, keep_default_na=False)
        tmp = path.with_suffix(".tmp")
        rows.reindex(columns=merged, fill_value="").to_csv(tmp, index=False)
        tmp.replace(path)
    return merged


def _append(path: Path, row: dict[str, Any], columns: list[str]) -> None:
    """Append one row in one write call: an interrupt never leaves half a line."""
    new = not path.is_file()
    text = pd.DataFrame([row]).reindex(columns=columns).to_csv(header=new, index=False)
    with path.open("a", encoding="utf-8") as f:
        f.write(text)


def _metric_columns() -> list[str]:
    """The metrics a case's row holds: every field of :class:`~orchestrator.study.metrics.Metrics`
    but the per-jet dictionaries and the windows (those stay in the case's run.json), with
    ``weak_reasons`` joined into one text, and ``success``."""
    kept = [
        f.name
        for f in dataclasses.fields(Metrics)
        if not str(f.type).startswith("dict") and f.name != "windows"
    ]
    return [*kept, "success"]


def _columns(sweep: Sweep) -> list[str]:
    metrics = _metric_columns()
    return [
        "case_id",
        "variant",
        "scenario",
        "seed",
        *sweep.grid_keys,
        "status",
        "error",
        *metrics,
        "wall_time_s",
    ]


def run_sweep(
    sweep: Sweep,
    out: Path | str,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: bool = False,
    serial: bool = False,
    retry_failed: bool = False,
) -> pd.DataFrame:
    """Run every case not yet in ``out/cases.csv``; return all rows (old and new).

    ``serial`` runs the cases one after the other in this process (the reference the parallel
    run is compared with); otherwise on Dask: the cluster at ``scheduler``, or a
    ``LocalCluster`` of ``workers`` single-threaded processes (default: one per core).
    ``progress`` shows a bar over the cases to run (tqdm, on standard error: cases per second,
    time left, failures so far). ``retry_failed`` runs the failed cases of ``cases.csv`` again
    (their old rows are dropped first), for failures that were the machine's, not the case's.
    """
    out = Path(out)
    table = out / "cases.csv"
    if retry_failed and table.is_file():
        _drop_failed(table)
    todo = [c for c in sweep.cases if c.case_id not in _done(table)]
    check_cases(sweep, todo)  # a typo fails here, once, not in every case after the cluster started
    out.mkdir(parents=True, exist_ok=True)
    columns = _header(table, _columns(sweep))
    bar = tqdm(total=len(todo), unit="case", desc=sweep.name, disable=not progress or None)
    failed = 0

    def record(row: dict[str, Any]) -> None:
        nonlocal failed
        if row["status"] == "interrupted":
            return  # not written: a rerun runs the case again
        _append(table, row, columns)
        failed += row["status"] != "ok"
        bar.set_postfix(failed=failed, refresh=False)
        bar.update()

    try:
        if todo and serial:
            for case in todo:
                record(run_case(case))
        elif todo:
            _run_on_dask(todo, record, scheduler, workers)
    except KeyboardInterrupt:
        done = len(_done(table))
        raise SweepInterrupted(
            f"interrupted: {done} of {len(sweep.cases)} cases are in {table}; "
            "the same command resumes the sweep"
        ) from None
    finally:
        bar.close()
    rows = pd.read_csv(table) if table.is_file() else pd.DataFrame(columns=columns)
    if importlib.util.find_spec("pyarrow") is not None and len(rows):
        rows.to_parquet(out / "cases.parquet", index=False)  # and Parquet when pyarrow is there
    ours = rows["case_id"].astype(str).isin({c.case_id for c in sweep.cases})
    if not ours.all():
        logger.warning(
            "%s: %d row(s) are of other cases (other --set values, or an edited sweep): "
            "left out of the results",
            table,
            int((~ours).sum()),
        )
    return rows[ours].reset_index(drop=True)


def _run_on_dask(
    todo: list[Case],
    record: Callable[[dict[str, Any]], None],
    scheduler: str | None,
    workers: int | None,
) -> None:
    """Submit the cases to the cluster at ``scheduler`` (or a LocalCluster started and shut
    down here) and record each row as its case finishes.

    The files the cases read go to the cluster once, as one shipment
    (:func:`~orchestrator.study.shipping.to_cluster`); each case is given its future."""
    from dask.distributed import as_completed  # noqa: PLC0415

    shipment = shipment_for(
        [c.scenario for c in todo], overrides={c.scenario: c.overrides for c in todo}
    )
    with dask_client(scheduler, workers) as client:
        shipped = to_cluster(client, shipment)
        futures = [
            client.submit(run_case, c, shipment=shipped, pure=False, key=f"case-{c.case_id}")
            for c in todo
        ]
        for future in as_completed(futures):
            record(future.result())


WORKER_WAIT_S = 60.0
"""[s] a cluster given by ``--scheduler`` has to show a worker before the work is sent."""


@contextlib.contextmanager
def dask_client(scheduler: str | None, workers: int | None) -> Iterator[Any]:
    """A Dask client of the cluster at ``scheduler``, or of a ``LocalCluster`` of ``workers``
    single-threaded worker processes (default: one per core) started here and shut down at the
    end."""
    from dask.distributed import Client, LocalCluster  # noqa: PLC0415

    cluster = None
    if scheduler is None:
        # The worker processes ignore SIGINT (inherited): Ctrl-C in a terminal reaches the whole
        # process group, and the cluster is shut down from here, not by tracebacks in each
        # worker. The cases they start still stop at a step boundary (master.Execution.run).
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            cluster = LocalCluster(
                n_workers=workers or os.cpu_count() or 1,
                threads_per_worker=1,
                processes=True,
                dashboard_address=":0",
                silence_logs=logging.WARNING,
            )
        finally:
            signal.signal(signal.SIGINT, previous)
    client = Client(scheduler or cluster)
    try:
        if scheduler is not None:  # a cluster without a worker would take the work silently
            try:
                client.wait_for_workers(1, timeout=WORKER_WAIT_S)
            except TimeoutError:
                raise UsageError(
                    "--scheduler",
                    [(scheduler, f"has no worker after {WORKER_WAIT_S:g} s: start one with "
                      f"`dask worker {scheduler}`")],
                ) from None  # fmt: skip
        yield client
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
