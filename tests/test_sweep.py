"""Sweeps on Dask: a real LocalCluster of 2 worker processes gives the rows a serial run gives,
a failing case is a row with its error, and a rerun skips the finished cases."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from orchestrator.master import UNPACK_DIR_ENV, _unzipped
from orchestrator.scenario import ScenarioError
from orchestrator.sweep import load_sweep, table_two

from .conftest import ROOT

pytestmark = [pytest.mark.fmu, pytest.mark.slow]
SWEEP = """
title = "small"
seeds = [1, 2]
duration = 5.0
[[variants]]
name = "A"
scenario = "paper-a"
[[variants]]
name = "broken"
scenario = "paper-a"
set = { "plant.mass" = -1.0 }
[grid]
"controller.mass_error" = [-0.5, 0.0]
"""


def _sweep(
    path: Path, out: Path, fmu_dir: Path, *extra: str, **env_extra: str
) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "VERENIKI_FMU_DIR": str(fmu_dir), **env_extra}
    return subprocess.run(
        [sys.executable, "-m", "orchestrator", "-q", "sweep", str(path), "--out", str(out), *extra],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
        check=False,
    )


def test_cluster_rows_equal_serial_rows_and_failures_are_recorded(
    fmu_dir: Path, tmp_path: Path
) -> None:
    path = tmp_path / "small.toml"
    path.write_text(SWEEP)
    assert len(load_sweep(path).cases) == 2 * 2 * 2
    unpacked = tmp_path / "unpacked"
    serial = _sweep(
        path, tmp_path / "serial", fmu_dir, "--serial", **{UNPACK_DIR_ENV: str(unpacked)}
    )
    assert serial.returncode == 0, serial.stderr[-3000:]
    # one worker, eight cases: each of the three FMUs was unpacked once, then reused
    assert sorted(p.name.split("-")[0] for p in unpacked.iterdir()) == [
        "BacksteppingController",
        "ThrustAllocator",
        "VerenikiPlant",
    ]
    parallel = _sweep(path, tmp_path / "parallel", fmu_dir, "--workers", "2")
    assert parallel.returncode == 0, parallel.stderr[-3000:]
    a = pd.read_csv(tmp_path / "serial" / "cases.csv").set_index("case_id").sort_index()
    b = pd.read_csv(tmp_path / "parallel" / "cases.csv").set_index("case_id").sort_index()
    assert len(a) == len(b) == 8
    pd.testing.assert_frame_equal(a.drop(columns="wall_time_s"), b.drop(columns="wall_time_s"))
    broken = a[a["variant"] == "broken"]
    assert (broken["status"] == "failed").all()
    assert broken["error"].str.contains("mass = -1.0").all()
    assert (a[a["variant"] == "A"]["status"] == "ok").all()
    # a rerun finds every case done and runs nothing
    again = _sweep(path, tmp_path / "parallel", fmu_dir, "--workers", "2")
    assert again.returncode == 0
    c = pd.read_csv(tmp_path / "parallel" / "cases.csv")
    assert len(c) == 8
    # --retry-failed runs the four failed cases again, replacing their rows
    retry = _sweep(path, tmp_path / "parallel", fmu_dir, "--serial", "--retry-failed")
    assert retry.returncode == 0, retry.stderr[-3000:]
    d = pd.read_csv(tmp_path / "parallel" / "cases.csv")
    assert d["case_id"].is_unique
    assert len(d) == 8
    assert (d["status"] == "failed").sum() == 4
    assert (d.iloc[4:]["variant"] == "broken").all()  # rerun, so appended last


def test_table_two_takes_the_contiguous_successes_from_nominal() -> None:
    rows = pd.DataFrame(
        {
            "variant": ["A"] * 5,
            "status": ["ok"] * 5,
            "seed": [1] * 5,
            "controller.mass_error": [-0.9, -0.6, -0.3, 0.0, 0.5],
            "success": [True, False, True, True, True],
        }
    )
    table = table_two(rows)
    assert table.loc[0, "worst_tolerated"] == -0.3  # -0.9 succeeds, but -0.6 between fails


def test_bad_sweep_file_is_one_error(tmp_path: Path) -> None:
    path = tmp_path / "bad.toml"
    path.write_text('colour = 1\nseeds = "x"\n[grid]\n"controller.mass_error" = {start = 1}\n')
    with pytest.raises(ScenarioError) as info:
        load_sweep(path)
    keys = {k for k, _ in info.value.problems}
    assert {"colour", "seeds", "variants", "grid.controller.mass_error"} <= keys


def test_a_shared_unpack_folder_is_keyed_by_content(
    fmu_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(UNPACK_DIR_ENV, str(tmp_path / "shared"))
    fmu = tmp_path / "Allocator.fmu"
    fmu.write_bytes((fmu_dir / "ThrustAllocator.fmu").read_bytes())
    first = _unzipped(fmu)
    assert (Path(first) / "modelDescription.xml").is_file()
    fmu.write_bytes((fmu_dir / "VerenikiPlant.fmu").read_bytes())  # same name, new content
    second = _unzipped(fmu)
    assert second != first
    assert "VerenikiPlant" in (Path(second) / "modelDescription.xml").read_text()
    assert not list((tmp_path / "shared").glob(".part-*"))
