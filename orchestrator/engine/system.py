"""The system a co-simulation runs: FMUs, instance names, step sizes, connections, start values.

Read from an ``OspSystemStructure.xml`` (the Open Simulation Platform's format, the same file
libcosim runs), with ``VariableConnection`` and ``VariableGroupConnection`` elements. Group
connections are expanded here into variable connections through each FMU's
``<modelName>_OspModelDescription.xml``, pairing the groups' variables by position as libcosim
does; the direction of every connection comes from the variables' causalities in the FMUs'
``modelDescription.xml``. Nothing here knows what the FMUs compute.
"""

from __future__ import annotations

import tempfile
import warnings
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fmpy import read_model_description
from fmpy.model_description import ModelDescription, ValidationError
from lxml import etree

__all__ = [
    "OSP_NS",
    "Connection",
    "GroupMember",
    "ModelDescriptionWarning",
    "Simulator",
    "System",
    "SystemError",
    "check_group_pair",
    "group_members",
    "read_model",
    "read_osp_system",
    "read_ssp",
    "read_system",
]

OSP_NS = "http://opensimulationplatform.com/MSMI/OSPSystemStructure"
_MD_NS = "https://open-simulation-platform.com/OspModelDescription/1.0.1"
_Q = f"{{{OSP_NS}}}"


class SystemError(ValueError):
    """A system file that cannot be run; lists every problem."""

    def __init__(self, path: Path, problems: list[str]) -> None:
        self.problems = problems
        lines = "\n".join(f"  - {p}" for p in problems)
        super().__init__(f"{path}: {len(problems)} problem(s):\n{lines}")


@dataclass(frozen=True)
class Simulator:
    """One FMU instance of the system."""

    name: str
    source: Path
    step_size: float | None
    model: ModelDescription = field(repr=False, compare=False)
    initial_values: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Connection:
    """Output ``source`` (instance, variable) feeds input ``target``."""

    source: tuple[str, str]
    target: tuple[str, str]


@dataclass(frozen=True)
class System:
    """Simulators in file order, connections, and the file's time settings."""

    path: Path
    simulators: tuple[Simulator, ...]
    connections: tuple[Connection, ...]
    declared: tuple[tuple[str, str, str, str, str], ...] = ()
    """The connections as the file declares them: (kind, sim, name, sim, name), kind "variable"
    or "group" (a group connection is also expanded into ``connections``)."""
    base_step: float | None = None
    start_time: float = 0.0
    end_time: float | None = None
    algorithm: str = "fixedStep"

    def simulator(self, name: str) -> Simulator:
        """The simulator called ``name``; KeyError if none."""
        for sim in self.simulators:
            if sim.name == name:
                return sim
        raise KeyError(name)

    def connected_inputs(self) -> set[tuple[str, str]]:
        """Every (instance, variable) that a connection drives."""
        return {c.target for c in self.connections}


class ModelDescriptionWarning(UserWarning):
    """An FMU's model description that fmpy's validation refuses, read without it."""


def read_model(fmu: Path) -> ModelDescription:
    """The FMU's model description, validated by fmpy; one that fails validation (OSP's
    DPController.fmu repeats variable names) is read without it, with a
    :class:`ModelDescriptionWarning` naming the FMU and what the validation said."""
    try:
        return read_model_description(str(fmu))
    except ValidationError as err:
        warnings.warn(
            f"{fmu.name}: fmpy's validation of its modelDescription.xml failed "
            f"({'; '.join(err.problems)}): read without validation",
            ModelDescriptionWarning,
            stacklevel=2,
        )
        return read_model_description(str(fmu), validate=False)


def _find_fmu(source: str, base: Path, fmu_dirs: tuple[Path, ...]) -> Path | None:
    for folder in (base, *fmu_dirs):
        candidate = (folder / source).resolve()
        if candidate.is_file():
            return candidate
    return None


@dataclass(frozen=True)
class GroupMember:
    """One variable of a variable group: its name, the kind of group holding it, unit, axis."""

    ref: str
    kind: str
    unit: str | None
    axis: str | None


