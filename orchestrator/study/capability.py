"""The DP capability analysis: the strongest sea Vereniki holds, per direction and failure case.

The deliverable of DNV-ST-0111 and IMCA M 140, a polar plot of the limiting environment against
the direction it comes from, intact and after single failures, at two levels:

- **static** (level 1/2-like): the largest mean wind speed U whose mean environmental load the
  available jets can balance. It is the model's own analysis, run as the ``fmus`` package's
  tool (``python -m fmus.capability --json``: an exact convex problem per speed, bisection on U);
  the orchestrator never imports ``fmus``.
- **time domain** (level 3): for each direction and case, bisection on U between 0 and the
  static limit, to ``resolution`` (:class:`Bisection`: the first trial at 80 % of the static
  limit). Each trial is an ordinary scenario run, written as a scenario
  file (``trials/<id>.toml``, rerun alone with ``vereniki-cosim run FILE --set plant.seed=S``):
  the controller's base scenario (:data:`CONTROLLERS`) from the target at rest, the whole sea
  from the plant's ``sea_state`` (wind speed U, from the direction), the failed jet lost from
  t = 0, a settling time and then an assessment window. A trial **holds** when every seed keeps
  the distance within R and the heading within ±10° for the whole window.

One environment number, U, sets the sea (the plant's ``sea_state``): the wind at U, the wave
drift with the WMO wave height squared, the current at its site value (``plant.current.speed``),
all from one direction; the platform holds heading 0, so a direction is relative to the bow.

Trials run on Dask like the sweeps' cases (:func:`~.sweep.run_case`, the FMUs shipped to the
workers); the bisections advance as trials finish. Every trial's row is appended to
``capability.csv`` as it finishes: an interrupted analysis resumes where it stopped (the trial
ids are hashes of the trial scenarios, so changed options run their own trials).
"""

from __future__ import annotations

import contextlib
import copy
import datetime
import hashlib
import json
import math
import subprocess
import sys
import tempfile
import time
from collections import deque
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import pandas as pd
import tomli_w
from tqdm import tqdm

from ..engine.scenario import (
    BUILTIN_PREFIX,
    DEFAULT_SYSTEM,
    ScenarioError,
    UsageError,
    apply_overrides,
    builtin_scenarios,
    load_scenario,
    system_file,
)
from .shipping import shipment_for, to_cluster
from .sweep import Case, SweepInterrupted, dask_client, run_case

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = [
    "CONTROLLERS",
    "FAILURE_CASES",
    "Bisection",
    "CapabilityOptions",
    "CapabilityResult",
    "StaticCapability",
    "beaufort_number",
    "run_capability",
    "static_capability",
    "trial_scenario",
]

CONTROLLERS: dict[str, str] = {
    "backstepping": "station-keeping",
    "case-a": "paper-a",
    "case-b": "paper-b",
    "pid": "paper-pid",
    "mpc": "paper-mpc",
}
"""The controllers a capability analysis can use: name → the built-in scenario whose system and
controller and allocator settings each trial takes. ``backstepping`` (the default) is the tuned
case A with the EKF, bias feed-forward and TUL of ``station-keeping``; ``case-a`` and ``case-b``
the paper's gains; ``pid`` and ``mpc`` the comparison controllers."""

FAILURE_CASES = ("intact", "A", "B", "C")
"""The failure cases: all jets, or one jet lost from the start of every trial."""

WORST = "worst"
"""In a list of failure cases: the single jet loss with the lowest static limit."""


