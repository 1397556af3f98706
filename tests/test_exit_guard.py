"""pythonfmu 0.7's use-after-free at process exit, and the FMUs' guard against it
(``fmus.fmi.teardown``): valgrind sees the binary's destructor read its freed interpreter state
when the guard is off, and nothing of the kind when it is on. (If a pythonfmu release fixes its
destructor, the first half fails: the guard can then go.)"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from fmus.fmi.teardown import guard_exit

from .conftest import ROOT

pytestmark = pytest.mark.fmu

HOST = ROOT / "tests" / "interop" / "exit_host.py"
FAULT = "finalizePythonInterpreter"


def _host(fmu: Path, guard: bool, *wrapper: str) -> dict[str, object]:
    env = {**os.environ, "VERENIKI_EXIT_GUARD": "1" if guard else "0"}
    if wrapper:
        env["PYTHONMALLOC"] = "malloc"  # every Python allocation visible to valgrind
    proc = subprocess.run(
        [*wrapper, sys.executable, str(HOST), str(fmu)],
        capture_output=True, text=True, timeout=600, check=False, env=env,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    result: dict[str, object] = json.loads(proc.stdout.splitlines()[-1])
    return result


def test_every_fmu_guards_its_binary_in_a_python_host(fmu_dir: Path) -> None:
    for fmu in sorted(fmu_dir.glob("*.fmu")):
        guarded = _host(fmu, guard=True)["guarded"]
        assert isinstance(guarded, list), fmu.name
        assert len(guarded) == 1, fmu.name
        assert guarded[0].endswith(f"/binaries/linux64/{fmu.stem}.so")
        assert _host(fmu, guard=False)["guarded"] == []


@pytest.mark.slow
def test_the_guard_removes_the_use_after_free_valgrind_sees(fmu_dir: Path, tmp_path: Path) -> None:
    if shutil.which("valgrind") is None:
        pytest.skip("valgrind is not installed (.ci/run installs it)")
    fmu = fmu_dir / "ThrustAllocator.fmu"
    logs = {}
    for guard in (False, True):
        log = tmp_path / f"guard-{guard}.log"
        _host(fmu, guard, "valgrind", "--num-callers=8", f"--log-file={log}")
        logs[guard] = log.read_text()
    unguarded = logs[False].split("Invalid read")
    assert any(FAULT in block and "free'd" in block for block in unguarded[1:]), logs[False]
    assert FAULT not in logs[True], logs[True]


def test_guard_exit_leaves_alone_what_it_does_not_apply_to(tmp_path: Path) -> None:
    assert not guard_exit(None, "VerenikiPlant")  # pythonfmu's build instantiates without one
    (tmp_path / "resources").mkdir()
    assert not guard_exit(str(tmp_path / "resources"), "VerenikiPlant")  # no binary loaded