def group_members(osp_file: Path, group: str) -> list[GroupMember] | None:
    """The variables of ``group`` in an OspModelDescription, in document order (children too).

    ``None`` if the file or the group does not exist.
    """
    if not osp_file.is_file():
        return None
    root = etree.parse(str(osp_file)).getroot()
    for element in root.iter(f"{{{_MD_NS}}}*"):
        if element.get("name") == group and element.tag != f"{{{_MD_NS}}}Unit":
            return [
                GroupMember(
                    v.get("ref"), etree.QName(v.getparent()).localname, v.get("unit"), v.get("axis")
                )
                for v in element.iter(f"{{{_MD_NS}}}Variable")
            ]
    return None


def check_group_pair(
    first: tuple[str, str, list[GroupMember]], second: tuple[str, str, list[GroupMember]]
) -> list[str]:
    """What libcosim does not check (osp-validator's rules): same sizes, the same kind of group
    for each paired variable, the same unit and the same axis."""
    (s1, g1, m1), (s2, g2, m2) = first, second
    label = f"VariableGroupConnection {s1}.{g1} - {s2}.{g2}"
    if len(m1) != len(m2):
        return [f"{label}: sizes differ ({len(m1)} and {len(m2)} variables)"]
    problems = []
    for a, b in zip(m1, m2, strict=True):
        for what, x, y in (
            ("group type", a.kind, b.kind),
            ("unit", a.unit, b.unit),
            ("axis", a.axis, b.axis),
        ):
            if x != y:
                problems.append(f"{label}: {a.ref} and {b.ref} differ in {what} ({x} and {y})")
    return problems


def _typed(element: Any) -> Any:
    """The value of a typed element (``<Real value=..>``, ``<ssv:Boolean value=..>`` …)."""
    raw, tag = element.get("value"), etree.QName(element).localname
    if tag == "Boolean":
        return raw in ("true", "1")
    return {"Real": float, "Integer": int}.get(tag, str)(raw)


def _initial_values(element: Any, sim: str, problems: list[str]) -> dict[str, Any]:
    values: dict[str, Any] = {}
    for iv in element.iter(f"{_Q}InitialValue"):
        name = iv.get("variable")
        typed = next(iter(iv), None)
        if typed is None:
            problems.append(f"{sim}: InitialValue {name} has no value")
            continue
        values[name] = _typed(typed)
    return values


def build_hint(fmu_dirs: tuple[Path, ...]) -> str:
    """How to build the FMUs into the folder that is searched (the first of ``fmu_dirs``)."""
    if not fmu_dirs:
        return "run `python build_fmus.py` to build the suite's FMUs"
    return f"run `python build_fmus.py --dest {fmu_dirs[0]}` to build the suite's FMUs there"


