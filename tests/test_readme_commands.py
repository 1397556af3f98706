"""Every command the project's README prints runs, so the README cannot drift from the code.

The commands are read from the README itself: its ``bash`` blocks (a ``&&`` chain is split) and
its inline ``vereniki-cosim …`` and ``python …`` spans. A long one runs in a shortened form
(:func:`_shortened`: a run's ``--duration``, a sweep's ``--dry-run`` that checks every case,
a capability analysis of one direction); a command the test does not know fails it, so a new
command in the README must say here how it runs. Not run: the set-up steps (``python3 -m venv``,
``. .venv/bin/activate``, ``pip install``), which are what ``.ci/run`` does before the tests,
and ``bash .ci/run`` itself, which runs this test.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from .conftest import ROOT

pytestmark = [pytest.mark.fmu, pytest.mark.slow]

SETUP = ("python3 -m venv", ". .venv/bin/activate", "pip install", "bash .ci/run")


def _commands() -> list[str]:
    readme = (ROOT / "README.md").read_text()
    found = []
    for block in re.findall(r"```bash\n(.*?)```", readme, flags=re.S):
        for line in block.splitlines():
            found += [part.strip() for part in line.split("&&") if part.strip()]
    prose = re.sub(r"```.*?```", "", readme, flags=re.S)
    for span in re.findall(r"`([^`]+)`", prose):
        words = " ".join(span.split())
        if words.startswith(("vereniki-cosim ", "python ", "bash ", "pip ")):
            found.append(words)
    return list(dict.fromkeys(c for c in found if not c.startswith(SETUP)))


def _bench(rest: list[str]) -> list[str]:
    """The bench at 5 s per scenario, once, its long defaults (a 600 s run, growth to 1 h) off."""
    rest = [re.sub(r"=\d+$", "=5", w) for w in rest]  # NAME=SECONDS: 5 s
    rest += [] if "--scenarios" in rest else ["--scenarios", "paper-b=5"]
    rest += [] if "--growth" in rest else ["--growth"]  # no durations: no growth table
    return ["bench", *rest, "--repeat", "1", *([] if "--mpc" in rest else ["--mpc", "5"])]


def _shortened(words: list[str], out: Path) -> list[str] | None:
    """The arguments to run for a README command (its words after the program), shortened where
    it is long; None for a command this test does not know."""
    rest = [str(out / "dir") if w in ("DIR", "runs/compare") else w for w in words[1:]]
    capability = ["--directions", "1", "--failures", "intact", "--settle", "10", "--window", "10"]
    forms = {
        "run": lambda: ["run", *rest, "--duration", "5", "--no-plots", "--out", str(out / "r")],
        "compare": lambda: ["compare", *(rest or ["--out", str(out / "compare")])],
        "sweep": lambda: ["sweep", *rest, "--dry-run"],
        "capability": lambda: [
            "capability", *rest, *capability, "--resolution", "8", "--serial", "--out", str(out)
        ],
        "bench": lambda: _bench(rest),
        "build": lambda: ["build", *rest, "--dest", str(out / "fmus"), "--only", "VerenikiPlant"],
    }  # fmt: skip
    form = forms.get(words[0])
    return None if form is None else form()


def test_the_readme_prints_commands() -> None:
    commands = _commands()
    assert any(c.startswith("vereniki-cosim run paper-a") for c in commands)
    assert "vereniki-cosim capability" in commands


@pytest.mark.parametrize("command", _commands())
def test_every_readme_command_runs(command: str, fmu_dir: Path, tmp_path: Path) -> None:
    words = shlex.split(command)
    env = {**os.environ, "VERENIKI_FMU_DIR": str(fmu_dir)}
    if words[0] == "vereniki-cosim":
        args = _shortened(words[1:], tmp_path)
        assert args is not None, f"the README prints {command!r}: say here how it runs"
        argv = [sys.executable, "-m", "orchestrator", *args]
    elif words[:2] == ["python", "build_fmus.py"]:
        argv = [sys.executable, "build_fmus.py", *words[2:], "--dest", str(tmp_path), "--only"]
        argv.append("VerenikiPlant")
    elif words[:2] == ["python", "benchmarks/capability_bench.py"]:  # hours: one short direction
        short = ["--directions", "1", "--settle", "10", "--window", "10", "--resolution", "8"]
        argv = [sys.executable, *words[1:], *short]
    elif words[:3] == ["python", "-m", "fmus.docs"]:
        argv = [sys.executable, "-m", "fmus.docs", str(fmu_dir)]  # the built FMUs: no change
    elif words[:2] == ["python", "-m"]:
        argv = [sys.executable, *words[1:]]
    else:
        pytest.fail(f"the README prints {command!r}: say here how it runs")
    proc = subprocess.run(
        argv, cwd=ROOT, env=env, capture_output=True, text=True, timeout=900, check=False
    )
    assert proc.returncode == 0, f"{command} ({argv}):\n{proc.stderr[-3000:]}"
    assert "Traceback" not in proc.stderr
    if words[:3] == ["python", "-m", "fmus.docs"]:
        assert "updated" not in proc.stdout, proc.stdout  # the docs are the built interfaces
