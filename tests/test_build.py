"""build_fmus.py: clean builds, self-contained FMUs, distinct GUIDs, loud verification."""

from __future__ import annotations

import dataclasses
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest
from fmpy import read_model_description

from fmus.build import BuildError, build_all, verify_fmu
from fmus.catalogue import CATALOGUE, Contract, FmuSpec
from fmus.fmi.osp import OspGroup, OspVariable, osp_model_description

from .conftest import ROOT, run_fmus
from .test_plant_fmu import COMMANDS, OUTPUTS, H, numerics_loop

pytestmark = pytest.mark.fmu
PLANT = CATALOGUE[0]


def _copy_fmu(fmu_dir: Path, dest: Path) -> Path:
    for name in ("VerenikiPlant.fmu", "VerenikiPlant_OspModelDescription.xml"):
        shutil.copy2(fmu_dir / name, dest / name)
    return dest / "VerenikiPlant.fmu"


def test_cli_builds_every_fmu_and_says_so(tmp_path: Path) -> None:
    proc = subprocess.run(
        [sys.executable, "build_fmus.py", "--dest", str(tmp_path)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    for spec in CATALOGUE:
        assert (tmp_path / f"{spec.model_name}.fmu").is_file()
        assert (tmp_path / f"{spec.model_name}_OspModelDescription.xml").is_file()
        assert f"{spec.model_name}.fmu" in proc.stdout


def test_cli_rejects_an_unknown_fmu_name(tmp_path: Path) -> None:
    proc = subprocess.run(
        [sys.executable, "build_fmus.py", "--dest", str(tmp_path), "--only", "NoSuchFmu"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2  # a mistake of the command line
    assert "NoSuchFmu" in proc.stderr
    assert "VerenikiPlant" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_fmu_is_self_contained(fmu_dir: Path) -> None:
    with zipfile.ZipFile(fmu_dir / "VerenikiPlant.fmu") as z:
        names = z.namelist()
        entry = z.read("resources/slavemodule.txt").decode().strip()
    package = entry.removesuffix("_vereniki_plant")
    assert package.startswith("vereniki_")
    assert len(package) == len("vereniki_") + 12
    carried = {
        n.split(f"resources/{package}/", 1)[1]
        for n in names
        if n.startswith(f"resources/{package}/")
    }
    assert {
        "numerics/plant.py",
        "numerics/parameters.py",
        "fmi/slave.py",
        "fmi/units.py",
        "plant/vereniki_plant.py",
    } <= carried
    assert "fmi/osp.py" not in carried  # build-time only (needs lxml)
    assert "build.py" not in carried
    assert "catalogue.py" not in carried
    assert not [n for n in names if "__pycache__" in n]
    assert "documentation/README.md" in names


def test_same_sources_give_the_same_guid(fmu_dir: Path, tmp_path: Path) -> None:
    build_all(tmp_path)
    first = read_model_description(str(fmu_dir / "VerenikiPlant.fmu")).guid
    assert read_model_description(str(tmp_path / "VerenikiPlant.fmu")).guid == first


def test_fmu_runs_its_own_code_when_another_build_was_loaded_first(
    fmu_dir: Path, tmp_path: Path
) -> None:
    """A build from modified sources and the original, in one process: each runs its code."""
    tree = tmp_path / "tree"
    shutil.copytree(ROOT / "fmus", tree / "fmus", ignore=shutil.ignore_patterns("__pycache__"))
    hydro = tree / "fmus" / "numerics" / "hydrodynamics.py"
    source = hydro.read_text()
    assert "m11 = mass + 3.0 * added_mass" in source
    hydro.write_text(source.replace("m11 = mass + 3.0 * added_mass", "m11 = 2.0 * mass"))
    other = tmp_path / "other"
    subprocess.run(
        [
            sys.executable,
            "-c",
            "from fmus.build import build_all; import sys; build_all(sys.argv[1])",
            str(other),
        ],
        cwd=tree,
        check=True,
        timeout=300,
    )
    guids = {read_model_description(str(d / "VerenikiPlant.fmu")).guid for d in (fmu_dir, other)}
    assert len(guids) == 2
    run = {"inputs": COMMANDS, "steps": 100, "step_size": H, "outputs": OUTPUTS}
    result = run_fmus(
        [
            {"fmu": str(other / "VerenikiPlant.fmu"), "instance": "modified", **run},
            {"fmu": str(fmu_dir / "VerenikiPlant.fmu"), "instance": "plant", **run},
        ],
        tmp_path,
    )
    modified, original = (np.array(r["trajectory"]) for r in result["runs"])
    np.testing.assert_allclose(original, numerics_loop({}, COMMANDS, 100), rtol=0, atol=1e-12)
    u = OUTPUTS.index("velocity.u")
    assert abs(modified[-1, u] - original[-1, u]) > 1e-3  # a lighter model: another trajectory


def test_verify_reports_a_missing_contract_variable(fmu_dir: Path, tmp_path: Path) -> None:
    fmu = _copy_fmu(fmu_dir, tmp_path)
    spec = dataclasses.replace(
        PLANT,
        contract=(
            *PLANT.contract,
            Contract("pose.z", "output", "Real", "m"),
            Contract("pose.x", "output", "Real", "km"),
        ),
    )
    with pytest.raises(BuildError) as info:
        verify_fmu(spec, fmu)
    text = str(info.value)
    assert "contract variable pose.z is missing" in text
    assert "contract variable pose.x: expected ('output', 'Real', 'km')" in text


def test_verify_reports_a_bad_zip(fmu_dir: Path, tmp_path: Path) -> None:
    fmu = _copy_fmu(fmu_dir, tmp_path)
    broken = tmp_path / "broken.fmu"
    with zipfile.ZipFile(fmu) as zin, zipfile.ZipFile(broken, "w") as zout:
        for item in zin.infolist():
            if item.filename != "resources/slavemodule.txt":
                zout.writestr(item, zin.read(item))
        zout.writestr("resources/numerics/__pycache__/plant.cpython-311.pyc", b"")
        zout.writestr("resources/random.py", b"")
    with pytest.raises(BuildError) as info:
        verify_fmu(PLANT, broken)  # its OspModelDescription is the one copied beside it
    text = str(info.value)
    assert "missing resources/slavemodule.txt in the zip" in text
    assert "stray cache file resources/numerics/__pycache__/plant.cpython-311.pyc" in text
    assert "resources/random shadows the standard library" in text


def _rewrite_model_description(fmu: Path, dest: Path, edit: object) -> Path:
    """A copy of ``fmu`` at ``dest`` whose modelDescription.xml went through ``edit(root)``."""
    with zipfile.ZipFile(fmu) as zin, zipfile.ZipFile(dest, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item)
            if item.filename == "modelDescription.xml":
                root = ElementTree.fromstring(data)
                edit(root)  # type: ignore[operator]
                data = ElementTree.tostring(root, encoding="utf-8")
            zout.writestr(item, data)
    return dest


@pytest.mark.parametrize("spec", CATALOGUE, ids=lambda s: s.model_name)
def test_fmutool_check_finds_every_fmu_compliant(spec: FmuSpec, fmu_dir: Path) -> None:
    """The command line a user runs: schema, causality/variability/initial tables, structure."""
    proc = subprocess.run(
        [str(Path(sys.executable).with_name("fmutool")), "-input",
         str(fmu_dir / f"{spec.model_name}.fmu"), "-check"],
        capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip
    text = proc.stdout + proc.stderr
    assert proc.returncode == 0, text
    assert "This FMU seems to be compliant with FMI-2.0." in text
    assert "No semantic error against the FMI-2 standard." in text
    assert "ERROR" not in text, text
    assert "WARNING" not in text, text


@pytest.mark.parametrize("spec", CATALOGUE, ids=lambda s: s.model_name)
def test_every_variable_writes_its_variability(spec: FmuSpec, fmu_dir: Path) -> None:
    """A strict reader (sim-explorer) does not apply FMI's default ``continuous``."""
    with zipfile.ZipFile(fmu_dir / f"{spec.model_name}.fmu") as z:
        root = ElementTree.fromstring(z.read("modelDescription.xml"))
    variables = root.findall("ModelVariables/ScalarVariable")
    assert variables
    assert [v.get("name") for v in variables if v.get("variability") is None] == []
    reals = {v.get("name"): v.get("variability") for v in variables if v.find("Real") is not None}
    inputs_outputs = {v.get("name") for v in variables if v.get("causality") in ("input", "output")}
    assert {reals[n] for n in reals if n in inputs_outputs} == {"continuous"}
    parameters = [v for v in variables if v.get("causality") == "parameter"]
    assert {(v.get("variability"), v.get("initial")) for v in parameters} == {("fixed", "exact")}


def test_verify_reports_what_fmutool_finds(fmu_dir: Path, tmp_path: Path) -> None:
    def edit(root: ElementTree.Element) -> None:
        outputs = root.find("ModelStructure/Outputs")
        assert outputs is not None
        outputs.remove(outputs[0])  # pose.x, the first output

    fmu = _copy_fmu(fmu_dir, tmp_path)
    broken = _rewrite_model_description(fmu, tmp_path / "broken.fmu", edit)
    shutil.copy2(broken, fmu)
    with pytest.raises(BuildError) as info:
        verify_fmu(PLANT, fmu)
    assert "fmutool -check: Output 'pose.x' is not listed in <Outputs>" in str(info.value)


def test_verify_reports_a_dependency_on_no_known(fmu_dir: Path, tmp_path: Path) -> None:
    """What neither validator checks: an output fed by a parameter between steps, an initial
    output fed by another output."""

    def edit(root: ElementTree.Element) -> None:
        index = {v.get("name"): str(i + 1) for i, v in enumerate(root.iter("ScalarVariable"))}
        first = root.find("ModelStructure/Outputs/Unknown")
        initial = root.find("ModelStructure/InitialUnknowns/Unknown")
        assert first is not None
        assert initial is not None
        first.attrib.update(dependencies=index["mass"], dependenciesKind="dependent")
        initial.attrib.update(dependencies=index["pose.y"], dependenciesKind="dependent")

    fmu = _copy_fmu(fmu_dir, tmp_path)
    shutil.copy2(_rewrite_model_description(fmu, tmp_path / "broken.fmu", edit), fmu)
    with pytest.raises(BuildError) as info:
        verify_fmu(PLANT, fmu)
    text = str(info.value)
    assert 'output pose.x does not declare dependencies=""' in text
    assert "initial unknown pose.x depends on pose.y, not a known of initialization" in text


def test_verify_reports_a_bad_osp_group(fmu_dir: Path, tmp_path: Path) -> None:
    fmu = _copy_fmu(fmu_dir, tmp_path)
    bad = (
        OspGroup("Force", "thrust_A", (OspVariable("jet_thrust.A", "N.m"),)),
        OspGroup(
            "LinearDisplacement",
            "mixed",
            (OspVariable("pose.x", "m", "x"), OspVariable("pose_meas.y", "m", "x")),
        ),
    )
    spec = dataclasses.replace(PLANT, osp_groups=bad)
    (tmp_path / "VerenikiPlant_OspModelDescription.xml").write_bytes(osp_model_description(bad))
    with pytest.raises(BuildError) as info:
        verify_fmu(spec, fmu)
    text = str(info.value)
    assert "thrust_A" in text
    assert "jet_thrust.A" in text
    assert "mixed" in text


def test_many_instances_of_every_fmu_in_one_process(fmu_dir: Path, tmp_path: Path) -> None:
    """pythonfmu 0.7 loses a reference to the entry module's dict per instance (see build.py):
    without the pin in the entry module the second instance of an FMU crashes the host."""
    runs = [
        {
            "fmu": str(fmu_dir / f"{spec.model_name}.fmu"),
            "instance": f"{spec.model_name}{i}",
            "steps": 3,
            "step_size": H,
            "outputs": [],
        }
        for spec in CATALOGUE
        for i in range(4)
    ]
    result = run_fmus(runs, tmp_path)
    assert [r["error"] for r in result["runs"]] == [None] * len(runs)
    assert all(len(r["trajectory"]) == 4 for r in result["runs"])


def test_failed_instances_are_freed_safely(fmu_dir: Path, tmp_path: Path) -> None:
    """pythonfmu 0.7 releases the slave's references twice after a Python exception (once when
    it reports fmi2Fatal, once in freeInstance); SuiteSlave pins one more of each. Without the
    pin this very run segfaults in the garbage collector (measured on a build without it)."""
    fmu = str(fmu_dir / "BacksteppingController.fmu")
    nan_at_2 = [[2, {"pose_meas.y": float("nan")}], [3, {"pose_meas.y": 0.0}]]
    result = run_fmus([
        {"fmu": fmu, "instance": "bad", "parameters": {"variant": 0, "gains_b.tau2": -1.0},
         "steps": 1, "step_size": H, "outputs": ["tau_cmd.Fx"]},
        {"fmu": fmu, "instance": "refused", "events": nan_at_2, "steps": 6, "step_size": H,
         "outputs": ["tau_cmd.Fx"], "continue_on_error": True},
    ], tmp_path)  # fmt: skip
    assert [r["failed_at"] for r in result["runs"]] == [0, 3]
    assert len(result["runs"][1]["trajectory"]) == 7
