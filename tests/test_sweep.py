"""Sweeps on Dask: a real LocalCluster of 2 worker processes gives the rows a serial run gives,
a failing case is a row with its error, and a rerun skips the finished cases."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from orchestrator.cli import main
from orchestrator.engine.master import UNPACK_DIR_ENV, _unzipped
from orchestrator.engine.scenario import ScenarioError
from orchestrator.study.sweep import (
    Case,
    Sweep,
    builtin_sweeps,
    direction_table,
    format_direction_table,
    load_sweep,
    run_sweep,
    table_two,
)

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


def _direction_rows() -> pd.DataFrame:
    """Three variants at the sea rotated by 0° and 90°, seeds 1 and 2 (hand-made rows).

    "good": every case succeeds. "zero": enters and overshoots out (weak) everywhere. "mixed":
    clean at 0°; at 90° seed 1 is weak and seed 2 failed to run.
    """
    quarter = 1.5707963267948966
    rows = []
    for variant, rotation, seed, status, weak, entry, energy, first, exits, peak in [
        ("good", 0.0, 1, "ok", False, 40.0, 1.0e5, 40.0, 0, 4.9),
        ("good", 0.0, 2, "ok", False, 42.0, 1.2e5, 42.0, 0, 4.8),
        ("good", quarter, 1, "ok", False, 50.0, 0.9e5, 50.0, 0, 5.0),
        ("good", quarter, 2, "ok", False, 52.0, 1.1e5, 52.0, 0, 4.7),
        ("zero", 0.0, 1, "ok", True, 65.0, 1.3e5, 35.0, 1, 8.7),
        ("zero", 0.0, 2, "ok", True, None, 1.3e5, 36.0, 2, 9.0),
        ("zero", quarter, 1, "ok", True, None, 1.3e5, None, 0, None),
        ("zero", quarter, 2, "ok", True, 70.0, 1.3e5, 33.0, 1, 7.0),
        ("mixed", 0.0, 1, "ok", False, 30.0, 2.0e4, 30.0, 0, 4.0),
        ("mixed", 0.0, 2, "ok", False, 34.0, 3.0e4, 34.0, 0, 4.5),
        ("mixed", quarter, 1, "ok", True, 60.0, 5.0e4, 31.0, 1, 6.5),
        ("mixed", quarter, 2, "failed", None, None, None, None, None, None),
    ]:
        rows.append(
            {
                "case_id": f"{variant}-{rotation}-{seed}",
                "variant": variant,
                "seed": seed,
                "plant.sea_rotation": rotation,
                "status": status,
                "error": "" if status == "ok" else "exit 1: boom",
                "entry_time": entry,
                "first_entry_time": first,
                "exits_after_first_entry": exits,
                "peak_distance_after_first_entry_m": peak,
                "weak_positioning": weak,
                "energy_thrust_squared_kN2s": energy,
                "success": None if status != "ok" else not weak,
            }
        )
    return pd.DataFrame(rows)


def test_direction_table_counts_clean_directions(tmp_path: Path) -> None:
    path = tmp_path / "cases.csv"
    _direction_rows().to_csv(path, index=False)
    table = direction_table(pd.read_csv(path))  # as the CLI reads it: flags back from text
    assert table.directions_deg == (0.0, 90.0)
    assert table.cases == 12
    assert table.failed == 1
    clean = table.clean.set_index("variant")
    assert list(clean.index) == ["good", "zero", "mixed"]  # the sweep's order
    assert clean.loc["good", "clean_directions"] == 2
    assert clean.loc["good", "clean_deg"] == "0, 90"
    assert clean.loc["zero", "clean_directions"] == 0
    assert clean.loc["zero", "clean_deg"] == "none"
    assert clean.loc["zero", "successes"] == 0
    assert clean.loc["mixed", "clean_deg"] == "0"  # 90°: one weak seed and one failed case
    assert (clean["directions"] == 2).all()
    detail = table.by_direction.set_index(["variant", "direction_deg"])
    good0 = detail.loc[("good", 0.0)]
    assert good0["successes"] == 2
    assert good0["entry_time_median_s"] == pytest.approx(41.0)
    assert good0["energy_median_kN2s"] == pytest.approx(1.1e5)
    assert good0["first_entry_median_s"] == pytest.approx(41.0)
    assert good0["exits_max"] == 0
    assert good0["peak_after_first_entry_max_m"] == pytest.approx(4.9)
    zero0 = detail.loc[("zero", 0.0)]
    assert zero0["successes"] == 0
    assert zero0["weak"] == 2
    assert zero0["entry_time_median_s"] == pytest.approx(65.0)  # of the seeds with an entry
    assert zero0["exits_max"] == 2
    assert zero0["peak_after_first_entry_max_m"] == pytest.approx(9.0)
    mixed90 = detail.loc[("mixed", 90.0)]
    assert (mixed90["cases"], mixed90["completed"], mixed90["successes"]) == (2, 1, 0)
    assert not mixed90["clean"]
    assert mixed90["energy_median_kN2s"] == pytest.approx(5.0e4)  # the failed case is left out
    text = format_direction_table(table)
    assert "1 case(s) failed" in text
    assert "0°, 90°" in text
    assert text.count("\n") > 10


def test_direction_table_when_every_case_failed() -> None:
    rows = _direction_rows()
    failed = rows.assign(status="failed", success=None, weak_positioning=None)
    failed[["entry_time", "energy_thrust_squared_kN2s"]] = None
    table = direction_table(failed)
    assert table.failed == table.cases == 12
    assert (table.clean["clean_directions"] == 0).all()
    text = format_direction_table(table)
    assert text == (
        "direction table: none of the 12 case(s) completed (12 failed): nothing to tabulate"
    )
    empty = direction_table(rows.iloc[:0])
    assert "none of the 0 case(s)" in format_direction_table(empty)
    with pytest.raises(ValueError, match=r"no plant\.sea_rotation column"):
        direction_table(rows.drop(columns="plant.sea_rotation"))


def test_the_directions_sweep() -> None:
    sweep = load_sweep("directions")
    assert sweep.grid_keys == ("plant.sea_rotation",)
    rotations = sorted({c.grid["plant.sea_rotation"] for c in sweep.cases})
    assert rotations == pytest.approx([math.radians(45 * k) for k in range(8)], abs=1e-15)
    assert {c.seed for c in sweep.cases} == {1, 2, 3}
    assert {c.scenario for c in sweep.cases} == {
        "paper-a", "paper-a-tul", "paper-b", "paper-b-tul", "paper-pid", "paper-mpc",
        "paper-efficient",
    }  # fmt: skip
    assert len(sweep.cases) == 7 * 8 * 3


def test_set_applies_to_every_case_and_changes_the_ids(
    fmu_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr("orchestrator.engine.scenario.DEFAULT_FMU_DIR", fmu_dir)
    path = tmp_path / "small.toml"
    path.write_text(SWEEP)
    plain = load_sweep(path)
    rotated = load_sweep(path, overrides={"plant.sea_rotation": 1.5, "plant.mass": 2.0e5})
    assert rotated.overrides == {"plant.sea_rotation": 1.5, "plant.mass": 2.0e5}
    for case in rotated.cases:
        assert case.overrides["plant.sea_rotation"] == 1.5
        assert case.overrides["plant.mass"] == 2.0e5  # over the "broken" variant's own set
    assert [c.grid for c in rotated.cases] == [c.grid for c in plain.cases]
    assert not {c.case_id for c in rotated.cases} & {c.case_id for c in plain.cases}
    assert [c.case_id for c in load_sweep(path).cases] == [c.case_id for c in plain.cases]
    again = load_sweep(path, overrides={"plant.sea_rotation": 1.5, "plant.mass": 2.0e5})
    assert [c.case_id for c in again.cases] == [c.case_id for c in rotated.cases]


def test_a_bad_set_is_one_error_and_exit_2(
    fmu_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture
) -> None:
    monkeypatch.setattr("orchestrator.engine.scenario.DEFAULT_FMU_DIR", fmu_dir)
    path = tmp_path / "small.toml"
    path.write_text(SWEEP)
    out = tmp_path / "out"
    bad = ["plant.foo=1", "plant.sea_rotation=abc", "controller.mass_error=0.1", "plant.seed=2"]
    code = main(["sweep", str(path), "--out", str(out), *(a for b in bad for a in ("--set", b))])
    assert code == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --set: 4 problem(s)")
    assert "plant.foo: plant (VerenikiPlant) has no variable 'foo'" in err
    assert "plant.sea_rotation: plant.sea_rotation is Real" in err
    assert "controller.mass_error: is a grid key" in err
    assert "plant.seed: the sweep's seeds set it" in err
    assert "Traceback" not in err
    assert main(["sweep", str(path), "--out", str(out), "--set", "sea_rotation"]) == 2
    assert "expected instance.variable=value" in capsys.readouterr().err
    assert not out.exists()  # nothing ran


def test_rows_of_other_cases_are_left_out_and_old_tables_gain_the_new_columns(
    tmp_path: Path,
) -> None:
    """A cases.csv from before the first-entry metrics, with a row another --set left there:
    nothing to run; the row of this sweep's case comes back, the other does not, and the table
    is rewritten with every column."""
    case = Case("ours", "A", "paper-a", {"seed": 1}, {}, 1)
    sweep = Sweep("small", "small", (case,), ())
    old_columns = ["case_id", "variant", "scenario", "seed", "status", "error", "entry_time"]
    table = tmp_path / "cases.csv"
    pd.DataFrame(
        [["ours", "A", "paper-a", 1, "ok", "", 50.0], ["theirs", "A", "paper-a", 1, "ok", "", 9.0]],
        columns=old_columns,
    ).to_csv(table, index=False)
    rows = run_sweep(sweep, tmp_path, serial=True)
    assert list(rows["case_id"]) == ["ours"]
    assert rows.loc[0, "entry_time"] == 50.0
    header = list(pd.read_csv(table, nrows=0).columns)
    assert {"first_entry_time", "exits_after_first_entry"} <= set(header)
    assert len(pd.read_csv(table)) == 2  # kept in the file


def test_a_sweep_with_set_runs_its_own_cases(fmu_dir: Path, tmp_path: Path) -> None:
    """The same one-case sweep with and without --set in one folder: two cases, two rows; the
    rotated sea moves the platform elsewhere; a rerun with --set runs nothing."""
    path = tmp_path / "one.toml"
    path.write_text(
        'seeds = [1]\nduration = 5.0\n[[variants]]\nname = "A"\nscenario = "paper-a"\n'
        '[grid]\n"controller.mass_error" = [0.0]\n'
    )
    out = tmp_path / "out"
    rotated = ("--serial", "--set", "plant.sea_rotation=3.141592653589793")
    for extra in [rotated, ("--serial",), rotated]:
        proc = _sweep(path, out, fmu_dir, *extra)
        assert proc.returncode == 0, proc.stderr[-3000:]
    rows = pd.read_csv(out / "cases.csv")
    assert len(rows) == 2
    assert (rows["status"] == "ok").all()
    assert rows["final_distance_m"].nunique() == 2


TYPOS = """
title = "typos"
seeds = [1]
duration = 1.0
[[variants]]
name = "A"
scenario = "paper-a"
set = { "controller.gains_a.kk" = 0.1 }
[[variants]]
name = "ghost"
scenario = "paper-zz"
[grid]
"controller.mass_eror" = [-0.5, 0.0]
"""


def test_every_case_goes_through_the_scenario_loader_before_anything_runs(
    fmu_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture
) -> None:
    """A misspelt variable in a variant's set and in a grid key, and a scenario that does not
    exist: one message naming each under its variant, exit 2, and no case run."""
    monkeypatch.setattr("orchestrator.engine.scenario.DEFAULT_FMU_DIR", fmu_dir)
    path = tmp_path / "typos.toml"
    path.write_text(TYPOS)
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--serial"]) == 2
    err = capsys.readouterr().err
    assert "3 problem(s)" in err
    assert "variant 'A': controller.gains_a.kk: controller (BacksteppingController) has no " in err
    assert "variant 'A': controller.mass_eror: controller" in err
    assert "variant 'ghost': paper-zz: no such file or built-in scenario" in err
    assert "Traceback" not in err
    assert not out.exists()  # refused before anything ran


def test_a_sweep_names_its_study_and_a_wrong_one_is_refused(tmp_path: Path) -> None:
    """The CLI reads what to print from the study a sweep file names, not from its columns."""
    assert {name: load_sweep(name).study for name in builtin_sweeps()} == {
        "directions": "directions",
        "monte-carlo": None,
        "table2": "table2",
        "table2-mpc-observer": "table2",
        "table2-smoke": "table2",
        "tul-a": "tul-a",
    }
    for study, message in (
        ("tabel2", "unknown study 'tabel2': one of table2, directions, tul-a"),
        ("directions", "directions analyses the grid key 'plant.sea_rotation'"),
    ):
        path = tmp_path / "mine.toml"
        path.write_text(f'study = "{study}"\n' + SWEEP)
        with pytest.raises(ScenarioError) as info:
            load_sweep(path)
        assert ("study", message) in info.value.problems
