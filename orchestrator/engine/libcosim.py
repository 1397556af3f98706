"""Run any OSP case (an ``OspSystemStructure.xml``, optionally with an OSP scenario JSON) in OSP's
libcosim through libcosimpy, recording chosen variables at every macro step.

libcosim 0.11 refuses a system file without ``<Algorithm>fixedStep</Algorithm>``, which many
published cases lack (OSP's own dp-ship demo among them): :func:`run_libcosim` then runs a copy
with the element added after ``<BaseStepSize>``, in a temporary folder beside links to the
case's files, and says so in :attr:`~.osp_case.OspRun.notes`; the case's own file is never changed.

Knows nothing of what the FMUs compute: variables are named ``<simulator>.<variable>``, as in
the system file and the FMUs' model descriptions (FMI 1.0 or 2.0: libcosim reads both).
"""

from __future__ import annotations

import os
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pandas as pd
from lxml import etree

from .osp_case import OspCaseError, OspRun, read_case, resolve_records
from .osp_scenario import read_scenario, run_duration, scenario_problems
from .system import OSP_NS

__all__ = ["NS_PER_S", "LibcosimError", "run_libcosim"]

NS_PER_S = 1_000_000_000
_Q = f"{{{OSP_NS}}}"


class LibcosimError(OspCaseError):
    """The case cannot be run in libcosim as asked (libcosim missing, or refusing the case)."""


def _with_fixed_step(system: Path, root: Any, work: Path) -> Path:
    """A copy of ``system`` with ``<Algorithm>fixedStep</Algorithm>``, in ``work``, beside links
    to every other file of the case's folder (the FMUs, their OSP model descriptions)."""
    for entry in system.parent.iterdir():
        if entry.name != system.name:
            os.symlink(entry.resolve(), work / entry.name)
    algorithm = etree.Element(f"{_Q}Algorithm")
    algorithm.text = "fixedStep"
    base = root.find(f"{_Q}BaseStepSize")
    base.addnext(algorithm)
    algorithm.tail = base.tail
    copy = work / system.name
    etree.ElementTree(root).write(str(copy), xml_declaration=True, encoding="UTF-8")
    return copy


def run_libcosim(
    system: Path | str,
    duration: float | None = None,
    scenario: Path | str | None = None,
    record: Sequence[str] | None = None,
) -> OspRun:
    """Run the case for ``duration`` seconds (default: the scenario's ``end``).

    ``record`` names ``<simulator>.<variable>`` (default: every output of every simulator);
    the recording has one row at the start and one after every macro step.

    Raises
    ------
    LibcosimError
        Without libcosimpy, for a missing or malformed file, an unknown simulator or variable
        (each named, with what exists), no duration, or a step libcosim refuses.
    """
    try:
        from libcosimpy.CosimEnums import CosimVariableCausality, CosimVariableType  # noqa: PLC0415
        from libcosimpy.CosimExecution import CosimExecution  # noqa: PLC0415
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level  # noqa: PLC0415
        from libcosimpy.CosimManipulator import CosimManipulator  # noqa: PLC0415
        from libcosimpy.CosimObserver import CosimObserver  # noqa: PLC0415
    except ImportError:
        raise LibcosimError(
            "libcosim is not installed: pip install libcosimpy (the project's [osp] extra)"
        ) from None

    system = Path(system).resolve()
    scenario_path = Path(scenario).resolve() if scenario is not None else None
    root, step = read_case(system)
    events = read_scenario(scenario_path) if scenario_path is not None else None
    duration = run_duration(duration, events)
    notes: list[str] = []
    with tempfile.TemporaryDirectory(prefix="vereniki_osp_") as tmp:
        config = system
        if root.find(f"{_Q}Algorithm") is None:
            config = _with_fixed_step(system, root, Path(tmp))
            notes.append(
                f"{system.name} has no <Algorithm>: ran a copy with "
                "<Algorithm>fixedStep</Algorithm> (libcosim 0.11 needs it)"
            )
        log_output_level(CosimLogLevel.ERROR)
        try:
            execution = CosimExecution.from_osp_config_file(str(config))
        except AssertionError as err:  # libcosimpy's way of saying libcosim refused the file
            raise LibcosimError(f"{system}: libcosim cannot load it: {err}") from None
        slaves = {s.name.decode(): s.index for s in execution.slave_infos()}
        variables = {
            name: {v.name.decode(): v for v in execution.slave_variables(index)}
            for name, index in slaves.items()
        }
        wanted = (
            list(record)
            if record
            else [
                f"{name}.{var}"
                for name, vs in variables.items()
                for var, v in vs.items()
                if v.causality == CosimVariableCausality.OUTPUT.value and v.type == 0
            ]
        )
        columns = resolve_records(
            wanted,
            {sim: {name: v.type == 0 for name, v in vs.items()} for sim, vs in variables.items()},
        )
        observer = CosimObserver.create_last_value()
        execution.add_observer(observer)
        if scenario_path is not None and events is not None:
            problems = scenario_problems(events, variables)
            if problems:
                raise OspCaseError(f"{scenario_path.name}: " + "; ".join(problems))
            manager = CosimManipulator.create_scenario_manager()
            execution.add_manipulator(manager)
            if not execution.load_scenario(manager, str(scenario_path)):
                raise LibcosimError(f"{scenario_path}: libcosim refused the scenario")
        readers = [(slaves[sim], variables[sim][var].reference) for sim, var in columns]
        # libcosim initializes in its first step: before it, the last values are all 0. The
        # values after initialization are the first samples of a time series, read after it.
        initial = CosimObserver.create_time_series()
        execution.add_observer(initial)
        pending = set(readers)
        for index, ref in pending:
            initial.start_time_series(index, ref, CosimVariableType.REAL)
        steps = round(duration / step)
        rows: list[list[float]] = []
        start = time.perf_counter()
        for k in range(steps + 1):
            if k and not execution.step(1):
                raise LibcosimError(f"libcosim failed at step {k} (t = {k * step:g} s)")
            if k and pending:
                _initial_values(initial, pending, readers, rows[0], k, CosimVariableType.REAL)
            now = execution.status().current_time / NS_PER_S
            rows.append(
                [now, *(observer.last_real_values(index, [ref])[0] for index, ref in readers)]
            )
        wall = time.perf_counter() - start
    names = ["time", *(f"{sim}.{var}" for sim, var in columns)]
    signals = pd.DataFrame(rows, columns=names)
    return OspRun(signals, system, scenario_path, steps * step, step, wall, notes, "libcosim")


def _initial_values(
    series: Any,
    pending: set[tuple[int, int]],
    readers: list[tuple[int, int]],
    row: list[float],
    k: int,
    real: Any,
) -> None:
    """Put in ``row`` the value after initialization (the sample of step 0) of each pending
    (slave, reference) the time series now shows, after macro step ``k``, and stop observing
    it. libcosimpy shows a slave's first sample only once the slave has stepped (one stepping
    every n-th macro step: after n), and never for a request of one sample."""
    for key in list(pending):
        _, steps, values = series.time_series_real_samples(*key, 0, k + 1)
        if steps and steps[0] == 0:
            for column, reader in enumerate(readers, 1):
                if reader == key:
                    row[column] = values[0]
            series.stop_time_series(*key, real)
            pending.discard(key)
