"""An OSP case as both of the ``osp`` command's engines take it: the ``OspSystemStructure.xml``
checked before an engine is asked, the recorded columns resolved (every unknown one named), and
the finished run.

The engines are :func:`orchestrator.engine.libcosim.run_libcosim` (OSP's libcosim) and
:func:`orchestrator.engine.osp_master.run_master` (the suite's master); the scenario JSON both
apply is read in :mod:`orchestrator.engine.osp_scenario`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd
from lxml import etree

from .system import OSP_NS

__all__ = ["OspCaseError", "OspRun", "read_case", "resolve_records"]

_Q = f"{{{OSP_NS}}}"


class OspCaseError(RuntimeError):
    """The case cannot be run as asked: a missing engine, file, simulator or variable."""


@dataclass
class OspRun:
    """A finished run: the recorded signals (``time`` [s] and one column per variable)."""

    signals: pd.DataFrame
    system: Path
    scenario: Path | None
    duration: float
    step: float
    wall_time: float
    notes: list[str] = field(default_factory=list)
    engine: str = "libcosim"
    """Who ran it, in words: "libcosim" or "the suite's master"."""


def read_case(system: Path) -> tuple[Any, float]:
    """The parsed system file and its base step [s]; every missing FMU named."""
    if not system.is_file():
        raise OspCaseError(f"{system}: no such system file")
    try:
        root = etree.parse(str(system)).getroot()
    except etree.XMLSyntaxError as err:
        raise OspCaseError(f"{system}: not valid XML: {err}") from None
    if root.tag != f"{_Q}OspSystemStructure":
        raise OspCaseError(f"{system}: not an OspSystemStructure.xml (root <{root.tag}>)")
    base = root.findtext(f"{_Q}BaseStepSize")
    if base is None:
        raise OspCaseError(f"{system}: no <BaseStepSize>")
    missing = [
        f"simulator {sim.get('name')}: {sim.get('source')} not found beside {system.name}"
        for sim in root.iter(f"{_Q}Simulator")
        if "://" not in (sim.get("source") or "")
        and not (system.parent / (sim.get("source") or "")).is_file()
    ]
    if missing:
        raise OspCaseError(f"{system}: " + "; ".join(missing))
    return root, float(base)


def resolve_records(
    wanted: Sequence[str], reals: dict[str, dict[str, bool]]
) -> list[tuple[str, str]]:
    """(simulator, variable) of each ``<simulator>.<variable>``; every unknown one named.

    ``reals`` is {simulator: {variable: whether it is a Real}}.
    """
    found: list[tuple[str, str]] = []
    problems: list[str] = []
    for item in wanted:
        sim = next(
            (s for s in sorted(reals, key=len, reverse=True) if item.startswith(f"{s}.")), None
        )
        if sim is None:
            problems.append(f"{item}: no simulator (simulators: {', '.join(reals)})")
            continue
        var = item[len(sim) + 1 :]
        real = reals[sim].get(var)
        if real is None:
            problems.append(f"{item}: {sim} has no variable {var}")
        elif not real:
            problems.append(f"{item}: not a Real variable (only Reals are recorded)")
        else:
            found.append((sim, var))
    if problems:
        raise OspCaseError("cannot record " + "; ".join(problems))
    return found