@dataclass(frozen=True)
class CapabilityOptions:
    """What a capability analysis computes (the CLI's options; :meth:`problems` checks them).

    The defaults are the quick analysis: 12 directions, intact and the worst single failure, one
    seed, 200 s to settle and a 300 s window. :meth:`full` is the documented full analysis.
    """

    controller: str = "backstepping"
    directions: int = 12
    failures: tuple[str, ...] = ("intact", WORST)
    seeds: tuple[int, ...] = (1,)
    settle: float = 200.0  # [s] from the start to the assessment window
    window: float = 300.0  # [s] the assessment window, to the end of the run
    resolution: float = 0.25  # [m/s] of the time-domain bisection
    radius: float = 5.0  # [m] the circle every seed must stay in
    record_interval: float = 0.5  # [s] of the trials' recording (the window's samples)
    overrides: Mapping[str, Any] = field(default_factory=dict)
    """``instance.variable`` → value for every trial (the CLI's ``--set``), over the base
    scenario's; ``plant.*`` values reach the static analysis too."""
    static_only: bool = False

    @classmethod
    def full(cls, **changes: Any) -> CapabilityOptions:
        """The full analysis: 36 directions, every case, seeds 1-3, a 600 s window."""
        base = cls(directions=36, failures=FAILURE_CASES, seeds=(1, 2, 3), window=600.0)
        return replace(base, **changes)

    @property
    def duration(self) -> float:
        """[s] of every trial: settling, then the window."""
        return self.settle + self.window

    @property
    def directions_deg(self) -> list[float]:
        return [round(360.0 * k / self.directions, 9) for k in range(self.directions)]

    def problems(self) -> list[tuple[str, str]]:
        """Every mistake in the options, as (option, message) pairs."""
        found: list[tuple[str, str]] = []
        if self.controller not in CONTROLLERS:
            found.append(
                ("--controller", f"unknown {self.controller!r}: one of {_list(CONTROLLERS)}")
            )
        if not self.directions > 0:
            found.append(("--directions", f"must be a whole number > 0, not {self.directions}"))
        known = (*FAILURE_CASES, WORST)
        for case in self.failures:
            if case not in known:
                found.append(("--failures", f"unknown case {case!r}: one of {_list(known)}"))
        if not self.failures:
            found.append(("--failures", "give at least one case"))
        if not self.seeds:
            found.append(("--seeds", "give at least one seed"))
        if not self.resolution > 0:
            found.append(("--resolution", f"must be > 0 [m/s], not {self.resolution:g}"))
        if not self.settle >= 0:
            found.append(("--settle", f"must be >= 0 [s], not {self.settle:g}"))
        if not self.window > 0:
            found.append(("--window", f"must be > 0 [s], not {self.window:g}"))
        if not self.radius > 0:
            found.append(("--radius", f"must be > 0 [m], not {self.radius:g}"))
        return found


def _list(names: Any) -> str:
    return ", ".join(str(n) for n in names)


def beaufort_number(wind_speed: float, table: Sequence[Mapping[str, float]]) -> int:
    """The Beaufort number of a mean wind speed: the first class whose upper bound it does not
    exceed (``table`` as the static tool gives it, ascending)."""
    for row in table:
        if wind_speed <= row["wind_upper"] + 1e-9:
            return int(row["number"])
    return int(table[-1]["number"])


@dataclass(frozen=True)
class StaticCapability:
    """The static tool's answer (``python -m fmus.capability --json``)."""

    limits: pd.DataFrame
    """One row per direction and case: ``from_deg``, ``case``, ``wind_speed`` [m/s],
    ``utilisation`` (the largest ‖f_i‖/J_max there), ``thrust_A`` … [N]."""
    current_speed: float  # [m/s]
    thrust_max: float  # [N]
    drift_mean: float  # [N] at the reference wave height, 1 m
    beaufort: tuple[dict[str, float], ...]
    jets: dict[str, tuple[float, float]]  # jet → (x, y) in {B} [m]
    tolerance: float  # [m/s]
    wall_time_s: float

    def limit(self, case: str, from_deg: float) -> float:
        rows = self.limits
        hit = rows[(rows["case"] == case) & ((rows["from_deg"] - from_deg).abs() < 1e-6)]
        return float(hit["wind_speed"].iloc[0])

    def worst_failure(self) -> tuple[str, float, float]:
        """(jet lost, direction [deg], limit [m/s]) of the lowest single-failure limit."""
        failures = self.limits[self.limits["case"] != "intact"]
        row = failures.loc[failures["wind_speed"].idxmin()]
        return str(row["case"]), float(row["from_deg"]), float(row["wind_speed"])


