"""Run any OSP case (an ``OspSystemStructure.xml``, optionally with an OSP scenario JSON) in the
suite's own master (:class:`~orchestrator.engine.master.Execution`), as
:func:`~orchestrator.engine.libcosim.run_libcosim` runs it in libcosim.

The master runs libcosim's ``fixedStep`` algorithm as its Jacobi scheme with libcosim's timing
(whole nanoseconds; a slave's outputs passed on when its step ends), FMI 1.0 and 2.0 FMUs
alike, and applies the scenario's ``override`` events
(:func:`~orchestrator.engine.osp_scenario.scenario_events`). A system file without
``<Algorithm>`` is read as it is: the master needs no copy.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from .master import Execution, SimulationError
from .osp_case import OspCaseError, OspRun, read_case, resolve_records
from .osp_scenario import read_scenario, run_duration, scenario_events
from .system import SystemError, read_osp_system

__all__ = ["MASTER", "run_master"]

MASTER = "the suite's master"
"""The engine, in words (:attr:`OspRun.engine`)."""


def run_master(
    system: Path | str,
    duration: float | None = None,
    scenario: Path | str | None = None,
    record: Sequence[str] | None = None,
) -> OspRun:
    """Run the case for ``duration`` seconds (default: the scenario's ``end``).

    ``record`` names ``<simulator>.<variable>`` (default: every Real output of every simulator,
    in the system file's order); the recording has one row at the start and one after every
    macro step.

    Raises
    ------
    OspCaseError
        For a missing or malformed file, an unknown simulator or variable (each named, with what
        exists), a scenario event the master cannot honour, no duration, an algorithm other than
        ``fixedStep``, or an FMU that fails (its instance, time, FMI call and log).
    """
    system = Path(system).resolve()
    scenario_path = Path(scenario).resolve() if scenario is not None else None
    _, step = read_case(system)
    data = read_scenario(scenario_path) if scenario_path is not None else None
    duration = run_duration(duration, data)
    try:
        case = read_osp_system(system)
    except SystemError as err:
        raise OspCaseError(str(err)) from None
    if case.algorithm != "fixedStep":
        raise OspCaseError(
            f"{system}: <Algorithm>{case.algorithm}</Algorithm>: the master runs libcosim's "
            "fixedStep only"
        )
    models = {s.name: {v.name: v for v in s.model.modelVariables} for s in case.simulators}
    wanted = (
        list(record)
        if record
        else [
            f"{sim}.{name}"
            for sim, vs in models.items()
            for name, v in vs.items()
            if v.causality == "output" and v.type == "Real"
        ]
    )
    columns = resolve_records(
        wanted,
        {sim: {name: v.type == "Real" for name, v in vs.items()} for sim, vs in models.items()},
    )
    execution = Execution(case, step, "jacobi", timing="libcosim")
    if data is not None and scenario_path is not None:
        for event in scenario_events(data, case, scenario_path.name):
            execution.add_event(event)
    rows: list[list[float]] = []
    execution.add_observer(_Recorder(columns, rows))
    start = time.perf_counter()
    try:
        execution.run(duration)
    except SimulationError as err:
        raise OspCaseError(f"the master stopped: {err}") from None
    wall = time.perf_counter() - start
    signals = pd.DataFrame(rows, columns=["time", *(f"{sim}.{var}" for sim, var in columns)])
    steps = round(duration / step)
    return OspRun(signals, system, scenario_path, steps * step, step, wall, [], MASTER)


class _Recorder:
    """An observer keeping ``columns`` as rows (time first): one grouped read per simulator,
    made as libcosim's observers see it, when the simulator's step ends (a simulator stepping
    every n-th macro step is read every n-th row, its values held between).

    It reads the FMUs itself rather than watching the connected outputs: the master refreshes a
    watched simulator's outputs after a scenario event, which would feed them on in the same
    step, where libcosim passes on only what the previous step gave.
    """

    def __init__(self, columns: list[tuple[str, str]], rows: list[list[float]]) -> None:
        self.columns, self.rows = columns, rows
        self._read: Callable[[int], list[Any]] | None = None

    def _prepare(self, execution: Execution) -> Callable[[int], list[Any]]:
        names: dict[str, list[str]] = {}
        for sim, var in self.columns:
            names.setdefault(sim, []).append(var)
        groups = [
            (execution.reader(sim, vs), execution.ratio[sim], [0.0] * len(vs))
            for sim, vs in names.items()
        ]
        flat = [(sim, var) for sim, vs in names.items() for var in vs]
        where = [flat.index(c) for c in self.columns]

        def read(k: int) -> list[Any]:
            values: list[Any] = []
            for reader, every, held in groups:
                if k % every == 0:
                    held[:] = reader()
                values += held
            return [values[i] for i in where]

        return read

    def __call__(self, execution: Execution, k: int, t: float) -> None:
        if self._read is None:  # the readers are valid once the slaves exist
            self._read = self._prepare(execution)
        self.rows.append([t, *map(float, self._read(k))])
