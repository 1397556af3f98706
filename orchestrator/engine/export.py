"""Export a scenario as a self-contained folder that other co-simulation engines run.

``vereniki-cosim export SCENARIO DIR`` writes into DIR:

- the FMUs and, beside each, its ``<modelName>_OspModelDescription.xml``;
- ``OspSystemStructure.xml`` (libcosim; with ``<Algorithm>fixedStep</Algorithm>``, which libcosim
  0.11 requires, the run's start and end time, and the scenario's start values as
  ``InitialValues``), keeping the system's variable-group connections;
- ``SystemStructure.ssd`` (SSP 1.0, literal prefixes ``ssd:``/``ssc:``/``ssv:``/``osp:`` as
  libcosim's parser needs; the start values as each component's first ParameterSet) and the
  same system zipped as ``vereniki.ssp`` (FMUs under ``resources/``);
- ``scenario.json``, a libcosim scenario with the timed events, when there are any;
- ``README.md``: how to run the folder in libcosim, ecos and FMPy.

Before writing, the group connections are checked (same group types, units and axes, which
libcosim does not check); after writing, the system file is validated against libcosim's and
the OSP validator's XSDs and both SSDs against the SSP 1.0 XSD (the one fmpy ships).
"""

from __future__ import annotations

import json
import re
import shutil
import textwrap
import zipfile
from pathlib import Path
from typing import Any
from xml.etree.ElementTree import Element, SubElement, indent, tostring

from lxml import etree

from .compliance import fmu_problems
from .container import CONTAINER_JSON, CONTAINER_NAME, build_container, exposed_names
from .scenario import Scenario, start_values
from .system import OSP_NS, Simulator, System

__all__ = [
    "HOSTS",
    "OMS_SSP_NAME",
    "SSP_NAME",
    "ExportError",
    "export_scenario",
    "ssd_identifier",
    "validate_osp_system",
    "validate_ssd",
]

_SCHEMAS = Path(__file__).resolve().parents[2] / "fmus" / "fmi" / "schemas" / "osp"
_SSD, _SSC = (
    "http://ssp-standard.org/SSP1/SystemStructureDescription",
    ("http://ssp-standard.org/SSP1/SystemStructureCommon"),
)
_SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
_OSPA = "http://opensimulationplatform.com/SSP/OSPAnnotations"
_OMS = "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"
SSP_NAME = "vereniki.ssp"
OMS_SSP_NAME = "vereniki-omsimulator.ssp"
HOSTS = ("omsimulator",)
"""The engines ``export --for`` writes a variant for, beside the SSP every other engine reads."""


class ExportError(RuntimeError):
    """A file written by the export does not validate; lists every problem."""


def _typed_tag(system: System, instance: str, variable: str) -> str:
    sim = system.simulator(instance)
    return next(v.type for v in sim.model.modelVariables if v.name == variable)


def _value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if isinstance(value, float) else str(value)


def _osp_structure(scenario: Scenario, values: dict[str, dict[str, Any]]) -> bytes:
    system = scenario.system
    root = Element("OspSystemStructure", {"xmlns": OSP_NS, "version": "0.1"})
    SubElement(root, "StartTime").text = repr(system.start_time)
    SubElement(root, "EndTime").text = repr(scenario.duration)
    SubElement(root, "BaseStepSize").text = repr(scenario.step)
    SubElement(root, "Algorithm").text = "fixedStep"
    sims = SubElement(root, "Simulators")
    for sim in system.simulators:
        step = scenario.steps.get(sim.name, sim.step_size or scenario.step)
        element = SubElement(
            sims, "Simulator", {"name": sim.name, "source": sim.source.name, "stepSize": repr(step)}
        )
        given = {**sim.initial_values, **values.get(sim.name, {})}
        if given:
            initial = SubElement(element, "InitialValues")
            for var, value in given.items():
                iv = SubElement(initial, "InitialValue", {"variable": var})
                SubElement(iv, _typed_tag(system, sim.name, var), {"value": _value(value)})
    conns = SubElement(root, "Connections")
    for kind, s1, n1, s2, n2 in system.declared:
        tag, child = (
            ("VariableGroupConnection", "VariableGroup")
            if kind == "group"
            else ("VariableConnection", "Variable")
        )
        conn = SubElement(conns, tag)
        SubElement(conn, child, {"simulator": s1, "name": n1})
        SubElement(conn, child, {"simulator": s2, "name": n2})
    indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root, encoding="utf-8")


