"""The engine benchmark runs every engine on the same system: a short smoke run, whose final
positions check that the Gauss–Seidel engines agree with the floor and the Jacobi ones with
each other (the timings themselves are the benchmark's output, not asserted)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from .conftest import ROOT

pytestmark = [pytest.mark.fmu, pytest.mark.slow]


def _bench(*args: str, fmu_dir: Path | None = None) -> tuple[str, dict[str, list[str]]]:
    """``vereniki-cosim bench ARGS`` in a fresh interpreter: its output and its table rows."""
    env = {**os.environ, **({"VERENIKI_FMU_DIR": str(fmu_dir)} if fmu_dir else {})}
    proc = subprocess.run(
        [sys.executable, "-m", "orchestrator", "bench", *args],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=600, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    rows = {
        cells[0]: cells[1:]
        for line in proc.stdout.splitlines()
        if line.startswith("| ") and not line.startswith(("| engine", "| part"))
        for cells in [[c.strip() for c in line.strip("|").split("|")]]
    }
    return proc.stdout, rows


def test_bench_times_every_engine_on_the_same_system(fmu_dir: Path) -> None:
    stdout, rows = _bench(
        "--scenarios", "paper-b=3", "--repeat", "1", "--growth", "--no-parts", fmu_dir=fmu_dir
    )
    engines = ["fmpy GS", "fmpy GS, all recorded", "fmpy Jacobi", "libcosim", "ecos", "floor"]
    assert list(rows) == engines, stdout
    final_x = {engine: float(cells[-1]) for engine, cells in rows.items()}
    for engine in ("fmpy GS", "fmpy GS, all recorded"):
        assert final_x[engine] == pytest.approx(final_x["floor"], abs=1e-9)
    for engine in ("libcosim", "ecos"):
        assert final_x[engine] == pytest.approx(final_x["fmpy Jacobi"], abs=1e-9)
    assert final_x["fmpy Jacobi"] != pytest.approx(final_x["fmpy GS"], abs=1e-6)  # it is Jacobi
    assert all(float(cells[0]) > 0 for cells in rows.values())  # a wall time in every row


def test_bench_says_where_the_floors_macro_step_goes(fmu_dir: Path) -> None:
    stdout, table = _bench("--scenarios", "--growth", fmu_dir=fmu_dir)
    rows = {part: (float(us), float(share.rstrip(" %"))) for part, (us, share) in table.items()}
    parts = [p for p in rows if p != "whole macro step"]
    assert len(parts) == 5, stdout
    assert all(us > 0.0 for us, _ in rows.values())
    assert sum(rows[p][0] for p in parts) == pytest.approx(rows["whole macro step"][0], abs=3)
    assert sum(rows[p][1] for p in parts) == pytest.approx(100.0, abs=3)


def test_bench_without_the_fmus_says_to_build_them(tmp_path: Path) -> None:
    env = {**os.environ, "VERENIKI_FMU_DIR": str(tmp_path)}
    proc = subprocess.run(
        [sys.executable, "-m", "orchestrator", "bench", "--scenarios", "paper-b=1", "--growth"],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip
    assert proc.returncode == 2, proc.stdout
    assert "VerenikiPlant.fmu not found" in proc.stderr
    assert f"run `python build_fmus.py --dest {tmp_path}`" in proc.stderr  # where it looks
    assert proc.stdout == ""  # no table of rows that did not run


def test_an_engine_that_fails_says_why_in_its_result() -> None:
    proc = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "bench.py"), "--engine", "floor",
         "--scenario", "paper-z", "--duration", "1", "--export", ".", "--step", "0.05"],
        cwd=ROOT, capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip
    assert proc.returncode == 1
    error = json.loads(proc.stdout.splitlines()[-1])["error"]
    assert error.startswith("ScenarioError: scenario paper-z: 1 problem(s): - no such file")


def test_bench_pins_every_engine_to_the_cpus_asked(fmu_dir: Path) -> None:
    stdout, rows = _bench(
        "--scenarios", "paper-b=1", "--repeat", "1", "--growth", "--no-parts", "--cpus", "0",
        fmu_dir=fmu_dir,
    )  # fmt: skip
    assert "every engine pinned to CPU 0" in stdout.splitlines()[0]
    assert all(float(cells[0]) > 0 for cells in rows.values()), stdout


@pytest.mark.parametrize(
    ("cpus", "message"),
    [("x", "not a list of CPU numbers: 'x'"), ("4096", "CPU [4096] not available")],
)
def test_bench_refuses_cpus_it_cannot_use(cpus: str, message: str) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "orchestrator", "bench", "--cpus", cpus],
        cwd=ROOT, capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip
    assert proc.returncode == 2
    assert message in proc.stderr


def test_bench_reports_the_mpcs_solve_times_and_real_time_factor(fmu_dir: Path) -> None:
    stdout, _ = _bench(
        "--scenarios", "--growth", "--no-parts", "--repeat", "1", "--mpc", "5", fmu_dir=fmu_dir
    )
    _, _, line = stdout.partition("the model-based MPC: paper-mpc, 5 s on the fmpy master")
    assert line, stdout
    assert "real-time factor" in line
    assert "20 QP solves a run (every 0.25 s)" in line  # 5 s at 0.25 s
    numbers = [
        float(w.rstrip(",;")) for w in line.split() if w.rstrip(",;").replace(".", "", 1).isdigit()
    ]
    assert all(n > 0 for n in numbers), line
