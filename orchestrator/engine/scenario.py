"""Scenarios: TOML files saying what to run, checked against the system and the FMUs.

A scenario names the system file (``"default"`` is the shipped one), the duration, the macro
step (and per-instance steps), the algorithm, the seed, the target, parameter and start values
per instance, timed events, and what to record at what interval. Every problem of a file is
collected, each under its key path, and raised once as a :class:`ScenarioError` — a user
mistake never ends in a traceback. The built-in scenarios live in ``orchestrator/scenarios/``;
copy one to start your own.
"""

from __future__ import annotations

import difflib
import fnmatch
import logging
import math
import os
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .master import ALGORITHMS, Event
from .system import System, SystemError, read_system

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = [
    "BUILTIN_DIR",
    "BUILTIN_PREFIX",
    "DEFAULT_FMU_DIR",
    "DEFAULT_SYSTEM",
    "FMU_DIR_ENV",
    "Scenario",
    "ScenarioError",
    "UsageError",
    "apply_overrides",
    "builtin_scenarios",
    "load_scenario",
    "start_values",
    "system_file",
]

log = logging.getLogger(__name__)
HERE = Path(__file__).resolve().parent.parent  # the orchestrator package: its data folders
BUILTIN_DIR = HERE / "scenarios"
DEFAULT_SYSTEM = HERE / "systems" / "OspSystemStructure.xml"
FMU_DIR_ENV = "VERENIKI_FMU_DIR"
DEFAULT_FMU_DIR = Path(os.environ.get(FMU_DIR_ENV, HERE.parent / "build" / "fmus"))
"""Where FMU sources not found beside the system file are looked for (``VERENIKI_FMU_DIR``)."""

_TOP = {
    "title",
    "description",
    "system",
    "duration",
    "step",
    "steps",
    "algorithm",
    "order",
    "seed",
    "target",
    "parameters",
    "events",
    "record",
    "windows",
}
_WINDOW = {"name", "start", "end"}
_TARGET = {"x", "y", "psi", "radius"}
_EVENT = {"time", "instance", "variable", "value"}
_RECORD = {"interval", "variables"}
_REL = 1e-9


class ScenarioError(ValueError):
    """A scenario that cannot run; ``problems`` lists (key path, message) for every mistake.

    ``kind`` names what ``source`` is in the message (``scenario``; empty for a source that
    says it itself: "the command line", "capability options")."""

    def __init__(
        self, source: str, problems: list[tuple[str, str]], kind: str = "scenario"
    ) -> None:
        self.source, self.problems = source, problems
        lines = "\n".join(f"  - {key}: {msg}" if key else f"  - {msg}" for key, msg in problems)
        where = f"{kind} {source}" if kind else source
        super().__init__(f"{where}: {len(problems)} problem(s):\n{lines}")


class UsageError(ScenarioError):
    """A mistake in a command's options (``--workers 0``): named by the option, not a file."""

    def __init__(self, option: str, problems: list[tuple[str, str]]) -> None:
        super().__init__(option, problems, kind="")


@dataclass(frozen=True)
class Scenario:
    """A validated scenario, ready to run."""

    name: str
    title: str
    source: Path | None
    system: System
    duration: float
    step: float
    steps: dict[str, float]
    algorithm: str
    order: tuple[str, ...]
    seed: int | None
    target: tuple[float, float, float]
    radius: float
    parameters: dict[str, dict[str, Any]]
    events: tuple[Event, ...]
    record_every: int
    record: dict[str, list[str]]
    raw: dict[str, Any] = field(repr=False, default_factory=dict)
    windows: tuple[tuple[str, float, float], ...] = ()
    """(name, start [s], end [s]): time windows assessed on their own (a fault, a gap)."""

    @property
    def macro_steps(self) -> int:
        """Number of macro steps."""
        return round(self.duration / self.step)


def builtin_scenarios() -> dict[str, Path]:
    """{name: file} of the shipped scenarios."""
    return {p.stem: p for p in sorted(BUILTIN_DIR.glob("*.toml"))}


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _multiple(value: float, step: float) -> bool:
    n = round(value / step)
    return n >= 1 and abs(n * step - value) <= _REL * max(1.0, abs(value))


def _type_ok(fmi_type: str, value: Any) -> bool:
    if fmi_type == "Real":
        return _number(value)
    if fmi_type == "Integer":
        return isinstance(value, int) and not isinstance(value, bool)
    if fmi_type == "Boolean":
        return isinstance(value, bool)
    return isinstance(value, str)


