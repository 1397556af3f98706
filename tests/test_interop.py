"""The FMUs in third-party engines: the exported paper-b run in libcosim (from the
OspSystemStructure.xml and from the .ssp), in ecos (ecospy and its command line) and in the
suite's own master in Jacobi mode from each file — the same trajectory at every step.

Every engine runs in a fresh subprocess. The third-party runners in ``tests/interop/`` import
only the engine's Python package, never the project's code.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from lxml import etree

from orchestrator.engine.export import validate_osp_system, validate_ssd
from orchestrator.engine.scenario import load_scenario
from orchestrator.engine.system import SystemError, read_osp_system

from .conftest import ROOT, run_cli

pytestmark = [pytest.mark.fmu, pytest.mark.slow]
INTEROP = Path(__file__).resolve().parent / "interop"
POSE = ["plant.pose.x", "plant.pose.y", "plant.pose.psi"]
RECORD = [*POSE, "plant.energy.thrust_squared"]
DURATION, STEP = 107.0, 0.05  # the whole exported paper-b run
BLOCK = "import sys, runpy\n" + (
    "class B:\n"
    "    def find_spec(self, name, path=None, target=None):\n"
    "        if name.split('.')[0] in ('fmus', 'orchestrator'):\n"
    "            raise ModuleNotFoundError(name + ' is not installed here', name=name)\n"
    "sys.meta_path.insert(0, B())\n"
    "sys.argv = sys.argv[1:]\n"
    "runpy.run_path(sys.argv[0], run_name='__main__')\n"
)  # runs a script with the project's packages made unimportable: a third party's machine


def _env(fmu_dir: Path) -> dict[str, str]:
    return {**os.environ, "VERENIKI_FMU_DIR": str(fmu_dir)}


def _export(scenario: str, fmu_dir: Path, out: Path) -> Path:
    proc = run_cli(fmu_dir, "-q", "export", scenario, str(out), timeout=300)
    assert proc.returncode == 0, proc.stderr
    return out


@pytest.fixture(scope="module")
def exported(fmu_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _export("paper-b", fmu_dir, tmp_path_factory.mktemp("export"))


@pytest.fixture(scope="module")
def exported_mpc(fmu_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """paper-mpc exported: the model-based MPC (OSQP in the engines' Python) in the loop."""
    return _export("paper-mpc", fmu_dir, tmp_path_factory.mktemp("export-mpc"))


def _third_party(script: str, *args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", BLOCK, str(INTEROP / script), *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )


def _engine(script: str, config: Path, out: Path) -> pd.DataFrame:
    """A third-party runner's CSV of RECORD at every step of the exported run."""
    args = ["--step", str(STEP), "--duration", str(DURATION), "--record", *RECORD]
    proc = _third_party(script, str(config), str(out), *args, cwd=config.parent)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return pd.read_csv(out)


def _libcosim(config: Path, out: Path) -> pd.DataFrame:
    return _engine("libcosim_run.py", config, out)


def _ours(config: Path, fmu_dir: Path, tmp: Path) -> pd.DataFrame:
    scenario = tmp / f"jacobi-{config.suffix[1:]}.toml"
    scenario.write_text(
        f'title = "exported, Jacobi"\nsystem = "{config}"\nduration = {DURATION}\n'
        f'step = {STEP}\nalgorithm = "jacobi"\n[record.variables]\n'
        'plant = ["pose.*", "energy.thrust_squared"]\n'
    )
    out = tmp / f"run-{config.suffix[1:]}"
    proc = subprocess.run(
        [sys.executable, "-m", "orchestrator", "-q", "run", str(scenario), "--out", str(out)],
        cwd=ROOT,
        env=_env(fmu_dir),
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    return pd.read_csv(out / "signals.csv")


def _same_trajectory(a: pd.DataFrame, b: pd.DataFrame) -> None:
    assert len(a) == len(b) == round(DURATION / STEP) + 1
    np.testing.assert_allclose(a["time"], b["time"], rtol=0, atol=1e-9)
    for col in POSE:  # within 1e-9 m / 1e-9 rad at every recorded step
        np.testing.assert_allclose(a[col], b[col], rtol=0, atol=1e-9, err_msg=col)
    np.testing.assert_allclose(a[RECORD[-1]], b[RECORD[-1]], rtol=1e-9)


def test_export_folder_is_complete_and_valid(exported: Path) -> None:
    names = {p.name for p in exported.iterdir()}
    for model in ("VerenikiPlant", "BacksteppingController", "ThrustAllocator"):
        assert {f"{model}.fmu", f"{model}_OspModelDescription.xml"} <= names
    assert {"OspSystemStructure.xml", "SystemStructure.ssd", "vereniki.ssp", "README.md"} <= names
    assert validate_osp_system(exported / "OspSystemStructure.xml") == []
    assert validate_ssd((exported / "SystemStructure.ssd").read_bytes()) == []
    root = etree.parse(str(exported / "OspSystemStructure.xml")).getroot()
    ns = {"o": "http://opensimulationplatform.com/MSMI/OSPSystemStructure"}
    assert root.findtext("o:Algorithm", namespaces=ns) == "fixedStep"
    assert root.findall(".//o:VariableGroupConnection", ns)  # groups kept where they help
    text = (exported / "SystemStructure.ssd").read_text()
    for prefix in (
        "<ssd:SystemStructureDescription",
        "<ssc:Real",
        "<ssv:ParameterSet",
        "<osp:FixedStepAlgorithm",
        "<osp:StepSizeHint",
    ):
        assert prefix in text
    assert 'xmlns="' not in text  # libcosim's SSP parser matches literal prefixes only
    with zipfile.ZipFile(exported / "vereniki.ssp") as z:
        inside = set(z.namelist())
    assert {"SystemStructure.ssd", "resources/VerenikiPlant.fmu"} <= inside
    params = etree.parse(str(exported / "SystemStructure.ssd")).getroot()
    first = params.find(".//{*}Component[@name='controller']//{*}ParameterSet")
    assert first is not None  # the scenario's values are each component's first parameter set
    assert any(p.get("name") == "variant" for p in first.iter("{*}Parameter"))


def test_mismatched_group_connection_is_reported(exported: Path, tmp_path: Path) -> None:
    for f in exported.iterdir():
        if f.suffix in (".fmu", ".xml"):
            shutil.copy2(f, tmp_path / f.name)
    bad = (
        (tmp_path / "OspSystemStructure.xml")
        .read_text()
        .replace(
            '<VariableGroup simulator="controller" name="pose_meas"',
            '<VariableGroup simulator="controller" name="velocity_meas"',
            1,
        )
    )
    (tmp_path / "OspSystemStructure.xml").write_text(bad)
    with pytest.raises(SystemError) as info:
        read_osp_system(tmp_path / "OspSystemStructure.xml")
    text = str(info.value)
    assert "differ in group type (LinearDisplacement and LinearVelocity)" in text
    assert "differ in unit (m and m/s)" in text


def test_same_trajectory_in_libcosim_and_our_jacobi_from_both_files(
    exported: Path, fmu_dir: Path, tmp_path: Path
) -> None:
    ours_osp = _ours(exported / "OspSystemStructure.xml", fmu_dir, tmp_path)
    ours_ssp = _ours(exported / "vereniki.ssp", fmu_dir, tmp_path)
    lib_osp = _libcosim(exported / "OspSystemStructure.xml", tmp_path / "lib-osp.csv")
    lib_ssp = _libcosim(exported / "vereniki.ssp", tmp_path / "lib-ssp.csv")
    _same_trajectory(ours_osp, ours_ssp)
    _same_trajectory(lib_osp, lib_ssp)
    _same_trajectory(ours_osp, lib_osp)


def _ecos(ssp: Path, out: Path) -> pd.DataFrame:
    return _engine("ecos_run.py", ssp, out)


def _ecos_cli(ssp: Path, out: Path, host_env: bool) -> subprocess.CompletedProcess[str]:
    args = [
        "run",
        str(ssp),
        str(out),
        "--duration",
        str(DURATION),
        "--step",
        str(STEP),
        "--record",
        *RECORD,
    ] + ([] if host_env else ["--no-host-env"])
    env = {k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "PYTHONPATH")}
    return subprocess.run(
        [sys.executable, "-c", BLOCK, str(INTEROP / "ecos_cli.py"), *args],
        cwd=ssp.parent,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )


def test_the_mpc_runs_the_same_in_libcosim_ecos_and_our_jacobi(
    exported_mpc: Path, fmu_dir: Path, tmp_path: Path
) -> None:
    ours = _ours(exported_mpc / "OspSystemStructure.xml", fmu_dir, tmp_path)
    lib = _libcosim(exported_mpc / "OspSystemStructure.xml", tmp_path / "lib-osp.csv")
    ecos = _ecos(exported_mpc / "vereniki.ssp", tmp_path / "ecos.csv")
    _same_trajectory(ours, lib)
    _same_trajectory(lib, ecos)
    readme = (exported_mpc / "README.md").read_text()  # what the host needs beyond numpy
    assert "for `ModelBasedMpcController.fmu` also `osqp>=1.0` and `scipy`" in readme


def test_same_trajectory_in_ecos(exported: Path, tmp_path: Path) -> None:
    lib = _libcosim(exported / "vereniki.ssp", tmp_path / "lib.csv")
    ecos = _ecos(exported / "vereniki.ssp", tmp_path / "ecos.csv")
    # measured: 1.2e-12 m at most; ecos sums its time step by step, libcosim counts nanoseconds
    _same_trajectory(lib, ecos)


def test_ecos_command_line_needs_the_host_env(exported: Path, tmp_path: Path) -> None:
    """The ecos CLI is a C++ host: the pythonfmu FMUs load only with libpython preloaded."""
    ok = _ecos_cli(exported / "vereniki.ssp", tmp_path / "with", host_env=True)
    assert ok.returncode == 0, ok.stderr[-3000:]
    cli = pd.read_csv(tmp_path / "with" / "ecos_cli.csv")
    lib = _libcosim(exported / "vereniki.ssp", tmp_path / "lib.csv")
    assert len(cli) == len(lib)
    for col in POSE:  # its CSV has 6 decimals: equal to that precision
        np.testing.assert_allclose(cli[col], lib[col], rtol=0, atol=1e-6, err_msg=col)
    bad = _ecos_cli(exported / "vereniki.ssp", tmp_path / "without", host_env=False)
    assert bad.returncode != 0
    assert "undefined symbol" in bad.stderr + bad.stdout


def test_scenario_from_the_exported_ssp_loads(exported: Path, fmu_dir: Path) -> None:
    scenario_file = exported / "mine.toml"
    scenario_file.write_text('duration = 1.0\nstep = 0.05\nsystem = "vereniki.ssp"\n')
    scenario = load_scenario(scenario_file)
    controller = scenario.system.simulator("controller")
    assert controller.initial_values["variant"] == 2  # the exported start values came along


def test_events_become_a_libcosim_scenario(fmu_dir: Path, tmp_path: Path) -> None:
    scenario = tmp_path / "moving.toml"
    scenario.write_text(
        "duration = 10.0\nstep = 0.05\n[[events]]\ntime = 4.0\n"
        'instance = "controller"\nvariable = "reference.x"\nvalue = 2.0\n'
    )
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, "-m", "orchestrator", "-q", "export", str(scenario), str(out)],
        cwd=ROOT,
        env=_env(fmu_dir),
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    events = json.loads((out / "scenario.json").read_text())
    assert events["end"] == 10.0
    assert events["events"] == [
        {
            "time": 4.0,
            "model": "controller",
            "variable": "reference.x",
            "action": "override",
            "value": 2.0,
        }
    ]
    assert "--scenario scenario.json" in (out / "README.md").read_text()


def test_host_env_prints_an_existing_libpython(fmu_dir: Path) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "orchestrator", "host-env"],
        cwd=ROOT,
        env=_env(fmu_dir),
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    lines = dict(line.removeprefix("export ").split("=", 1) for line in proc.stdout.splitlines())
    assert Path(lines["LD_PRELOAD"]).is_file()
    assert "libpython" in Path(lines["LD_PRELOAD"]).name
    assert (Path(lines["PYTHONPATH"]) / "numpy").is_dir()