def static_capability(directions: int, plant: Mapping[str, Any] | None = None) -> StaticCapability:
    """The static limits of every case in ``directions`` directions, for the plant whose
    parameters ``plant`` sets (flat FMU names), by the ``fmus`` package's tool in a subprocess.

    Raises :class:`ScenarioError` with the tool's message when it refuses the parameters.
    """
    cmd = [sys.executable, "-m", "fmus.capability", "--json", "--directions", str(directions)]
    for name, value in (plant or {}).items():
        cmd += ["--set", f"{name}={json.dumps(value)}"]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        lines = [line for line in proc.stderr.strip().splitlines() if line.strip()]
        message = lines[-1].split("error: ", 1)[-1] if lines else f"exit {proc.returncode}"
        raise UsageError("capability, static analysis", [("", message)])
    data = json.loads(proc.stdout)
    rows = []
    for row in data["limits"]:
        rows.append(
            {
                "from_deg": row["from_deg"],
                "case": row["case"],
                "wind_speed": row["wind_speed"],
                "utilisation": row["utilisation"],
                **{f"thrust_{jet}": value for jet, value in row["thrust"].items()},
            }
        )
    return StaticCapability(
        limits=pd.DataFrame(rows),
        current_speed=float(data["current_speed"]),
        thrust_max=float(data["thrust_max"]),
        drift_mean=float(data["drift_mean"]),
        beaufort=tuple(data["beaufort"]),
        jets={jet: (xy[0], xy[1]) for jet, xy in data["jets"].items()},
        tolerance=float(data["tolerance"]),
        wall_time_s=float(data["wall_time_s"]),
    )


def _base(options: CapabilityOptions) -> tuple[dict[str, Any], Path]:
    """The controller's base scenario as TOML data, and its file."""
    path = builtin_scenarios()[CONTROLLERS[options.controller]]
    return tomllib.loads(path.read_text()), path


def _plant_values(options: CapabilityOptions) -> dict[str, Any]:
    """The plant parameters of the trials that the static analysis must share: the base
    scenario's and the ``--set`` ones (the start pose, the seed, the sea and the failed jet
    aside: the static analysis sets those itself)."""
    data, _ = _base(options)
    values = dict(data.get("parameters", {}).get("plant", {}))
    values.update(
        {k.split(".", 1)[1]: v for k, v in options.overrides.items() if k.startswith("plant.")}
    )
    skipped = ("initial.", "sea_state.", "jet_fail_time.")
    return {k: v for k, v in values.items() if not k.startswith(skipped) and k != "seed"}


def trial_scenario(
    options: CapabilityOptions, from_deg: float, case: str, wind_speed: float
) -> dict[str, Any]:
    """The scenario (TOML data) of one trial: the controller's base scenario from the target at
    rest, the whole sea at ``wind_speed`` from ``from_deg``, ``case``'s jet lost from t = 0, run
    for settling plus the window, assessed over the window; the ``--set`` values on top."""
    data, path = _base(options)
    data = copy.deepcopy(data)
    system = system_file(data.get("system", "default"), path.parent).resolve()
    if system != DEFAULT_SYSTEM.resolve():  # a built-in system: named so, on any machine
        data["system"] = f"{BUILTIN_PREFIX}{system.relative_to(DEFAULT_SYSTEM.parent.resolve())}"
    target = data.get("target", {})
    data["target"] = {**target, "radius": options.radius}
    data["title"] = (
        f"Capability trial: {options.controller}, sea from {from_deg:g} deg, {case}, "
        f"U = {wind_speed:.3f} m/s"
    )
    data["duration"] = options.duration
    data["record"] = {"interval": options.record_interval}
    data.pop("windows", None)
    data.pop("events", None)
    data["windows"] = [{"name": "assessment", "start": options.settle, "end": options.duration}]
    parameters = data.setdefault("parameters", {})
    plant = parameters.setdefault("plant", {})
    plant.update(
        {
            "initial.x": float(target.get("x", 0.0)),
            "initial.y": float(target.get("y", 0.0)),
            "initial.psi": float(target.get("psi", 0.0)),
            "initial.u": 0.0,
            "initial.v": 0.0,
            "initial.r": 0.0,
            "sea_state.enabled": True,
            "sea_state.wind_speed": round(wind_speed, 6),
            "sea_state.from_direction": math.radians(from_deg),
        }
    )
    if case != "intact":
        plant[f"jet_fail_time.{case}"] = 0.0
    fixed = ("duration", "seed")  # the trial's length is the analysis'; each case sets its seed
    apply_overrides(data, {k: v for k, v in options.overrides.items() if k not in fixed})
    data.pop("seed", None)
    return data