def _unknown(data: dict[str, Any], allowed: set[str], path: str) -> list[tuple[str, str]]:
    return [
        (f"{path}{k}", f"unknown key (allowed: {', '.join(sorted(allowed))})")
        for k in data
        if k not in allowed
    ]


def _check_value(
    system: System, inst: str, var: str, value: Any, key: str, settable: tuple[str, ...]
) -> list[tuple[str, str]]:
    if not (isinstance(inst, str) and isinstance(var, str)):
        return [(key, f"an instance and a variable name are strings, not {inst!r}, {var!r}")]
    try:
        sim = system.simulator(inst)
    except KeyError:
        names = ", ".join(s.name for s in system.simulators)
        return [(key, f"unknown instance {inst!r} (the system has {names})")]
    variables = {v.name: v for v in sim.model.modelVariables}
    if var not in variables:
        candidates = [n for n, v in variables.items() if v.causality in settable]
        close = difflib.get_close_matches(var, candidates, n=3, cutoff=0.6)
        close += [  # the same last part under another group (gains_a.k1 for k1)
            n
            for n in candidates
            if n.split(".")[-1] == var.rsplit(".", maxsplit=1)[-1] and n not in close
        ][: 3 - len(close)]
        hint = f"; did you mean {', '.join(close)}?" if close else ""
        return [(key, f"{inst} ({sim.model.modelName}) has no variable {var!r}{hint}")]
    v = variables[var]
    if v.causality not in settable:
        return [
            (
                key,
                f"{inst}.{var} is an {v.causality}: only {' or '.join(settable)} "
                "variables can be set",
            )
        ]
    if not _type_ok(v.type, value):
        return [(key, f"{inst}.{var} is {v.type}: {value!r} is not a valid {v.type} value")]
    return []


BUILTIN_PREFIX = "builtin:"
"""A scenario's ``system = "builtin:<file>"`` names a file of the built-in systems folder."""


def system_file(key: str, base: Path) -> Path:
    """The system file a scenario's ``system`` key names: ``default`` (the built-in
    ``OspSystemStructure.xml``), ``builtin:<file>`` (a built-in system, wherever the package is
    installed: what a scenario written for another machine uses), or a path relative to the
    scenario file's folder ``base``."""
    if key == "default":
        return DEFAULT_SYSTEM
    if key.startswith(BUILTIN_PREFIX):
        return DEFAULT_SYSTEM.parent / key.removeprefix(BUILTIN_PREFIX)
    return base / key


SYSTEM_SUFFIXES = (".xml", ".ssp", ".ssd")
"""A file :func:`load_scenario` runs as a system file (an exported OspSystemStructure.xml or
SSP), not as a scenario."""


def _is_system_file(path: Path) -> bool:
    return path.suffix in SYSTEM_SUFFIXES or (path / "SystemStructure.ssd").is_file()


def _system_as_scenario(path: Path, fmu_dirs: tuple[Path, ...]) -> dict[str, Any]:
    """A system file run as it stands (what ``vereniki-cosim export`` wrote): its start values
    (InitialValues, the SSP's first ParameterSet) as they are, its end time (the SSP's
    DefaultExperiment, OSP's EndTime) as the duration, the target and the seed read back from
    the controller's ``reference.*``, the allocator's ``tul.radius`` and the plant's ``seed``
    where the system sets them (the scenario would otherwise reset them to its defaults)."""
    try:
        system = read_system(path, fmu_dirs)
    except SystemError as err:
        raise ScenarioError(str(path), [("system", p) for p in err.problems]) from None
    values = {sim.name: sim.initial_values for sim in system.simulators}
    data: dict[str, Any] = {"title": f"the system file {path.name}", "system": str(path.resolve())}
    if system.end_time is not None:
        data["duration"] = system.end_time - system.start_time
    reference = values.get("controller", {}) or values.get("allocator", {})
    target = {
        a: float(reference[f"reference.{a}"])
        for a in ("x", "y", "psi")
        if f"reference.{a}" in reference
    }
    if "tul.radius" in values.get("allocator", {}):
        target["radius"] = float(values["allocator"]["tul.radius"])
    if target:
        data["target"] = target
    if "seed" in values.get("plant", {}):
        data["seed"] = int(values["plant"]["seed"])
    return data


