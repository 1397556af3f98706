"""Shared fixtures: one clean build of the FMUs per test session, and a subprocess runner."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from fmus.build import build_all

ROOT = Path(__file__).resolve().parent.parent
RUNNER = Path(__file__).resolve().parent / "fmu_runner.py"


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A fresh ``build_all`` of the suite into a session temporary folder."""
    dest = tmp_path_factory.mktemp("fmus")
    build_all(dest)
    return dest


def run_cli(fmu_dir: Path, *args: str, timeout: float = 600.0) -> subprocess.CompletedProcess[str]:
    """``vereniki-cosim ARGS`` in a fresh interpreter, from the repository, on the FMUs of
    ``fmu_dir`` (``VERENIKI_FMU_DIR``); its output captured as text."""
    return subprocess.run(
        [sys.executable, "-m", "orchestrator", *args],
        cwd=ROOT,
        env={**os.environ, "VERENIKI_FMU_DIR": str(fmu_dir)},
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    )


def run_fmus(
    runs: list[dict[str, Any]],
    tmp_path: Path,
    timeout: float = 300.0,
    block_modules: tuple[str, ...] = ("fmus",),
) -> dict[str, Any]:
    """Run FMUs through fmpy in a fresh interpreter (see ``tests/fmu_runner.py``).

    By default the host cannot import the project's own ``fmus`` package: an FMU must run on
    the code it carries.
    """
    config = tmp_path / "runner.json"
    config.write_text(json.dumps({"runs": runs, "block_modules": list(block_modules)}))
    result = tmp_path / "runner.out.json"
    proc = subprocess.run(
        [sys.executable, str(RUNNER), str(config), str(result)],
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    )
    assert proc.returncode == 0, f"runner crashed ({proc.returncode}):\n{proc.stderr[-4000:]}"
    return json.loads(result.read_text())  # type: ignore[no-any-return]