def _trial_id(data: Mapping[str, Any]) -> str:
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]


class Bisection:
    """The bisection of one direction and case on the wind speed, in [0, static limit].

    The first trial is at ``first`` × the static limit (0.8: a well-tuned DP system holds most
    of its static capability, so the first trial usually shrinks the bracket to a fifth of it,
    two trials fewer than a first trial at the midpoint); then each trial halves the bracket.
    The first trial's place changes the number of trials, never the answer's precision. The
    held speeds only rise and the failed ones only fall: the limit is the highest speed that
    held (0 if none did), within ``resolution`` of the lowest that did not (or of the static
    limit, which no trial exceeds).
    """

    def __init__(self, static: float, resolution: float, first: float = 0.8) -> None:
        self.low = 0.0
        self.high = max(static, 0.0)
        self.resolution = resolution
        self.first = first
        self.trials: list[tuple[float, bool]] = []

    def next_speed(self) -> float | None:
        """The next speed to try, or None when the bracket is within the resolution."""
        if self.high - self.low <= self.resolution:
            return None
        if not self.trials:
            return round(self.first * self.high, 6)
        return round(0.5 * (self.low + self.high), 6)

    def record(self, speed: float, held: bool) -> None:
        self.trials.append((speed, held))
        if held:
            self.low = max(self.low, speed)
        else:
            self.high = min(self.high, speed)

    @property
    def limit(self) -> float:
        return self.low

    @property
    def lowest_failed(self) -> float | None:
        failed = [speed for speed, held in self.trials if not held]
        return min(failed) if failed else None


_COLUMNS = [
    "case_id",
    "trial",
    "direction_deg",
    "failure",
    "wind_speed",
    "beaufort",
    "seed",
    "status",
    "error",
    "held",
    "max_distance_m",
    "max_heading_error_deg",
    "saturated_fraction_max",
    "wall_time_s",
    "scenario_file",
]


def _trial_row(
    row: Mapping[str, Any], trial: str, where: tuple[float, str], speed: float, bf: int, file: Path
) -> dict[str, Any]:
    """A trial's row of capability.csv from the case's row (:func:`~.sweep.run_case`)."""
    out: dict[str, Any] = {
        "case_id": row["case_id"],
        "trial": trial,
        "direction_deg": where[0],
        "failure": where[1],
        "wind_speed": speed,
        "beaufort": bf,
        "seed": row["seed"],
        "status": row["status"],
        "error": row.get("error", ""),
        "held": False,
        "wall_time_s": row.get("wall_time_s"),
        "scenario_file": str(file),
    }
    windows = row.get("windows") or []
    if row["status"] == "ok" and windows:
        window = windows[0]
        out.update(
            held=bool(window["held"]),
            max_distance_m=window["max_distance_m"],
            max_heading_error_deg=window["max_heading_error_deg"],
        )
    elif row["status"] == "ok":
        out.update(status="failed", error="the run assessed no window")
    at_limit = row.get("time_at_limit") or {}
    if at_limit:
        out["saturated_fraction_max"] = max(at_limit.values())
    return out


def _read_rows(path: Path) -> dict[str, dict[str, Any]]:
    if not path.is_file():
        return {}
    rows = pd.read_csv(path, keep_default_na=False, dtype={"case_id": str, "trial": str})
    rows["held"] = rows["held"].astype(str).str.lower().isin(("true", "1", "1.0"))
    return {str(r["case_id"]): r for r in rows.to_dict("records")}


def _append(path: Path, row: Mapping[str, Any]) -> None:
    new = not path.is_file()
    text = pd.DataFrame([row]).reindex(columns=_COLUMNS).to_csv(header=new, index=False)
    with path.open("a", encoding="utf-8") as f:
        f.write(text)


@dataclass(frozen=True)
class CapabilityResult:
    """The analysis: per direction and case, the static and the time-domain limits."""

    options: CapabilityOptions
    static: StaticCapability
    failures: tuple[str, ...]  # the cases analysed ("worst" resolved)
    limits: pd.DataFrame
    """Per direction and case: ``direction_deg``, ``failure``, ``static_wind_speed``,
    ``static_utilisation``, ``static_beaufort``, ``wind_speed`` (the time-domain limit; NaN
    with ``static_only``), ``beaufort``, ``lowest_failed`` and ``trials``."""
    trials: pd.DataFrame  # the rows of capability.csv of this analysis
    wall_time_s: float
    """[s] of this call (a resumed analysis: of what it still had to run)."""
    out: Path
    ran: int = 0  # the trials run by this call (the others were in capability.csv)
    files: tuple[Path, ...] = ()


