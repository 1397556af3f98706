"""The system a co-simulation runs: FMUs, instance names, step sizes, connections, start values.

Read from an ``OspSystemStructure.xml`` (the Open Simulation Platform's format, the same file
libcosim runs), with ``VariableConnection`` and ``VariableGroupConnection`` elements. Group
connections are expanded here into variable connections through each FMU's
``<modelName>_OspModelDescription.xml``, pairing the groups' variables by position as libcosim
does; the direction of every connection comes from the variables' causalities in the FMUs'
``modelDescription.xml``. Nothing here knows what the FMUs compute.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fmpy import read_model_description
from fmpy.model_description import ModelDescription
from lxml import etree

__all__ = [
    "OSP_NS",
    "Connection",
    "Simulator",
    "System",
    "SystemError",
    "group_variables",
    "read_osp_system",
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


def _find_fmu(source: str, base: Path, fmu_dirs: tuple[Path, ...]) -> Path | None:
    for folder in (base, *fmu_dirs):
        candidate = (folder / source).resolve()
        if candidate.is_file():
            return candidate
    return None


def group_variables(osp_file: Path, group: str) -> list[str] | None:
    """Variable names of ``group`` in an OspModelDescription, in document order (children too).

    ``None`` if the file or the group does not exist.
    """
    if not osp_file.is_file():
        return None
    root = etree.parse(str(osp_file)).getroot()
    for element in root.iter(f"{{{_MD_NS}}}*"):
        if element.get("name") == group and element.tag != f"{{{_MD_NS}}}Unit":
            return [v.get("ref") for v in element.iter(f"{{{_MD_NS}}}Variable")]
    return None


def _initial_values(element: Any, sim: str, problems: list[str]) -> dict[str, Any]:
    values: dict[str, Any] = {}
    for iv in element.iter(f"{_Q}InitialValue"):
        name = iv.get("variable")
        typed = next(iter(iv), None)
        if typed is None:
            problems.append(f"{sim}: InitialValue {name} has no value")
            continue
        raw, tag = typed.get("value"), etree.QName(typed).localname
        if tag == "Boolean":
            values[name] = raw in ("true", "1")
        else:
            values[name] = {"Real": float, "Integer": int}.get(tag, str)(raw)
    return values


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
    for element in root.iter(f"{_Q}Simulator"):
        name, source = element.get("name"), element.get("source")
        fmu = _find_fmu(source, path.parent, fmu_dirs)
        if fmu is None:
            looked = ", ".join(str(d) for d in (path.parent, *fmu_dirs))
            problems.append(
                f"simulator {name}: FMU {source} not found (looked in {looked}); "
                "run `python build_fmus.py` to build the suite's FMUs"
            )
            continue
        step = element.get("stepSize")
        simulators.append(
            Simulator(
                name,
                fmu,
                float(step) if step else None,
                read_model_description(str(fmu)),
                _initial_values(element, name, problems),
            )
        )
    by_name = {s.name: s for s in simulators}
    known = {s.name: {v.name: v for v in s.model.modelVariables} for s in simulators}

    def endpoint(e: Any, what: str) -> tuple[str, str] | None:
        sim, var = e.get("simulator"), e.get("name")
        if sim not in known:
            if not any(p.startswith(f"simulator {sim}:") for p in problems):
                problems.append(f"{what}: unknown simulator {sim}")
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
    for conn in root.iter(f"{_Q}VariableGroupConnection"):
        groups = []
        for g in conn.iter(f"{_Q}VariableGroup"):
            sim, name = g.get("simulator"), g.get("name")
            if sim not in by_name:
                problems.append(f"VariableGroupConnection: unknown simulator {sim}")
                continue
            fmu = by_name[sim].source
            osp = fmu.with_name(f"{by_name[sim].model.modelName}_OspModelDescription.xml")
            names = group_variables(osp, name)
            if names is None:
                problems.append(
                    f"VariableGroupConnection: {sim} has no variable group {name} (in {osp.name})"
                )
                continue
            groups.append((sim, name, names))
        if len(groups) != 2:
            continue
        (s1, g1, n1), (s2, g2, n2) = groups
        if len(n1) != len(n2):
            problems.append(
                f"VariableGroupConnection {s1}.{g1} - {s2}.{g2}: sizes differ "
                f"({len(n1)} and {len(n2)} variables)"
            )
            continue
        pairs += [((s1, a), (s2, b)) for a, b in zip(n1, n2, strict=True)]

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
    algorithm = root.find(f"{_Q}Algorithm")
    return System(
        path=path,
        simulators=tuple(simulators),
        connections=tuple(dict.fromkeys(connections)),
        base_step=number("BaseStepSize"),
        start_time=number("StartTime") or 0.0,
        end_time=number("EndTime"),
        algorithm=algorithm.text if algorithm is not None else "fixedStep",
    )