def load_scenario(
    source: str | Path,
    fmu_dirs: tuple[Path, ...] | None = None,
    overrides: dict[str, Any] | None = None,
) -> Scenario:
    """Load a built-in scenario by name, or a TOML file; apply ``overrides``, then validate.

    ``overrides`` maps ``instance.variable`` to a value (the CLI's ``--set``), or the top-level
    keys ``duration``, ``step``, ``algorithm``, ``seed``. ``fmu_dirs`` are where the system's
    FMUs are looked for (default: :data:`DEFAULT_FMU_DIR` as it is at the call).

    Raises
    ------
    ScenarioError
        Listing every problem, each with its key path.
    """
    dirs = fmu_dirs if fmu_dirs is not None else (DEFAULT_FMU_DIR,)
    builtins = builtin_scenarios()
    path = builtins.get(str(source)) or Path(source)
    name = path.stem
    if _is_system_file(path):
        data = _system_as_scenario(path, dirs)
    elif path.is_dir():
        raise ScenarioError(
            str(source),
            [("", "is a folder: give a scenario file (.toml), a system file or a built-in name")],
        )
    elif not path.is_file():
        known = ", ".join(builtins)
        close = difflib.get_close_matches(str(source), list(builtins), n=3)
        hint = f"; did you mean {', '.join(close)}?" if close else ""
        raise ScenarioError(
            str(source), [("", f"no such file or built-in scenario{hint} (built-in: {known})")]
        )
    else:
        try:
            data = tomllib.loads(path.read_text())
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
            raise ScenarioError(str(path), [("", f"not valid TOML: {err}")]) from None
    apply_overrides(data, overrides or {})
    return _validate(data, name, path, dirs)


OVERRIDE_TOP = ("duration", "step", "algorithm", "seed")
"""The top-level keys an override may set; every other key is ``instance.variable``."""


def apply_overrides(data: dict[str, Any], overrides: Mapping[str, Any]) -> None:
    """Put ``overrides`` (``instance.variable`` → value, or a key of :data:`OVERRIDE_TOP`) into a
    scenario's TOML ``data``, over what it sets."""
    for key, value in overrides.items():
        if key in OVERRIDE_TOP:
            data[key] = value
        else:
            inst, _, var = key.partition(".")
            data.setdefault("parameters", {}).setdefault(inst, {})[var] = value


_SHAPES: dict[str, tuple[type, str]] = {
    "title": (str, "a string"),
    "description": (str, "a string"),
    "system": (str, 'a string ("default", "builtin:<file>" or a path)'),
    "order": (list, "an array of instance names"),
    "target": (dict, "a table [target]"),
    "parameters": (dict, "a table [parameters.<instance>]"),
    "steps": (dict, "a table [steps]"),
    "record": (dict, "a table [record]"),
    "events": (list, "an array of tables [[events]]"),
    "windows": (list, "an array of tables [[windows]]"),
}


def _shapes(data: dict[str, Any]) -> tuple[dict[str, Any], list[tuple[str, str]]]:
    """``data`` without the keys of the wrong kind (a table given as a number, …), and those
    problems: the checks that follow then see only values of the right kind."""
    problems = []
    for key, (kind, what) in _SHAPES.items():
        if key in data and not isinstance(data[key], kind):
            problems.append((key, f"must be {what}, not {data[key]!r}"))
    for key in ("events", "windows"):
        if isinstance(data.get(key), list):
            problems += [
                (f"{key}[{i}]", f"must be a table, not {entry!r}")
                for i, entry in enumerate(data[key])
                if not isinstance(entry, dict)
            ]
    bad = {key for key, _ in problems}
    kept = {k: v for k, v in data.items() if k not in bad}
    for key in ("events", "windows"):
        if key in kept:
            kept[key] = [e for e in kept[key] if isinstance(e, dict)]
    return kept, problems


