"""A scenario's whole system as one FMI co-simulation FMU, for tools that import a single FMU.

``vereniki-cosim export SCENARIO DIR --container`` writes, beside the exported FMUs:

- ``vereniki-container.json``: fmu-manipulation-toolbox's description of the container: the
  system's FMUs, its connections (``link``), the scenario's start values (``start``: the
  toolbox's SSP reader ignores ParameterBindings, so they travel in the JSON) and the exposed
  outputs (``output``), at the scenario's step;
- ``vereniki.fmu``: the container built from it by ``fmucontainer`` (FMI 2.0 by default, or 3.0).

The container steps its FMUs side by side, exchanges the values after each step and passes the
initial outputs around the loop in initialization mode, as the suite's Jacobi master does: the
same trajectory (``docs/interop.md``). Timed events of a scenario have no place in a container
and are not carried.
"""

from __future__ import annotations

import json
import logging
from collections import Counter
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from .scenario import Scenario, start_values

__all__ = [
    "CONTAINER_JSON",
    "CONTAINER_NAME",
    "ContainerError",
    "build_container",
    "container_description",
    "exposed_names",
]

CONTAINER_NAME = "vereniki.fmu"
CONTAINER_JSON = "vereniki-container.json"


class ContainerError(RuntimeError):
    """The container cannot be described or built from this system."""


def exposed_names(expose: list[tuple[str, str]]) -> list[str]:
    """The container's name of each exposed output: the variable's name, or
    ``instance.variable`` where two instances expose the same variable."""
    count = Counter(var for _, var in expose)
    return [var if count[var] == 1 else f"{inst}.{var}" for inst, var in expose]


def container_description(scenario: Scenario, expose: Iterable[tuple[str, str]]) -> dict[str, Any]:
    """fmu-manipulation-toolbox's JSON description of ``scenario`` as one container.

    ``expose`` names the (instance, output) pairs the container offers as its own outputs.
    Raises :class:`ContainerError` for an unknown instance or variable, an exposed variable
    that is not an output, or two instances of one FMU file (the toolbox names an embedded FMU
    by its file).
    """
    system = scenario.system
    fmu_of = {sim.name: sim.source.name for sim in system.simulators}
    shared = [f for f, n in Counter(fmu_of.values()).items() if n > 1]
    if shared:
        raise ContainerError(f"one FMU file for several instances: {', '.join(shared)}")
    pairs = list(expose)
    problems = []
    for inst, var in pairs:
        if inst not in fmu_of:
            problems.append(f"{inst}.{var}: no instance {inst} (instances: {', '.join(fmu_of)})")
            continue
        causality = {v.name: v.causality for v in system.simulator(inst).model.modelVariables}
        if causality.get(var) != "output":
            problems.append(f"{inst}.{var}: not an output of {fmu_of[inst]}")
    if problems:
        raise ContainerError("cannot expose " + "; ".join(problems))
    values = start_values(scenario)
    start = [
        [fmu_of[sim.name], var, value]
        for sim in system.simulators
        for var, value in {**sim.initial_values, **values.get(sim.name, {})}.items()
    ]
    return {
        "name": CONTAINER_NAME,
        "step_size": scenario.step,
        "auto_link": False,
        "auto_input": False,
        "auto_output": False,
        "fmu": list(fmu_of.values()),
        "link": [
            [fmu_of[c.source[0]], c.source[1], fmu_of[c.target[0]], c.target[1]]
            for c in system.connections
        ],
        "output": [
            [fmu_of[inst], var, name]
            for (inst, var), name in zip(pairs, exposed_names(pairs), strict=True)
        ],
        "start": start,
    }


@contextmanager
def _quiet_toolbox() -> Iterator[list[str]]:
    """The toolbox's log above INFO (its per-port notes are noise here), collected."""
    logger = logging.getLogger("fmu_manipulation_toolbox")
    found: list[str] = []

    class _Collect(logging.Handler):
        def emit(self, record: logging.LogRecord) -> None:
            if record.levelno >= logging.ERROR:
                found.append(record.getMessage())

    handler, saved = _Collect(), (logger.handlers[:], logger.level, logger.propagate)
    logger.handlers[:] = [handler]
    logger.setLevel(logging.ERROR)
    logger.propagate = False
    try:
        yield found
    finally:
        logger.handlers[:], level, logger.propagate = saved[0], saved[1], saved[2]
        logger.setLevel(level)


def build_container(
    scenario: Scenario, folder: Path, expose: Iterable[tuple[str, str]], fmi_version: int = 2
) -> list[Path]:
    """Write :data:`CONTAINER_JSON` and build :data:`CONTAINER_NAME` in ``folder``, which
    already holds the system's FMUs (the export copies them); return both paths."""
    from fmu_manipulation_toolbox.assembly import Assembly  # noqa: PLC0415 - export only

    folder = Path(folder)
    description = folder / CONTAINER_JSON
    description.write_text(json.dumps(container_description(scenario, expose), indent=2) + "\n")
    target = folder / CONTAINER_NAME
    target.unlink(missing_ok=True)
    with _quiet_toolbox() as errors:
        try:
            assembly = Assembly(
                description,
                default_auto_link=False,
                default_auto_input=False,
                default_auto_output=False,
                fmu_directory=folder,
            )
            assembly.make_fmu(fmi_version=fmi_version)
        except Exception as err:  # the toolbox's own errors: reported with what it logged
            raise ContainerError(f"fmucontainer failed: {err}; " + "; ".join(errors)) from err
    if not target.is_file():
        raise ContainerError("fmucontainer wrote no " + CONTAINER_NAME + ": " + "; ".join(errors))
    return [description, target]
