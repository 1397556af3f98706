"""Standards checks of an FMU file, shared by the build and the export: ``fmpy validate`` and
``fmutool -check`` (fmu-manipulation-toolbox: the FMI causality, variability and initial
tables and the ModelStructure's references, which fmpy does not check)."""

from __future__ import annotations

from pathlib import Path

from fmpy.validation import validate_fmu
from fmu_manipulation_toolbox.assistant.fmutools import check_fmu

__all__ = ["fmpy_validate", "fmu_problems", "fmutool_check"]


def fmpy_validate(fmu: Path) -> list[str]:
    """What ``fmpy validate FMU`` reports (empty: valid)."""
    return [f"fmpy validate: {p}" for p in validate_fmu(str(fmu))]


def fmutool_check(fmu: Path) -> list[str]:
    """What ``fmutool -input FMU -check`` reports as errors or warnings (empty: compliant)."""
    report = check_fmu(Path(fmu))
    found = [
        f"fmutool -check: {group['message']}"
        + (f" ({group['count']} times)" if group.get("count", 1) > 1 else "")
        for kind in ("errors", "warnings")
        for group in report[kind]
    ]
    if not report["compliant"] and not found:
        found.append("fmutool -check: not compliant with the FMI schema")
    return found


def fmu_problems(fmu: Path) -> list[str]:
    """Both checks."""
    return fmpy_validate(fmu) + fmutool_check(fmu)
