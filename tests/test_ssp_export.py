"""The SSP files of every built-in scenario's export: what the SSP text requires beyond its XSD
(a connector name is unique within its component), what OMSimulator requires (identifier
names, its own master annotation, no component annotation), and pyssp-standard's compliance
check, each archive opened read-only (pyssp's default mode rewrites it)."""

from __future__ import annotations

import hashlib
import re
import zipfile
from pathlib import Path

import pytest
from lxml import etree
from pyssp_standard.ssd import SSD
from pyssp_standard.ssp import SSP

from orchestrator.engine.export import OMS_SSP_NAME, SSP_NAME, export_scenario, ssd_identifier
from orchestrator.engine.scenario import builtin_scenarios, load_scenario

pytestmark = pytest.mark.fmu  # reads the built FMUs' model descriptions (loads none)

Q = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "oms": "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd",
}
IDENTIFIER = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


@pytest.fixture(scope="module")
def exports(fmu_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    out = {}
    for name in builtin_scenarios():
        dest = tmp_path_factory.mktemp(name)
        export_scenario(load_scenario(name, (fmu_dir,)), dest, hosts=("omsimulator",))
        out[name] = dest
    return out


def _ssds(folder: Path) -> dict[str, bytes]:
    found = {"SystemStructure.ssd": (folder / "SystemStructure.ssd").read_bytes()}
    for archive in (SSP_NAME, OMS_SSP_NAME):
        with zipfile.ZipFile(folder / archive) as z:
            found[f"{archive}/SystemStructure.ssd"] = z.read("SystemStructure.ssd")
    return found


@pytest.mark.parametrize("scenario", list(builtin_scenarios()))
def test_connectors_are_unique_complete_and_names_are_identifiers(
    scenario: str, exports: dict[str, Path]
) -> None:
    for where, data in _ssds(exports[scenario]).items():
        root = etree.fromstring(data)
        assert root.get("name") == ssd_identifier(scenario), where
        system = root.find("ssd:System", Q)
        assert system is not None
        assert IDENTIFIER.match(root.get("name", "")), where
        assert IDENTIFIER.match(system.get("name", "")), where
        kinds: dict[tuple[str, str], str] = {}
        for comp in system.iterfind("ssd:Elements/ssd:Component", Q):
            names = [c.get("name") for c in comp.iterfind("ssd:Connectors/ssd:Connector", Q)]
            assert len(names) == len(set(names)), f"{where}: {comp.get('name')} repeats one"
            kinds.update(
                ((comp.get("name"), c.get("name")), c.get("kind"))
                for c in comp.iterfind("ssd:Connectors/ssd:Connector", Q)
            )
            bound = [p.get("name") for p in comp.iterfind(".//ssv:Parameter", Q)]
            assert set(bound) <= set(names), f"{where}: a bound variable has no connector"
        for conn in system.iterfind("ssd:Connections/ssd:Connection", Q):
            start = (conn.get("startElement"), conn.get("startConnector"))
            end = (conn.get("endElement"), conn.get("endConnector"))
            assert kinds.get(start) == "output", f"{where}: {start}"
            assert kinds.get(end) == "input", f"{where}: {end}"


def test_a_scenario_name_becomes_an_identifier() -> None:
    assert ssd_identifier("paper-b") == "paper_b"
    assert ssd_identifier("paper-b-tul-printed") == "paper_b_tul_printed"
    assert ssd_identifier("3-jets") == "_3_jets"
    assert ssd_identifier("station_keeping") == "station_keeping"


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.parametrize("scenario", list(builtin_scenarios()))
def test_pyssp_standard_finds_every_file_compliant(scenario: str, exports: dict[str, Path]) -> None:
    folder = exports[scenario]
    before = {p.name: _sha(p) for p in folder.iterdir() if p.suffix in (".ssd", ".ssp")}
    with SSD(folder / "SystemStructure.ssd", mode="r") as ssd:
        ssd.__check_compliance__()  # raises on a schema violation
        assert ssd.check_connections(connector_not_in_system=True) == []
    for archive in (SSP_NAME, OMS_SSP_NAME):
        with SSP(folder / archive, mode="r") as ssp, ssp.system_structure as ssd:
            ssd.__check_compliance__()
            assert ssd.check_connections(connector_not_in_system=True) == []
    after = {p.name: _sha(p) for p in folder.iterdir() if p.suffix in (".ssd", ".ssp")}
    assert after == before  # opened read-only: nothing rewritten


@pytest.mark.parametrize("scenario", ["paper-b", "jet-failure"])
def test_the_omsimulator_variant_follows_its_rules(
    scenario: str, exports: dict[str, Path], fmu_dir: Path
) -> None:
    with zipfile.ZipFile(exports[scenario] / OMS_SSP_NAME) as z:
        root = etree.fromstring(z.read("SystemStructure.ssd"))
        inside = set(z.namelist())
    system = root.find("ssd:System", Q)
    assert system is not None
    assert system.findall("ssd:Elements/ssd:Component/ssd:Annotations", Q) == []
    notes = system.findall("ssd:Annotations/ssc:Annotation", Q)
    assert [n.get("type") for n in notes] == ["org.openmodelica"]
    master = notes[0].find("oms:Annotations/oms:SimulationInformation/oms:FixedStepMaster", Q)
    assert master is not None
    assert float(master.get("stepSize", "nan")) == load_scenario(scenario, (fmu_dir,)).step
    assert "opensimulationplatform" not in etree.tostring(root).decode()
    assert list(system)[-1].tag == f"{{{Q['ssd']}}}Annotations"  # the XSD's place for it
    sources = {c.get("source") for c in system.iterfind("ssd:Elements/ssd:Component", Q)}
    assert sources <= inside  # every FMU is in the archive