def ssd_identifier(name: str) -> str:
    """``name`` as an SSD name OMSimulator accepts: letters, digits and ``_``, not led by a
    digit (``paper-b`` → ``paper_b``)."""
    ident = re.sub(r"\W", "_", name, flags=re.ASCII)
    return ident if ident and not ident[0].isdigit() else f"_{ident}"


def _connectors(system: System, sim: Simulator, given: dict[str, Any]) -> dict[str, str]:
    """The component's connectors, each once (the SSP text: a name is unique within its
    component): its connected variables, then the variables its parameter set binds, each of
    the kind its causality gives."""
    causality = {v.name: v.causality for v in sim.model.modelVariables}
    kinds: dict[str, str] = {}
    for c in system.connections:
        if c.source[0] == sim.name:
            kinds.setdefault(c.source[1], "output")
        if c.target[0] == sim.name:
            kinds.setdefault(c.target[1], "input")
    for var in given:
        kinds.setdefault(var, causality[var])
    return kinds


def _oms_annotation(parent: Element, step: float) -> None:
    """OMSimulator's own SimulationInformation: its fixed-step master at ``step``."""
    note = SubElement(
        SubElement(parent, "ssd:Annotations"), "ssc:Annotation", {"type": "org.openmodelica"}
    )
    info = SubElement(SubElement(note, "oms:Annotations"), "oms:SimulationInformation")
    SubElement(info, "oms:FixedStepMaster", {"description": "oms-ma", "stepSize": repr(step)})


def _ssd(
    scenario: Scenario, values: dict[str, dict[str, Any]], prefix: str, host: str = "osp"
) -> bytes:
    """The SSD of ``scenario``: ``host`` "osp" (libcosim, ecos, the suite: OSP annotations for
    the step sizes) or "omsimulator" (its master annotation on the system, none on components,
    which it rejects)."""
    system = scenario.system
    oms = host == "omsimulator"
    ns = {"xmlns:ssd": _SSD, "xmlns:ssc": _SSC, "xmlns:ssv": _SSV}
    ns.update({"xmlns:oms": _OMS} if oms else {"xmlns:osp": _OSPA})
    name = ssd_identifier(scenario.name)
    root = Element("ssd:SystemStructureDescription", {**ns, "version": "1.0", "name": name})
    sys_el = SubElement(root, "ssd:System", {"name": name})
    elements = SubElement(sys_el, "ssd:Elements")
    for sim in system.simulators:
        comp = SubElement(
            elements,
            "ssd:Component",
            {
                "name": sim.name,
                "type": "application/x-fmu-sharedlibrary",
                "source": f"{prefix}{sim.source.name}",
            },
        )
        given = {**sim.initial_values, **values.get(sim.name, {})}
        connectors = SubElement(comp, "ssd:Connectors")
        for var, kind in _connectors(system, sim, given).items():
            connector = SubElement(connectors, "ssd:Connector", {"name": var, "kind": kind})
            SubElement(connector, f"ssc:{_typed_tag(system, sim.name, var)}")
        if given:
            binding = SubElement(SubElement(comp, "ssd:ParameterBindings"), "ssd:ParameterBinding")
            pset = SubElement(
                SubElement(binding, "ssd:ParameterValues"),
                "ssv:ParameterSet",
                {"version": "1.0", "name": "scenario"},
            )
            params = SubElement(pset, "ssv:Parameters")
            for var, value in given.items():
                p = SubElement(params, "ssv:Parameter", {"name": var})
                SubElement(p, f"ssv:{_typed_tag(system, sim.name, var)}", {"value": _value(value)})
        if not oms:
            step = scenario.steps.get(sim.name, sim.step_size or scenario.step)
            note = SubElement(
                SubElement(comp, "ssd:Annotations"),
                "ssc:Annotation",
                {"type": "com.opensimulationplatform"},
            )
            SubElement(note, "osp:StepSizeHint", {"value": repr(step)})
    connections = SubElement(sys_el, "ssd:Connections")
    for c in system.connections:
        SubElement(
            connections,
            "ssd:Connection",
            {
                "startElement": c.source[0],
                "startConnector": c.source[1],
                "endElement": c.target[0],
                "endConnector": c.target[1],
            },
        )
    if oms:
        _oms_annotation(sys_el, scenario.step)
    experiment = SubElement(
        root,
        "ssd:DefaultExperiment",
        {"startTime": repr(system.start_time), "stopTime": repr(scenario.duration)},
    )
    if not oms:
        note = SubElement(
            SubElement(experiment, "ssd:Annotations"),
            "ssc:Annotation",
            {"type": "com.opensimulationplatform"},
        )
        SubElement(
            SubElement(note, "osp:Algorithm"),
            "osp:FixedStepAlgorithm",
            {"baseStepSize": repr(scenario.step)},
        )
    indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root, encoding="utf-8")


