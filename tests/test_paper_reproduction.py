"""Table I of the paper, reproduced through the orchestrator on three seeds.

The expected shape (``scenarios.md``): both no-TUL energies within 10 % of 1.28e5 kN²·s and
within 5 % of each other (saturation makes them nearly equal), TUL reductions of roughly 12–25 %
(case A) and 50–70 % (case B), the platform inside the circle at the end of each run.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from .conftest import ROOT

pytestmark = [pytest.mark.fmu, pytest.mark.slow]
CASES = ("paper-a", "paper-a-tul", "paper-b", "paper-b-tul")
PAPER = 1.28e5


def _start(fmu_dir: Path, out: Path, case: str, seed: int) -> tuple[Path, subprocess.Popen]:
    """``vereniki-cosim run CASE --set plant.seed=SEED`` in its own process."""
    folder = out / f"{case}-{seed}"
    cmd = [sys.executable, "-m", "orchestrator", "-q", "run", case, "--out", str(folder)]
    env = {**os.environ, "VERENIKI_FMU_DIR": str(fmu_dir)}
    proc = subprocess.Popen([*cmd, "--set", f"plant.seed={seed}"], cwd=ROOT, env=env,
                            stderr=subprocess.PIPE)  # fmt: skip
    return folder, proc


def _metrics(folder: Path, proc: subprocess.Popen) -> dict:
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err.decode()[-2000:]
    return json.loads((folder / "run.json").read_text())["metrics"]  # type: ignore[no-any-return]


def _run_one(fmu_dir: Path, out: Path, case: str, seed: int) -> dict:
    return _metrics(*_start(fmu_dir, out, case, seed))


def _run_all(fmu_dir: Path, out: Path, seeds: tuple[int, ...]) -> dict[tuple[str, int], dict]:
    jobs = [(case, seed) for seed in seeds for case in CASES]
    results: dict[tuple[str, int], dict] = {}
    for i in range(0, len(jobs), 2):  # two at a time: one per core
        started = [(job, _start(fmu_dir, out, *job)) for job in jobs[i : i + 2]]
        for job, (folder, proc) in started:
            results[job] = _metrics(folder, proc)
    return results


SEEDS = (1, 2, 3)


@pytest.fixture(scope="module")
def runs(fmu_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[tuple[str, int], dict]:
    return _run_all(fmu_dir, tmp_path_factory.mktemp("paper"), SEEDS)


def test_table_one_energies_have_the_papers_shape_on_three_seeds(runs: dict) -> None:
    for seed in SEEDS:
        energy = {c: runs[c, seed]["energy_thrust_squared_kN2s"] for c in CASES}
        a, b = energy["paper-a"], energy["paper-b"]
        # measured on seeds 1-3: A 1.251-1.253e5, B 1.265e5 (every jet saturated all the time)
        assert a == pytest.approx(PAPER, rel=0.10), (seed, energy)
        assert b == pytest.approx(PAPER, rel=0.10), (seed, energy)
        assert abs(a - b) <= 0.05 * max(a, b), (seed, energy)
        reduction_a = 1 - energy["paper-a-tul"] / a  # measured 17.8-18.3 % (paper 18.75 %)
        reduction_b = 1 - energy["paper-b-tul"] / b  # measured 63.9-64.8 % (paper 59.53 %)
        assert 0.12 <= reduction_a <= 0.25, (seed, reduction_a)
        assert 0.50 <= reduction_b <= 0.70, (seed, reduction_b)


@pytest.mark.parametrize("case", ["paper-a", "paper-a-tul", "paper-b-tul"])
def test_the_platform_ends_inside_the_circle(runs: dict, case: str) -> None:
    for seed in SEEDS:
        assert runs[case, seed]["final_distance_m"] <= 5.0, (seed, runs[case, seed])
    if case.startswith("paper-a"):  # case A holds the circle from ≈ 52 s on, no weak positioning
        assert not any(runs[case, seed]["weak_positioning"] for seed in SEEDS)


@pytest.mark.xfail(
    strict=True,
    reason=(
        "measured: with the paper's case B gains (2.3 MN/m of stiffness against 60 kN) the "
        "jets are saturated 100 % of the time and the platform overshoots the circle once "
        "(3 crossings: weak positioning on seeds 1-3); on seed 2 it is 5.23 m out at 107 s"
    ),
)
def test_case_b_without_tul_holds_the_circle(runs: dict) -> None:
    for seed in SEEDS:
        assert runs["paper-b", seed]["final_distance_m"] <= 5.0
        assert not runs["paper-b", seed]["weak_positioning"]


def test_paper_efficient_meets_its_target(fmu_dir: Path, tmp_path: Path) -> None:
    """scenarios.md: ≤ 10 % of 1.28e5 kN²·s, entry before 100 s, no weak positioning, ±10°."""
    metrics = _run_one(fmu_dir, tmp_path, "paper-efficient", 1)
    assert metrics["energy_thrust_squared_kN2s"] <= 0.10 * PAPER  # measured 7105 (5.6 %)
    assert metrics["entry_time"] is not None
    assert metrics["entry_time"] < 100.0  # measured 62.4 s
    assert not metrics["weak_positioning"]
    assert metrics["max_heading_error_deg_after_entry"] <= 10.0  # measured 2.4°