class _Pool:
    """Trials run as they are submitted: in this process one after the other (``serial``), or
    on a Dask cluster; :meth:`results` yields the rows as they finish, submissions included."""

    def __init__(self, client: Any | None, shipment: Any | None) -> None:
        self.client, self.shipment = client, shipment
        self.queue: deque[Case] = deque()
        self.running: Any = None
        if client is not None:
            from dask.distributed import as_completed  # noqa: PLC0415

            self.running = as_completed([], with_results=False)

    def submit(self, case: Case) -> None:
        if self.client is None:
            self.queue.append(case)
        else:
            future = self.client.submit(
                run_case, case, shipment=self.shipment, pure=False, key=f"trial-{case.case_id}"
            )
            self.running.add(future)

    def results(self) -> Iterator[dict[str, Any]]:
        if self.client is None:
            while self.queue:
                yield run_case(self.queue.popleft())
        else:
            for future in self.running:
                yield future.result()


class _Trials:
    """The bisections' trials: each bisection taken as far as ``capability.csv`` goes, its next
    trial submitted to the pool, each finished row appended and fed back to its bisection."""

    def __init__(
        self,
        options: CapabilityOptions,
        bisections: dict[tuple[float, str], Bisection],
        out: Path,
        beaufort: Sequence[Mapping[str, float]],
        progress: bool,
    ) -> None:
        self.options, self.bisections, self.beaufort = options, bisections, beaufort
        self.table = out / "capability.csv"
        self.folder = out / "trials"
        self.folder.mkdir(exist_ok=True)
        self.done = _read_rows(self.table)
        self.ours: list[str] = []  # the case ids of this analysis, in the order asked
        self.waiting: dict[str, tuple[tuple[float, str], float, Path, set[int]]] = {}
        self.ran = 0
        self.bar = tqdm(unit="trial", desc="capability", disable=not progress or None, total=0)

    def run(self, pool: _Pool) -> None:
        for where in self.bisections:
            self.advance(where, pool)
        for row in pool.results():
            if row["status"] == "interrupted":  # Ctrl-C reached the trial: not a result
                raise KeyboardInterrupt
            trial = row["case_id"].rsplit("-s", 1)[0]
            where, speed, file, missing = self.waiting[trial]
            bf = beaufort_number(speed, self.beaufort)
            result = _trial_row(row, trial, where, speed, bf, file)
            _append(self.table, result)
            self.done[result["case_id"]] = result
            self.ran += 1
            self.bar.update()
            missing.discard(int(row["seed"]))
            if not missing:
                del self.waiting[trial]
                self.bisections[where].record(speed, self.held(trial))
                self.advance(where, pool)

    def held(self, trial: str) -> bool:
        """Every seed of ``trial`` held."""
        return all(bool(self.done[f"{trial}-s{s}"]["held"]) for s in self.options.seeds)

    def advance(self, where: tuple[float, str], pool: _Pool) -> None:
        """Take the bisection at ``where`` as far as the recorded trials go; submit the next
        trial's missing seeds (its scenario file written for a rerun, its text in each case)."""
        bisection = self.bisections[where]
        while (speed := bisection.next_speed()) is not None:
            data = trial_scenario(self.options, where[0], where[1], speed)
            trial = _trial_id(data)
            file = self.folder / f"{trial}.toml"
            text = tomli_w.dumps(data)
            if not file.is_file():
                file.write_text(text)
            ids = {seed: f"{trial}-s{seed}" for seed in self.options.seeds}
            self.ours.extend(ids.values())
            missing = {s for s, case_id in ids.items() if case_id not in self.done}
            if missing:
                self.waiting[trial] = (where, speed, file, missing)
                self.bar.total += len(missing)
                self.bar.refresh()
                for seed in sorted(missing):
                    pool.submit(
                        Case(ids[seed], where[1], str(file), {"seed": seed}, {}, seed, text)
                    )
                return
            bisection.record(speed, self.held(trial))

    def rows(self) -> list[dict[str, Any]]:
        return [self.done[c] for c in dict.fromkeys(self.ours) if c in self.done]