def _libcosim_scenario(scenario: Scenario) -> dict[str, Any]:
    return {
        "description": f"timed events of the scenario {scenario.name}",
        "events": [
            {
                "time": e.time,
                "model": e.instance,
                "variable": e.variable,
                "action": "override",
                "value": e.value,
            }
            for e in scenario.events
        ],
        "end": scenario.duration,
    }


def validate_ssd(data: bytes, name: str = "SystemStructure.ssd") -> list[str]:
    """Problems of an SSD against the SSP 1.0 XSDs that ship with fmpy."""
    import fmpy  # noqa: PLC0415 - only for the location of its schemas

    xsd = Path(fmpy.__file__).parent / "ssp" / "schema" / "SystemStructureDescription.xsd"
    schema = etree.XMLSchema(etree.parse(str(xsd)))
    if schema.validate(etree.fromstring(data)):
        return []
    return [f"{name}: line {e.line}: {e.message}" for e in schema.error_log]


def validate_osp_system(path: Path) -> list[str]:
    """Problems of an OspSystemStructure.xml against libcosim's and the validator's XSDs."""
    problems = []
    for name in ("OspSystemStructure-libcosim.xsd", "OspSystemStructure-validator.xsd"):
        schema = etree.XMLSchema(etree.parse(str(_SCHEMAS / name)))
        if not schema.validate(etree.parse(str(path))):
            problems += [
                f"{path.name} ({name}): line {e.line}: {e.message}" for e in schema.error_log
            ]
    return problems


_README = """# {title}

Exported by `vereniki-cosim export {name}` from the Vereniki co-simulation suite: the
scenario's system ({instances}), its start values, {duration} s at a step of {step} s.
The FMUs and both system files run in libcosim and ecos without the suite installed, and each
FMU alone in FMPy; the FMUs need a Python 3 with {needs}. The whole system in FMPy needs a
co-simulation master: the suite's, `vereniki-cosim run vereniki.ssp` (below).

| file | what |
|---|---|
| `*.fmu`, `*_OspModelDescription.xml` | the FMUs (pythonfmu, FMI 2.0 CS), OSP-IS groups |
| `OspSystemStructure.xml` | the system for OSP libcosim, start values as InitialValues |
| `SystemStructure.ssd`, `vereniki.ssp` | the same as SSP 1.0 (the zip: FMUs in `resources/`) |
{events_row}{oms_row}
## libcosim (Python: libcosimpy)

```python
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver

log_output_level(CosimLogLevel.WARNING)  # libcosim's default level logs every step
execution = CosimExecution.from_osp_config_file("OspSystemStructure.xml")  # or:
# execution = CosimExecution.from_ssp_file("vereniki.ssp", {step_ns})  # step in ns
observer = CosimObserver.create_last_value()
execution.add_observer(observer)
plant = next(s.index for s in execution.slave_infos() if s.name.decode() == "plant")
refs = {{v.name.decode(): v.reference for v in execution.slave_variables(plant)}}
names = ["pose.x", "pose.y", "pose.psi"]
with open("pose.csv", "w") as f:  # the plant's true pose at every step
    f.write("time," + ",".join(names) + "\\n")
    for _ in range({steps}):
        execution.step(1)
        t = execution.status().current_time / 1e9
        values = observer.last_real_values(plant, [refs[n] for n in names])
        f.write(f"{{t}}," + ",".join(map(str, values)) + "\\n")
```

libcosim's fixed-step algorithm steps every FMU and then transfers the values (Jacobi): one
step of delay per connection. The suite's own master reproduces it with
`vereniki-cosim run FILE --algorithm jacobi`.

## libcosim command line (`cosim`)

`cosim run OspSystemStructure.xml -b 0 -d {duration}`{scenario_arg}. `cosim` is a C++ host, so
pythonfmu FMUs need libpython preloaded (see below).

## ecos

```python
from ecospy import EcosSimulation            # ecos loads SSP only
sim = EcosSimulation({step}, ssp_path="vereniki.ssp")
sim.init(parameter_set="scenario")           # without the name ecos ignores the start values
sim.step({steps})
```

Or the `ecos` command line shipped in the ecospy wheel (`ecospy/binaries/ecos`, without the
execute bit: copy it and `chmod +x`), with the host environment below:
`ecos simulate --path vereniki.ssp --startTime 0 --stopTime {stop_cli} --stepSize {step}
--parameterSet scenario`. It runs int(stopTime/stepSize) steps (the half step added keeps the
last one), crashes on runs of fewer than 10 steps, and ignores FMU step statuses: check the
FMUs' log for errors.

## FMPy

Each FMU alone: `fmpy simulate VerenikiPlant.fmu --stop-time {duration}`. The whole system,
with this folder's start values and duration: the suite's master (on fmpy),
`vereniki-cosim run vereniki.ssp` (or `vereniki-cosim run OspSystemStructure.xml`), which
leaves a run folder with the signals, metrics and a report.

## Hosts that are not Python

A pythonfmu FMU runs on the host's Python interpreter. A C, C++ or Java host (the `cosim` and
`ecos` command lines, FMU checkers) must be started with that interpreter's library preloaded
and, if numpy lives in a virtual environment, that environment's site-packages on the path:

```bash
export LD_PRELOAD=/path/to/libpython3.X.so.1.0
export PYTHONPATH=/path/to/venv/lib/python3.X/site-packages
```

Without them the host fails to load the FMU (`undefined symbol: _Py_NoneStruct`) or crashes.
`vereniki-cosim host-env` prints the exact lines for the machine it runs on.
"""