def read_osp_system(path: Path | str, fmu_dirs: tuple[Path, ...] = ()) -> System:
    """Read an OspSystemStructure.xml; FMU sources are looked up beside it, then in ``fmu_dirs``.

    Raises
    ------
    SystemError
        Listing every problem: a missing FMU (with the hint to build), an unknown simulator or
        variable in a connection, groups of different sizes, two outputs on one input.
    """
    path = Path(path).resolve()
    problems: list[str] = []
    try:
        root = etree.parse(str(path)).getroot()
    except (OSError, etree.XMLSyntaxError) as err:
        raise SystemError(path, [f"cannot read the file: {err}"]) from None

    def number(tag: str) -> float | None:
        element = root.find(f"{_Q}{tag}")
        return None if element is None else float(element.text)

    simulators: list[Simulator] = []
    reported: set[str | None] = set()  # simulators already named in a problem
    for element in root.iter(f"{_Q}Simulator"):
        name, source = element.get("name"), element.get("source")
        fmu = _find_fmu(source, path.parent, fmu_dirs)
        if fmu is None:
            looked = ", ".join(str(d) for d in (path.parent, *fmu_dirs))
            problems.append(
                f"simulator {name}: FMU {source} not found (looked in {looked}); "
                f"{build_hint(fmu_dirs)}"
            )
            reported.add(name)
            continue
        step = element.get("stepSize")
        simulators.append(
            Simulator(
                name,
                fmu,
                float(step) if step else None,
                read_model(fmu),
                _initial_values(element, name, problems),
            )
        )
    by_name = {s.name: s for s in simulators}
    known = {s.name: {v.name: v for v in s.model.modelVariables} for s in simulators}

    def unknown(sim: str | None, what: str) -> None:
        """Report an unknown simulator once, and not at all if its FMU was missing."""
        if sim not in reported:
            reported.add(sim)
            problems.append(f"{what}: unknown simulator {sim}")

    def endpoint(e: Any, what: str) -> tuple[str, str] | None:
        sim, var = e.get("simulator"), e.get("name")
        if sim not in known:
            unknown(sim, what)
            return None
        if var not in known[sim]:
            problems.append(f"{what}: {sim} has no variable {var}")
            return None
        return sim, var

    pairs: list[tuple[tuple[str, str], tuple[str, str]]] = []
    for conn in root.iter(f"{_Q}VariableConnection"):
        ends = [endpoint(v, "VariableConnection") for v in conn.iter(f"{_Q}Variable")]
        if None not in ends and len(ends) == 2:
            pairs.append((ends[0], ends[1]))  # type: ignore[arg-type]
    declared: list[tuple[str, str, str, str, str]] = [
        ("variable", a[0], a[1], b[0], b[1]) for a, b in pairs
    ]
    for conn in root.iter(f"{_Q}VariableGroupConnection"):
        groups = []
        for g in conn.iter(f"{_Q}VariableGroup"):
            sim, name = g.get("simulator"), g.get("name")
            if sim not in by_name:
                unknown(sim, "VariableGroupConnection")
                continue
            fmu = by_name[sim].source
            osp = fmu.with_name(f"{by_name[sim].model.modelName}_OspModelDescription.xml")
            members = group_members(osp, name)
            if members is None:
                problems.append(
                    f"VariableGroupConnection: {sim} has no variable group {name} (in {osp.name})"
                )
                continue
            groups.append((sim, name, members))
        if len(groups) != 2:
            continue
        found = check_group_pair(groups[0], groups[1])
        problems += found
        if not found:
            (s1, g1, m1), (s2, g2, m2) = groups
            declared.append(("group", s1, g1, s2, g2))
            pairs += [((s1, a.ref), (s2, b.ref)) for a, b in zip(m1, m2, strict=True)]
    algorithm = root.find(f"{_Q}Algorithm")
    return _resolve(
        path,
        simulators,
        pairs,
        problems,
        tuple(declared),
        base_step=number("BaseStepSize"),
        start_time=number("StartTime") or 0.0,
        end_time=number("EndTime"),
        algorithm=algorithm.text if algorithm is not None else "fixedStep",
    )


def _resolve(
    path: Path,
    simulators: list[Simulator],
    pairs: list[tuple[tuple[str, str], tuple[str, str]]],
    problems: list[str],
    declared: tuple[tuple[str, str, str, str, str], ...],
    **times: Any,
) -> System:
    """Direct every pair output → input by causality, check, and build the :class:`System`."""
    known = {s.name: {v.name: v for v in s.model.modelVariables} for s in simulators}
    connections: list[Connection] = []
    for a, b in pairs:
        ca, cb = known[a[0]][a[1]].causality, known[b[0]][b[1]].causality
        if ca == "output" and cb == "input":
            connections.append(Connection(a, b))
        elif cb == "output" and ca == "input":
            connections.append(Connection(b, a))
        else:
            problems.append(
                f"connection {a[0]}.{a[1]} - {b[0]}.{b[1]}: needs one output and one "
                f"input (found {ca} and {cb})"
            )
    seen: dict[tuple[str, str], tuple[str, str]] = {}
    for c in connections:
        if c.target in seen and seen[c.target] != c.source:
            problems.append(f"input {c.target[0]}.{c.target[1]} is driven twice")
        seen[c.target] = c.source
    if problems:
        raise SystemError(path, problems)
    return System(
        path=path,
        simulators=tuple(simulators),
        connections=tuple(dict.fromkeys(connections)),
        declared=declared,
        **times,
    )


_SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
_SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
_OSPA = "http://opensimulationplatform.com/SSP/OSPAnnotations"


def read_ssp(path: Path | str, unpack_dir: Path | None = None) -> System:
    """Read an SSP system: a ``.ssp`` zip (unpacked to ``unpack_dir`` or a temporary folder), a
    ``SystemStructure.ssd`` file, or a folder holding one.

    Like libcosim, it applies each component's first ParameterSet as initial values and takes
    the step from ``osp:StepSizeHint`` and ``osp:FixedStepAlgorithm``.

    Raises
    ------
    SystemError
        Listing every problem (missing FMU, unknown component or connector, causalities).
    """
    path = Path(path).resolve()
    if path.suffix == ".ssp":
        folder = unpack_dir or Path(tempfile.mkdtemp(prefix="vereniki_ssp_"))
        with zipfile.ZipFile(path) as z:
            z.extractall(folder)
        ssd = folder / "SystemStructure.ssd"
    else:
        ssd = path / "SystemStructure.ssd" if path.is_dir() else path
    problems: list[str] = []
    try:
        root = etree.parse(str(ssd)).getroot()
    except (OSError, etree.XMLSyntaxError) as err:
        raise SystemError(path, [f"cannot read {ssd.name}: {err}"]) from None
    q = {"ssd": _SSD, "ssv": _SSV, "osp": _OSPA}
    simulators: list[Simulator] = []
    for comp in root.iterfind("ssd:System/ssd:Elements/ssd:Component", q):
        name, source = comp.get("name"), comp.get("source")
        fmu = (ssd.parent / source).resolve()
        if not fmu.is_file():
            problems.append(f"component {name}: FMU {source} not found beside {ssd.name}")
            continue
        values: dict[str, Any] = {}
        sets = comp.findall(
            "ssd:ParameterBindings/ssd:ParameterBinding/ssd:ParameterValues/ssv:ParameterSet", q
        )
        for par in sets[0].iterfind("ssv:Parameters/ssv:Parameter", q) if sets else ():
            typed = next(iter(par))
            values[par.get("name")] = _typed(typed)
        hint = comp.find("ssd:Annotations/*/osp:StepSizeHint", q)
        step = float(hint.get("value")) if hint is not None else None
        simulators.append(Simulator(name, fmu, step, read_model(fmu), values))
    known = {s.name: {v.name for v in s.model.modelVariables} for s in simulators}
    pairs = []
    for conn in root.iterfind("ssd:System/ssd:Connections/ssd:Connection", q):
        ends = [
            (conn.get(f"{side}Element"), conn.get(f"{side}Connector")) for side in ("start", "end")
        ]
        bad = [f"connection: {e}.{c} is unknown" for e, c in ends if c not in known.get(e, ())]
        problems += bad
        if not bad:
            pairs.append((ends[0], ends[1]))
    experiment = root.find("ssd:DefaultExperiment", q)
    fixed = root.find(
        "ssd:DefaultExperiment/ssd:Annotations/*/osp:Algorithm/osp:FixedStepAlgorithm", q
    )
    stop = experiment.get("stopTime") if experiment is not None else None
    return _resolve(
        path,
        simulators,
        pairs,
        problems,
        tuple(("variable", a[0], a[1], b[0], b[1]) for a, b in pairs),
        base_step=float(fixed.get("baseStepSize")) if fixed is not None else None,
        start_time=float(experiment.get("startTime", 0.0)) if experiment is not None else 0.0,
        end_time=float(stop) if stop else None,
    )


def read_system(path: Path | str, fmu_dirs: tuple[Path, ...] = ()) -> System:
    """An OspSystemStructure.xml, or an SSP system (``.ssp``, ``.ssd`` or a folder)."""
    p = Path(path)
    if not p.exists():
        raise SystemError(p, [f"no such file: {p}"])
    if p.suffix in (".ssp", ".ssd") or (p.is_dir() and (p / "SystemStructure.ssd").is_file()):
        return read_ssp(p)
    return read_osp_system(p, fmu_dirs)