def run_capability(
    options: CapabilityOptions,
    out: Path | str,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: bool = False,
    serial: bool = False,
) -> CapabilityResult:
    """Run the analysis into ``out`` (capability.csv, limits.csv, capability.png, report.md,
    trials/); trials already in ``out/capability.csv`` are not run again.

    Raises :class:`ScenarioError` listing every problem of the options (or of the trials'
    scenarios, checked through the scenario loader before anything runs).
    """
    started = time.perf_counter()
    problems = options.problems()
    if problems:
        raise UsageError("capability options", problems)
    out = Path(out)
    _check_trial(trial_scenario(options, options.directions_deg[0], "A", 1.0))
    static = static_capability(options.directions, _plant_values(options))
    worst = static.worst_failure()[0]
    failures = tuple(dict.fromkeys(worst if c == WORST else c for c in options.failures))
    out.mkdir(parents=True, exist_ok=True)
    bisections = {
        (d, f): Bisection(static.limit(f, d), options.resolution)
        for f in failures
        for d in options.directions_deg
    }
    trials = _Trials(options, bisections, out, static.beaufort, progress)
    try:
        if not options.static_only:
            cluster = contextlib.nullcontext() if serial else dask_client(scheduler, workers)
            with cluster as client:
                shipment = None
                if client is not None:  # the FMUs once, keyed by content; each trial its text
                    shipment = to_cluster(client, shipment_for([CONTROLLERS[options.controller]]))
                trials.run(_Pool(client, shipment))
    except KeyboardInterrupt:
        raise SweepInterrupted(
            f"interrupted: the finished trials are in {trials.table}; the same command resumes "
            "the analysis"
        ) from None
    finally:
        trials.bar.close()
    limits = _limits(static, bisections, failures, options)
    rows = pd.DataFrame(trials.rows(), columns=_COLUMNS)
    result = CapabilityResult(
        options, static, failures, limits, rows, time.perf_counter() - started, out, trials.ran
    )
    return _write(result)


def _check_trial(data: dict[str, Any]) -> None:
    """Put a trial's scenario through the loader before anything runs (a ``--set`` mistake, an
    FMU not built): one :class:`ScenarioError` with every problem."""
    with tempfile.TemporaryDirectory(prefix="vereniki_trial_") as tmp:
        probe = Path(tmp) / "trial.toml"
        probe.write_text(tomli_w.dumps(data))
        try:
            load_scenario(probe)
        except ScenarioError as err:
            raise UsageError("capability, a trial's scenario", err.problems) from None


def _limits(
    static: StaticCapability,
    bisections: Mapping[tuple[float, str], Bisection],
    failures: Sequence[str],
    options: CapabilityOptions,
) -> pd.DataFrame:
    rows = []
    for f in failures:
        for d in options.directions_deg:
            s = static.limits
            hit = s[(s["case"] == f) & ((s["from_deg"] - d).abs() < 1e-6)].iloc[0]
            b = bisections[(d, f)]
            rows.append(
                {
                    "direction_deg": d,
                    "failure": f,
                    "static_wind_speed": float(hit["wind_speed"]),
                    "static_utilisation": float(hit["utilisation"]),
                    "static_beaufort": beaufort_number(float(hit["wind_speed"]), static.beaufort),
                    "wind_speed": math.nan if options.static_only else b.limit,
                    "beaufort": None
                    if options.static_only
                    else beaufort_number(b.limit, static.beaufort),
                    "lowest_failed": b.lowest_failed,
                    "trials": len(b.trials),
                }
            )
    return pd.DataFrame(rows)


def _write(result: CapabilityResult) -> CapabilityResult:
    from .capability_plot import plot_capability  # noqa: PLC0415 - matplotlib when plotting
    from .capability_report import write_report  # noqa: PLC0415

    out = result.out
    limits = out / "limits.csv"
    result.limits.to_csv(limits, index=False)
    result.static.limits.to_csv(out / "static.csv", index=False)
    figure = plot_capability(result, out / "capability.png")
    report = write_report(result, out / "report.md", written=_now())
    return replace(result, files=(out / "capability.csv", limits, figure, report))


def _now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