_OMS_README = """
## OMSimulator

`{ssp}` is the system as OMSimulator reads it: identifier names, its own
`org.openmodelica` SimulationInformation annotation (the fixed-step master `oms-ma` at the
scenario's step) and no component annotations (it rejects them). OMSimulator is a C++ host: set
the two lines of "Hosts that are not Python" first, then

```bash
OMSimulator {ssp}
```

Every output of the FMUs declares that it does not depend on an input at a communication point
(`dependencies=""`), and each initial output lists what it is calculated from, so OMSimulator
finds no algebraic loop in the closed loop.
"""


def _container_readme(scenario: Scenario, expose: list[tuple[str, str]], fmi_version: int) -> str:
    outputs = ", ".join(
        f"`{name}` ({inst})" for (inst, _), name in zip(expose, exposed_names(expose), strict=True)
    )
    events = (
        f" The scenario's {len(scenario.events)} timed event(s) are not in it (a container has"
        " no place for them): run the system files for those."
        if scenario.events
        else ""
    )
    instances = ", ".join(s.name for s in scenario.system.simulators)
    about = textwrap.fill(
        f"The whole system ({instances} and their {len(scenario.system.connections)} "
        f"connections) as one FMI {fmi_version}.0 co-simulation FMU, for tools that import a "
        "single FMU (Simulink, Dymola, OpenModelica, FMPy): built by fmu-manipulation-toolbox's "
        f"`fmucontainer` from `{CONTAINER_JSON}`, which carries the scenario's start values. Its "
        f"outputs: {outputs}.{events}",
        width=96,
        break_on_hyphens=False,
    )
    return f"""
## One FMU: `{CONTAINER_NAME}`

{about}

```bash
fmpy simulate {CONTAINER_NAME} --stop-time {scenario.duration} --output-interval {scenario.step}
```

It steps the FMUs side by side, exchanges the values after each step and passes the initial
outputs around the loop in initialization mode, as the suite's Jacobi master does
(`vereniki-cosim run FILE --algorithm jacobi`: the same trajectory). A non-Python host needs
the lines of "Hosts that are not Python" (the FMUs inside are pythonfmu).
"""


def _host_needs(fmus: list[Path]) -> str:
    """What the FMUs' ``resources/requirements.txt`` ask of the host's Python, in words."""
    extra = []
    for fmu in fmus:
        with zipfile.ZipFile(fmu) as z:
            if "resources/requirements.txt" not in z.namelist():
                continue
            lines = z.read("resources/requirements.txt").decode().splitlines()
        names = [n for n in (line.split("#")[0].strip() for line in lines) if n]
        names = [f"`{n}`" for n in names if not n.startswith("numpy")]
        if names:
            extra.append(f"for `{fmu.name}` also {' and '.join(names)} (its requirements.txt)")
    return "numpy" + (", and " + "; ".join(extra) if extra else "")


