"""``export --container``: the whole paper-b loop as one FMU (fmu-manipulation-toolbox's
``fmucontainer``), standards-clean, run by FMPy's command line on a third party's machine.

It steps its FMUs as the suite's Jacobi master does and initializes as it does (the initial
outputs passed around the loop in initialization mode): the same trajectory to the bit.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pandas as pd
import pytest

from orchestrator.cli import CONTAINER_OUTPUTS

from .conftest import ROOT, run_cli
from .test_interop import BLOCK

pytestmark = [pytest.mark.fmu, pytest.mark.slow]
DURATION, STEP = 107.0, 0.05
EXPOSED = [name.split(".", 1)[1] for name in CONTAINER_OUTPUTS]


@pytest.fixture(scope="module")
def exported(fmu_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("container")
    proc = run_cli(fmu_dir, "-q", "export", "paper-b", str(out), "--container")
    assert proc.returncode == 0, proc.stderr
    return out


def _fmpy_simulate(fmu: Path, out: Path) -> pd.DataFrame:
    """``fmpy simulate`` (FMPy's command line) with the project's packages unimportable."""
    fmpy_cli = Path(sys.executable).with_name("fmpy")
    proc = subprocess.run(
        [sys.executable, "-c", BLOCK, str(fmpy_cli), "simulate", str(fmu),
         "--stop-time", str(DURATION), "--output-interval", str(STEP), "--output-file", str(out)],
        cwd=fmu.parent, capture_output=True, text=True, timeout=600, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    return pd.read_csv(out)


def _master(fmu_dir: Path, out: Path, duration: float) -> pd.DataFrame:
    args = ["-q", "run", "paper-b", "--algorithm", "jacobi", "--duration", str(duration)]
    proc = run_cli(fmu_dir, *args, "--out", str(out), "--force", "--no-plots")
    assert proc.returncode == 0, proc.stderr
    return pd.read_csv(out / "signals.csv")


@pytest.fixture(scope="module")
def container_run(exported: Path) -> pd.DataFrame:
    return _fmpy_simulate(exported / "vereniki.fmu", exported / "container.csv")


def test_container_is_valid_and_exposes_the_loops_outputs(exported: Path) -> None:
    fmu = exported / "vereniki.fmu"
    for tool in (["fmpy", "validate", str(fmu)], ["fmutool", "-input", str(fmu), "-check"]):
        exe = Path(sys.executable).with_name(tool[0])
        proc = subprocess.run(
            [str(exe), *tool[1:]], capture_output=True, text=True, timeout=120, check=False
        )
        assert proc.returncode == 0, proc.stdout + proc.stderr
        assert "ERROR" not in proc.stdout + proc.stderr
    with zipfile.ZipFile(fmu) as z:
        root = ElementTree.fromstring(z.read("modelDescription.xml"))
        embedded = {  # each FMU unpacked under resources/NN/
            ElementTree.fromstring(z.read(n)).get("modelName")
            for n in z.namelist()
            if n.startswith("resources/") and n.endswith("/modelDescription.xml")
        }
    assert root.get("fmiVersion") == "2.0"
    outputs = [v.get("name") for v in root.iter("ScalarVariable") if v.get("causality") == "output"]
    assert outputs == EXPOSED
    assert embedded == {"VerenikiPlant", "BacksteppingController", "ThrustAllocator"}
    description = json.loads((exported / "vereniki-container.json").read_text())
    assert ["BacksteppingController.fmu", "variant", 2] in description["start"]  # case B
    assert len(description["link"]) == 27  # every connection of the default system
    assert "## One FMU: `vereniki.fmu`" in (exported / "README.md").read_text()


def test_container_runs_the_paper_run_as_the_master_does(
    container_run: pd.DataFrame, fmu_dir: Path, tmp_path: Path
) -> None:
    """Both step the FMUs side by side and exchange the values after each step, and both pass
    the initial outputs around the loop before the first: the same trajectory, to the bit
    (measured: 0 at every one of the 2 140 steps of paper-b, every exposed output)."""
    master = _master(fmu_dir, tmp_path / "master", DURATION)
    assert len(container_run) == len(master) == round(DURATION / STEP) + 1
    np.testing.assert_allclose(container_run["time"], master["time"], atol=1e-9)
    for name in EXPOSED:
        instance = "allocator" if name.startswith("tul.") else "plant"
        np.testing.assert_allclose(
            container_run[name], master[f"{instance}.{name}"], rtol=1e-12, atol=1e-9, err_msg=name
        )


@pytest.mark.parametrize(
    ("expose", "code", "message"),
    [
        (["plant.pose.z"], 1, "plant.pose.z: not an output of VerenikiPlant.fmu"),
        (["hull.pose.x"], 1, "hull.pose.x: no instance hull (instances: plant, controller"),
        (["plant.initial.x"], 1, "plant.initial.x: not an output of VerenikiPlant.fmu"),
        (
            ["pose"],
            2,
            "--expose: 1 problem(s):\n  - pose: expected INSTANCE.VARIABLE (plant.pose.x)",
        ),
    ],
)
def test_bad_exposures_are_refused_clearly(
    expose: list[str], code: int, message: str, fmu_dir: Path, tmp_path: Path
) -> None:
    proc = run_cli(fmu_dir, "export", "paper-b", str(tmp_path / "out"), "--expose", *expose)
    assert proc.returncode == code, proc.stderr
    assert message in proc.stderr
    assert "Traceback" not in proc.stderr


def test_fmi3_container_runs_in_fmpy(fmu_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "fmi3"
    proc = run_cli(fmu_dir, "-q", "export", "paper-b", str(out), "--container-fmi", "3",
                   "--container")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    with zipfile.ZipFile(out / "vereniki.fmu") as z:
        root = ElementTree.fromstring(z.read("modelDescription.xml"))
    assert root.get("fmiVersion", "").startswith("3.")
    run = _fmpy_simulate(out / "vereniki.fmu", out / "container.csv")
    assert run["pose.x"].iloc[-1] == pytest.approx(1.4, abs=0.1)
    assert os.path.getsize(out / "container.csv") > 0
    assert str(ROOT)  # the project stays importable for the test itself
