"""The exported folder's README works as written: every Python block and command it prints is
run here, in the folder, as a user would, so the README cannot drift from what works.

Not run here: the ``cosim`` command line (OSP's C++ host, not installed on this machine) and the
``ecos`` command line (a binary inside the ecospy wheel that must be copied and made executable:
``tests/test_interop.py::test_ecos_command_line_needs_the_host_env`` runs it as the README says).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from .conftest import ROOT, run_cli

pytestmark = [pytest.mark.fmu, pytest.mark.slow]


@pytest.fixture(scope="module")
def exported(fmu_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("exported") / "paper-a"
    proc = run_cli(fmu_dir, "-q", "export", "paper-a", str(folder))
    assert proc.returncode == 0, proc.stderr[-3000:]
    return folder


def _python_blocks(readme: str) -> list[str]:
    return re.findall(r"```python\n(.*?)```", readme, flags=re.S)


def _commands(readme: str, program: str) -> list[str]:
    """The inline commands of ``program`` (`` `program ...` ``) outside the fenced blocks."""
    prose = re.sub(r"```.*?```", "", readme, flags=re.S)
    spans = re.findall(r"`([^`]+)`", prose)
    return [" ".join(c.split()) for c in spans if c.startswith(f"{program} ")]


def test_the_readme_says_what_runs_where(exported: Path) -> None:
    readme = (exported / "README.md").read_text()
    assert "Every file here runs without the suite installed" not in readme
    assert "without the suite installed" in readme
    assert "The whole system in FMPy needs a" in readme


def test_every_python_block_runs_in_the_folder(exported: Path, tmp_path: Path) -> None:
    """libcosimpy (quiet: no log line on standard output or error) writing the pose, and ecospy."""
    blocks = _python_blocks((exported / "README.md").read_text())
    assert len(blocks) == 2
    for i, block in enumerate(blocks):
        script = tmp_path / f"block{i}.py"
        script.write_text(block)
        proc = subprocess.run(
            [sys.executable, str(script)],
            cwd=exported,
            capture_output=True,
            text=True,
            timeout=600,
            check=False,
        )
        assert proc.returncode == 0, f"block {i}:\n{block}\n{proc.stderr[-3000:]}"
        if "libcosimpy" in block:
            assert proc.stdout.count("\n") + proc.stderr.count("\n") < 5, proc.stdout[-2000:]
            pose = pd.read_csv(exported / "pose.csv")
            assert len(pose) == 2140
            assert pose["time"].iloc[-1] == pytest.approx(107.0)
            assert pose["pose.x"].iloc[-1] ** 2 + pose["pose.y"].iloc[-1] ** 2 < 25.0  # inside


def test_every_vereniki_cosim_command_runs(exported: Path, fmu_dir: Path, tmp_path: Path) -> None:
    """``vereniki-cosim run vereniki.ssp`` and ``… OspSystemStructure.xml``, from the folder: the
    same run as the scenario's (the exported start values and duration)."""
    commands = _commands((exported / "README.md").read_text(), "vereniki-cosim")
    runs = [c for c in commands if c.startswith("vereniki-cosim run ") and "FILE" not in c]
    assert {c.split()[2] for c in runs} == {"vereniki.ssp", "OspSystemStructure.xml"}
    reference = run_cli(fmu_dir, "-q", "run", "paper-a", "--no-plots", "--out", str(tmp_path / "r"))
    assert reference.returncode == 0, reference.stderr[-2000:]
    expected = pd.read_csv(tmp_path / "r" / "signals.csv")
    for k, command in enumerate(runs):
        out = tmp_path / f"run{k}"
        args = [*command.split()[1:], "-q", "--no-plots", "--out", str(out)]
        proc = subprocess.run(
            [sys.executable, "-m", "orchestrator", *args],
            cwd=exported,
            env={**os.environ, "VERENIKI_FMU_DIR": str(fmu_dir), "PYTHONPATH": str(ROOT)},
            capture_output=True,
            text=True,
            timeout=600,
            check=False,
        )
        assert proc.returncode == 0, f"{command}:\n{proc.stderr[-3000:]}"
        got = pd.read_csv(out / "signals.csv")
        pd.testing.assert_frame_equal(got, expected)


def _fmpy(command: str, folder: Path, out: Path) -> pd.DataFrame:
    """``fmpy ARGS`` as the README prints it, run in ``folder``, its result to ``out``."""
    proc = subprocess.run(
        [sys.executable, "-m", "fmpy.cli", *command.split()[1:], "--output-file", str(out)],
        cwd=folder,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    return pd.read_csv(out)


def test_the_fmpy_command_runs(exported: Path, tmp_path: Path) -> None:
    [command] = _commands((exported / "README.md").read_text(), "fmpy")
    assert len(_fmpy(command, exported, tmp_path / "p.csv")) > 1


def test_the_container_command_runs(fmu_dir: Path, tmp_path: Path) -> None:
    """With ``--container --for omsimulator`` the README adds the container's FMPy command
    (run here) and OMSimulator's (not installed here: its file is checked in
    ``tests/test_ssp_export.py``)."""
    folder = tmp_path / "paper-a"
    proc = run_cli(
        fmu_dir, "-q", "export", "paper-a", str(folder), "--container", "--for", "omsimulator"
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    readme = (folder / "README.md").read_text()
    blocks = re.findall(r"```bash\n(.*?)```", readme, flags=re.S)
    [container] = [b.strip() for b in blocks if b.startswith("fmpy simulate vereniki.fmu")]
    assert "OMSimulator vereniki-omsimulator.ssp" in readme
    run = _fmpy(container, folder, tmp_path / "c.csv")
    assert list(run.columns)[:4] == ["time", "pose.x", "pose.y", "pose.psi"]
    assert len(run) == 2141  # 107 s at 0.05 s, and t = 0