def export_scenario(
    scenario: Scenario,
    dest: Path | str,
    hosts: tuple[str, ...] = (),
    container: list[tuple[str, str]] | None = None,
    container_fmi: int = 2,
) -> list[Path]:
    """Write the folder for ``scenario`` into ``dest``; return the files written.

    ``hosts`` adds an SSP variant for each engine named (:data:`HOSTS`): ``omsimulator``
    writes :data:`OMS_SSP_NAME`. ``container`` (the (instance, output) pairs to expose)
    also builds the whole system as one FMU (:mod:`.container`), FMI ``container_fmi``.

    Raises
    ------
    ExportError
        If an OSP file written does not validate against its XSD.
    """
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    values = start_values(scenario)
    written: list[Path] = []
    for sim in scenario.system.simulators:
        osp = sim.source.with_name(f"{sim.model.modelName}_OspModelDescription.xml")
        for src in (sim.source, osp):
            if src.is_file() and src.resolve() != (dest / src.name).resolve():
                shutil.copy2(src, dest / src.name)
            written.append(dest / src.name)
    structure = dest / "OspSystemStructure.xml"
    structure.write_bytes(_osp_structure(scenario, values))
    ssd = dest / "SystemStructure.ssd"
    ssd.write_bytes(_ssd(scenario, values, prefix=""))
    ssp = dest / SSP_NAME
    resources = list(written)  # the FMUs and their OspModelDescriptions
    with zipfile.ZipFile(ssp, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", _ssd(scenario, values, prefix="resources/"))
        for path in resources:
            z.write(path, f"resources/{path.name}")
    written += [structure, ssd, ssp]
    unknown = sorted(set(hosts) - set(HOSTS))
    if unknown:
        raise ValueError(f"no SSP variant for {', '.join(unknown)} (known: {', '.join(HOSTS)})")
    if "omsimulator" in hosts:
        oms = dest / OMS_SSP_NAME
        with zipfile.ZipFile(oms, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr(
                "SystemStructure.ssd",
                _ssd(scenario, values, prefix="resources/", host="omsimulator"),
            )
            for path in resources:
                z.write(path, f"resources/{path.name}")
        written.append(oms)
    if container is not None:
        written += build_container(scenario, dest, container, container_fmi)
    if scenario.events:
        events = dest / "scenario.json"
        events.write_text(json.dumps(_libcosim_scenario(scenario), indent=2) + "\n")
        written.append(events)
    readme = dest / "README.md"
    readme.write_text(
        _README.format(
            title=scenario.title,
            name=scenario.name,
            needs=_host_needs([p for p in written if p.suffix == ".fmu"]),
            duration=scenario.duration,
            step=scenario.step,
            instances=", ".join(s.name for s in scenario.system.simulators),
            step_ns=round(scenario.step * 1e9),
            steps=scenario.macro_steps,
            stop_cli=scenario.duration + scenario.step / 2,
            events_row="| `scenario.json` | the timed events, as a libcosim scenario |\n"
            if scenario.events
            else "",
            scenario_arg=" --scenario scenario.json" if scenario.events else "",
            oms_row=f"| `{OMS_SSP_NAME}` | the same for OMSimulator (its master annotation) |\n"
            if "omsimulator" in hosts
            else "",
        )
        + (_OMS_README.format(ssp=OMS_SSP_NAME) if "omsimulator" in hosts else "")
        + (_container_readme(scenario, container, container_fmi) if container is not None else "")
    )
    written.append(readme)
    problems = validate_osp_system(structure) + validate_ssd(ssd.read_bytes())
    for archive in [p for p in written if p.suffix == ".ssp"]:
        with zipfile.ZipFile(archive) as z:
            problems += validate_ssd(
                z.read("SystemStructure.ssd"), f"{archive.name}/SystemStructure.ssd"
            )
    if container is not None:
        problems += [f"{CONTAINER_NAME}: {p}" for p in fmu_problems(dest / CONTAINER_NAME)]
    if problems:
        raise ExportError("\n".join(problems))
    return written