def _validate(
    data: dict[str, Any], name: str, path: Path, fmu_dirs: tuple[Path, ...] | None = None
) -> Scenario:
    data, problems = _shapes(data)
    problems += _unknown(data, _TOP, "")
    system_key = data.get("system", "default")
    system_path = system_file(system_key, path.parent)
    try:
        system = read_system(system_path, fmu_dirs or (DEFAULT_FMU_DIR,))
    except SystemError as err:
        raise ScenarioError(str(path), problems + [("system", p) for p in err.problems]) from None
    instances = [s.name for s in system.simulators]

    duration: Any = data.get("duration")
    step: Any = data.get("step", system.base_step)
    if duration is None:
        problems.append(
            ("duration", "missing: give the run's length [s] (the command line: --duration)")
        )
    elif not (_number(duration) and duration > 0):
        problems.append(("duration", f"must be a number > 0 [s], not {duration!r}"))
        duration = None
    if not (_number(step) and step > 0):
        problems.append(("step", f"must be a number > 0 [s], not {step!r}"))
        step = None
    if duration and step and not _multiple(duration, step):
        problems.append(("step", f"{step} s does not divide the duration {duration} s"))
    steps: dict[str, float] = {}
    for inst, h in (data.get("steps") or {}).items():
        if inst not in instances:
            problems.append(
                (f"steps.{inst}", f"unknown instance (the system has {', '.join(instances)})")
            )
        elif not (_number(h) and h > 0 and (step is None or _multiple(h, step))):
            problems.append(
                (f"steps.{inst}", f"must be a positive integer multiple of step {step}, not {h!r}")
            )
        else:
            steps[inst] = float(h)
    algorithm = data.get("algorithm", "gauss-seidel")
    if algorithm not in ALGORITHMS:
        problems.append(("algorithm", f"must be one of {', '.join(ALGORITHMS)}, not {algorithm!r}"))
    order = data.get("order", instances)
    if not (
        isinstance(order, list)
        and all(isinstance(o, str) for o in order)
        and sorted(order) == sorted(instances)
    ):
        problems.append(("order", f"must list each instance once: {instances}"))
        order = instances
    seed = data.get("seed")
    plant = (data.get("parameters") or {}).get("plant")
    if isinstance(plant, dict) and "seed" in plant:  # the plant's seed is the scenario's seed:
        plant = {k: v for k, v in plant.items() if k != "seed"}  # one value, the one recorded
        seed = data["parameters"]["plant"]["seed"]
        data = {**data, "parameters": {**data["parameters"], "plant": plant}}
    if seed is not None and not (
        isinstance(seed, int) and not isinstance(seed, bool) and 0 <= seed < 2**31
    ):
        problems.append(("seed", f"must be an integer in [0, 2^31), not {seed!r}"))
        seed = None

    target = data.get("target", {})
    problems += _unknown(target, _TARGET, "target.")
    for key in ("x", "y", "psi"):
        if key in target and not _number(target[key]):
            problems.append((f"target.{key}", f"must be a number, not {target[key]!r}"))
    radius = target.get("radius", 5.0)
    if not (_number(radius) and radius > 0):
        problems.append(("target.radius", f"must be a number > 0 [m], not {radius!r}"))
    x, y, psi = (
        float(target.get(k, 0.0)) if _number(target.get(k, 0.0)) else 0.0 for k in ("x", "y", "psi")
    )
    goal = (x, y, psi)

    parameters: dict[str, dict[str, Any]] = {}
    for inst, values in (data.get("parameters") or {}).items():
        if not isinstance(values, dict):
            problems.append((f"parameters.{inst}", "must be a table of variable = value"))
            continue
        for var, value in values.items():
            found = _check_value(
                system, inst, var, value, f"parameters.{inst}.{var}", ("parameter", "input")
            )
            problems += found
            if not found:
                parameters.setdefault(inst, {})[var] = value

    events: list[Event] = []
    connected = system.connected_inputs()
    for i, ev in enumerate(data.get("events") or []):
        key = f"events[{i}]"
        problems += _unknown(ev, _EVENT, f"{key}.")
        missing = sorted(_EVENT - set(ev))
        if missing:
            problems.append((key, f"missing {', '.join(missing)}"))
            continue
        t = ev["time"]
        if not (_number(t) and t >= 0 and (duration is None or t < duration)):
            problems.append((f"{key}.time", f"must be within the run [0, {duration}) s, not {t!r}"))
        found = _check_value(
            system, ev["instance"], ev["variable"], ev["value"], f"{key}.variable", ("input",)
        )
        if not found and (ev["instance"], ev["variable"]) in connected:
            found = [
                (
                    f"{key}.variable",
                    f"{ev['instance']}.{ev['variable']} is driven by a "
                    "connection: an event would be overwritten",
                )
            ]
        problems += found
        if not found and _number(t):
            events.append(Event(float(t), ev["instance"], ev["variable"], ev["value"]))

    windows = _windows(data.get("windows") or [], duration, problems)

    record = data.get("record", {})
    problems += _unknown(record, _RECORD, "record.")
    interval = record.get("interval", step)
    every = 1
    if step and not (_number(interval) and _multiple(interval, step)):
        problems.append(
            ("record.interval", f"must be a positive multiple of step {step}, not {interval!r}")
        )
    elif step:
        every = round(interval / step)
    chosen: dict[str, list[str]] = {}
    patterns = record.get("variables", {inst: ["*"] for inst in instances})
    if not isinstance(patterns, dict):
        problems.append(
            ("record.variables", f"must be a table of instance = [patterns], not {patterns!r}")
        )
        patterns = {}
    for inst, pats in patterns.items():
        if inst not in instances:
            problems.append((f"record.variables.{inst}", "unknown instance"))
            continue
        sim = system.simulator(inst)
        outs = [v.name for v in sim.model.modelVariables if v.causality in ("output", "input")]
        names: list[str] = []
        for pat in pats if isinstance(pats, list) else [pats]:
            match = [n for n in outs if fnmatch.fnmatchcase(n, str(pat))]
            if not match:
                problems.append((f"record.variables.{inst}", f"{pat!r} matches no input or output"))
            names += [n for n in match if n not in names]
        chosen[inst] = (
            names
            if pats != ["*"]
            else [v.name for v in sim.model.modelVariables if v.causality == "output"]
        )

    if problems:
        raise ScenarioError(str(path), problems)
    assert duration is not None
    assert step is not None
    return Scenario(
        name=name,
        title=str(data.get("title", name)),
        source=path,
        system=system,
        duration=float(duration),
        step=float(step),
        steps=steps,
        algorithm=algorithm,
        order=tuple(order),
        seed=seed,
        target=goal,
        radius=float(radius),
        parameters=parameters,
        events=tuple(events),
        record_every=every,
        record=chosen,
        raw=data,
        windows=windows,
    )


