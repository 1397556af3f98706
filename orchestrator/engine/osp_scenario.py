"""OSP's scenario JSON (libcosim's scenario format): read, checked against the system, and
turned into the master's :class:`~orchestrator.engine.master.Event`\\ s.

A scenario is ``{"description", "defaults": {"model", "action"}, "events": [{"time", "model",
"variable", "action", "value"}], "end"}``; an event's missing ``model`` or ``action`` comes from
``defaults``, its ``time`` [s] counts from the start of the run. libcosim's actions are
``override``, ``bias`` and ``reset``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from .master import Event
from .osp_case import OspCaseError
from .system import System

__all__ = [
    "read_scenario",
    "run_duration",
    "scenario_end",
    "scenario_events",
    "scenario_problems",
]


def read_scenario(scenario: Path) -> dict[str, Any]:
    """The scenario file's JSON object (with a list of ``events``)."""
    if not scenario.is_file():
        raise OspCaseError(f"{scenario}: no such scenario file")
    try:
        data = json.loads(scenario.read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise OspCaseError(f"{scenario}: not a readable scenario JSON: {err}") from None
    if not isinstance(data, dict) or not isinstance(data.get("events", []), list):
        raise OspCaseError(f'{scenario}: a scenario is an object with a list of "events"')
    return data


def scenario_end(data: dict[str, Any]) -> float | None:
    """The scenario's ``end`` [s], if it gives one."""
    end = data.get("end")
    return float(end) if isinstance(end, int | float) else None


def run_duration(duration: float | None, data: dict[str, Any] | None) -> float:
    """The run's duration [s]: the one given, else the scenario's ``end``."""
    if duration is None and data is not None:
        duration = scenario_end(data)
    if duration is None or not duration > 0.0:
        raise OspCaseError('give a duration > 0 (--duration), or a scenario with an "end"')
    return duration


def _defaults(data: dict[str, Any]) -> dict[str, Any]:
    return data["defaults"] if isinstance(data.get("defaults"), dict) else {}


def scenario_problems(data: dict[str, Any], variables: dict[str, dict[str, Any]]) -> list[str]:
    """Each event of an OSP scenario whose model or variable the system lacks, named (libcosim
    only says it refused the file). ``variables`` is {simulator: {variable name: anything}}."""
    defaults = _defaults(data)
    problems = []
    for k, event in enumerate(data.get("events", []), 1):
        if not isinstance(event, dict):
            problems.append(f"event {k}: not an object")
            continue
        model = event.get("model", defaults.get("model"))
        name, at = event.get("variable"), event.get("time")
        where = f"event {k} (t = {at} s)"
        if model not in variables:
            problems.append(f"{where}: no simulator {model!r} (simulators: {', '.join(variables)})")
        elif name not in variables[model]:
            problems.append(f"{where}: {model} has no variable {name!r}")
        if not isinstance(at, int | float):
            problems.append(f"{where}: no time")
    return problems


_CONVERT: dict[str, Any] = {
    "Real": lambda v: float(v) if isinstance(v, int | float) and not isinstance(v, bool) else None,
    "Integer": lambda v: v if isinstance(v, int) and not isinstance(v, bool) else None,
    "Boolean": lambda v: v if isinstance(v, bool) else {"true": True, "false": False}.get(str(v)),
}


def scenario_events(data: dict[str, Any], system: System, name: str = "scenario") -> list[Event]:
    """The scenario's events as the master's: each an ``override`` of a parameter or of an
    input no connection drives, set at its time (libcosim holds an override against whatever
    else sets the variable; for these nothing else does, so one set is the same).

    Raises
    ------
    OspCaseError
        Naming every event the system lacks (:func:`scenario_problems`) and every one the master
        cannot honour as libcosim does: ``bias`` and ``reset``, an override of an output or of a
        connected input (libcosim replaces the value a connection passes on; the master would
        let the connection overwrite it), of any other variable, or a value of the wrong type.
    """
    models = {s.name: {v.name: v for v in s.model.modelVariables} for s in system.simulators}
    problems = scenario_problems(data, models)
    if problems:
        raise OspCaseError(f"{name}: " + "; ".join(problems))
    defaults, driven = _defaults(data), system.connected_inputs()
    events: list[Event] = []
    for k, event in enumerate(data.get("events", []), 1):
        model, variable = event.get("model", defaults.get("model")), event["variable"]
        action = event.get("action", defaults.get("action"))
        where = f"event {k} (t = {event['time']} s, {model}.{variable})"
        v = models[model][variable]
        value = _CONVERT[v.type](event.get("value")) if v.type in _CONVERT else None
        if action != "override":
            problems.append(f"{where}: the master applies only 'override', not {action!r}")
        elif v.causality == "output":
            problems.append(f"{where}: the master cannot override an output")
        elif (model, variable) in driven:
            problems.append(
                f"{where}: a connected input (libcosim holds the override against the "
                "connection; the master would let the connection overwrite it)"
            )
        elif v.causality not in ("input", "parameter"):
            problems.append(
                f"{where}: the master sets only inputs and parameters, not a {v.causality}"
            )
        elif value is None:
            problems.append(f"{where}: {event.get('value')!r} is not a {v.type} value")
        else:
            events.append(Event(system.start_time + float(event["time"]), model, variable, value))
    if problems:
        raise OspCaseError(f"{name}: " + "; ".join(problems))
    return events