def _windows(
    entries: list[dict[str, Any]], duration: float | None, problems: list[tuple[str, str]]
) -> tuple[tuple[str, float, float], ...]:
    """The ``[[windows]]`` (tables, as :func:`_shapes` left them): a name, a start and an
    optional end (default: the run's end).

    A window past the end of a run (shortened by ``--duration``) is skipped, or cut at the end,
    with a warning.
    """
    windows = []
    for i, w in enumerate(entries):
        key = f"windows[{i}]"
        problems += _unknown(w, _WINDOW, f"{key}.")
        name: Any = w.get("name")
        start: Any = w.get("start")
        end: Any = w.get("end", duration)
        bad = len(problems)
        if not (isinstance(name, str) and name):
            problems.append((f"{key}.name", f"must be a non-empty string, not {name!r}"))
        if not (_number(start) and start >= 0):
            problems.append((f"{key}.start", f"must be a number >= 0 [s], not {start!r}"))
        elif "end" in w and not (_number(end) and end > start):
            problems.append((f"{key}.end", f"must be a number > start = {start} [s], not {end!r}"))
        if len(problems) > bad or duration is None:  # no duration: reported already
            continue
        if start >= duration:  # a run shortened by --duration
            log.warning("window %r starts at %g s, after the run's end: not assessed", name, start)
            continue
        if end > duration:
            log.warning(
                "window %r ends at %g s, after the run: assessed to %g s", name, end, duration
            )
            end = duration
        windows.append((str(name), float(start), float(end)))
    return tuple(windows)


def _has(scenario: Scenario, instance: str, variable: str) -> bool:
    try:
        sim = scenario.system.simulator(instance)
    except KeyError:
        return False
    return any(v.name == variable for v in sim.model.modelVariables)


def start_values(scenario: Scenario) -> dict[str, dict[str, Any]]:
    """Start values per instance: the suite's conventions first, the scenario's values on top."""
    values: dict[str, dict[str, Any]] = {}

    def put(inst: str, var: str, value: Any) -> None:
        if _has(scenario, inst, var):
            values.setdefault(inst, {})[var] = value

    if scenario.seed is not None:
        put("plant", "seed", scenario.seed)
    for inst in ("controller", "allocator"):
        for axis, value in zip(("x", "y", "psi"), scenario.target, strict=True):
            put(inst, f"reference.{axis}", value)
    put("allocator", "tul.radius", scenario.radius)
    for inst, params in scenario.parameters.items():
        values.setdefault(inst, {}).update(params)
    return values
