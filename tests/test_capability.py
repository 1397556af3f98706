"""The DP capability analysis: its bisection, its trials, its command, its bad inputs.

The static limits' numerics are tested in ``tests/numerics/test_numerics_capability.py``; here
the tool that serves them, the time-domain bisection (a pure class: properties), the trial
scenarios (through the scenario loader, on built FMUs), a small analysis end to end on a
LocalCluster and in series (the same rows), its resumption, the rerun of one trial from its
scenario file, and every bad input the issue names (exit 2, one message, no traceback).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
from hypothesis import given
from hypothesis import strategies as st

from orchestrator.engine.scenario import load_scenario
from orchestrator.study.capability import (
    CONTROLLERS,
    Bisection,
    CapabilityOptions,
    beaufort_number,
    run_capability,
    trial_scenario,
)

from .conftest import ROOT, run_cli

TABLE = [
    {"number": 0, "wind_upper": 0.2},
    {"number": 1, "wind_upper": 1.5},
    {"number": 4, "wind_upper": 7.9},
    {"number": 9, "wind_upper": 24.4},
]


def test_the_beaufort_number_is_the_first_class_not_exceeded() -> None:
    assert beaufort_number(0.0, TABLE) == 0
    assert beaufort_number(1.5, TABLE) == 1
    assert beaufort_number(1.51, TABLE) == 4
    assert beaufort_number(30.0, TABLE) == 9


@given(
    static=st.floats(0.0, 25.0),
    threshold=st.floats(0.0, 30.0),
    resolution=st.floats(0.05, 5.0),
)
def test_the_bisection_brackets_the_threshold_within_the_resolution(
    static: float, threshold: float, resolution: float
) -> None:
    """With trials that hold exactly up to a threshold: the limit never exceeds the static limit
    nor the threshold, and is within the resolution below the smaller of the two."""
    bisection = Bisection(static, resolution)
    for _ in range(200):
        speed = bisection.next_speed()
        if speed is None:
            break
        assert 0.0 <= speed <= static
        bisection.record(speed, speed <= threshold)
    else:
        pytest.fail("the bisection did not end")
    assert bisection.limit <= min(static, threshold) + 1e-9
    assert min(static, threshold) - bisection.limit <= resolution + 1e-9
    halvings = math.ceil(math.log2(max(static, resolution) / resolution))
    assert len(bisection.trials) <= halvings + 2  # the first trial at 0.8, then halvings


def test_the_options_list_every_mistake() -> None:
    options = CapabilityOptions(
        controller="lqr", directions=0, failures=("intact", "D"), resolution=0.0, window=-1.0
    )
    keys = [key for key, _ in options.problems()]
    assert keys == ["--controller", "--directions", "--failures", "--resolution", "--window"]
    assert CapabilityOptions().problems() == []
    assert CapabilityOptions.full().duration == 800.0


def test_the_static_tool_answers_in_json() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "fmus.capability", "--json", "--directions", "4"],
        capture_output=True,
        text=True,
        check=True,
        cwd=ROOT,
    )
    data = json.loads(proc.stdout)
    assert len(data["limits"]) == 16
    intact = [r for r in data["limits"] if r["case"] == "intact"]
    lost = [r for r in data["limits"] if r["case"] != "intact"]
    assert min(r["wind_speed"] for r in intact) >= max(r["wind_speed"] for r in lost) - 1e-9
    assert all(abs(r["utilisation"] - 1.0) < 0.01 for r in data["limits"])  # each at its limit
    assert data["current_speed"] == 0.3
    assert set(data["jets"]) == {"A", "B", "C"}


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--set", "mass=-1"], "mass = -1"),
        (["--set", "no.such=1"], "unknown plant parameter"),
        (["--cases", "intact,D"], "unknown failure case"),
        (["--directions", "0"], "--directions must be > 0"),
    ],
)
def test_the_static_tool_refuses_bad_input_in_one_line(args: list[str], message: str) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "fmus.capability", *args],
        capture_output=True,
        text=True,
        check=False,
        cwd=ROOT,
    )
    assert proc.returncode == 2
    assert message in proc.stderr
    assert "Traceback" not in proc.stderr


@pytest.mark.fmu
@pytest.mark.parametrize("controller", sorted(CONTROLLERS))
def test_every_trial_scenario_loads_and_says_what_it_tests(
    controller: str, fmu_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr("orchestrator.engine.scenario.DEFAULT_FMU_DIR", fmu_dir)
    import tomli_w  # noqa: PLC0415

    options = CapabilityOptions(controller=controller, settle=100.0, window=50.0)
    data = trial_scenario(options, 135.0, "B", 9.5)
    path = tmp_path / "trial.toml"
    path.write_text(tomli_w.dumps(data))
    scenario = load_scenario(path, fmu_dirs=(fmu_dir,))
    plant = scenario.parameters["plant"]
    assert plant["sea_state.enabled"] is True
    assert plant["sea_state.wind_speed"] == 9.5
    assert plant["sea_state.from_direction"] == pytest.approx(math.radians(135.0))
    assert plant["jet_fail_time.B"] == 0.0
    assert plant["initial.x"] == scenario.target[0]
    assert plant["initial.u"] == 0.0
    assert scenario.duration == 150.0
    assert scenario.windows == (("assessment", 100.0, 150.0),)
    assert "seed" not in data  # each case gives its own


SMALL = [
    "--directions",
    "2",
    "--failures",
    "intact,A",
    "--settle",
    "30",
    "--window",
    "30",
    "--resolution",
    "6",
]


@pytest.mark.fmu
@pytest.mark.slow
def test_a_small_analysis_end_to_end_resumes_and_reruns_a_trial(
    fmu_dir: Path, tmp_path: Path
) -> None:
    """On a LocalCluster of two workers: the rows, the limits (none above its static limit),
    the files; the same command again runs no trial; one trial rerun alone from its scenario
    file gives the same verdict and the same distance; in series, the same rows."""
    out = tmp_path / "cap"
    first = run_cli(fmu_dir, "capability", *SMALL, "--workers", "2", "--out", str(out))
    assert first.returncode == 0, first.stderr[-3000:]
    assert "Traceback" not in first.stderr
    for name in ("capability.csv", "limits.csv", "capability.png", "report.md", "static.csv"):
        assert (out / name).is_file(), name
    trials = pd.read_csv(out / "capability.csv")
    limits = pd.read_csv(out / "limits.csv")
    assert (trials["status"] == "ok").all(), trials["error"].tolist()
    assert len(limits) == 4
    assert set(limits["failure"]) == {"intact", "A"}
    assert (limits["wind_speed"] <= limits["static_wind_speed"] + 1e-9).all()
    assert (limits["trials"] >= 1).all()
    held = trials[trials["held"]]
    assert (held["max_distance_m"] <= 5.0).all()
    assert (held["max_heading_error_deg"] <= 10).all()
    report = (out / "report.md").read_text()
    assert "site value **0.3 m/s**" in report
    assert "worst single failure" in report

    again = run_cli(fmu_dir, "capability", *SMALL, "--serial", "--out", str(out))
    assert again.returncode == 0, again.stderr[-3000:]
    assert len(pd.read_csv(out / "capability.csv")) == len(trials)  # nothing run again

    row = trials.iloc[0]
    rerun = run_cli(
        fmu_dir,
        "-q",
        "run",
        str(row["scenario_file"]),
        "--set",
        f"plant.seed={row['seed']}",
        "--no-plots",
        "--out",
        str(tmp_path / "rerun"),
    )
    assert rerun.returncode == 0, rerun.stderr[-3000:]
    [window] = json.loads((tmp_path / "rerun" / "run.json").read_text())["metrics"]["windows"]
    assert window["held"] == bool(row["held"])
    assert window["max_distance_m"] == pytest.approx(row["max_distance_m"], abs=1e-9)

    serial = run_cli(fmu_dir, "capability", *SMALL, "--serial", "--out", str(tmp_path / "s"))
    assert serial.returncode == 0, serial.stderr[-3000:]
    rows = pd.read_csv(tmp_path / "s" / "capability.csv")
    columns = ["case_id", "held", "max_distance_m"]
    left = rows[columns].sort_values("case_id").reset_index(drop=True)
    right = trials[columns].sort_values("case_id").reset_index(drop=True)
    pd.testing.assert_frame_equal(left, right, atol=1e-9)


@pytest.mark.fmu
def test_an_interrupted_analysis_keeps_its_finished_trials(
    fmu_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A trial that reports an interrupt (Ctrl-C reached it) ends the analysis with the resume
    message; the trials finished before it stay in capability.csv."""
    from orchestrator.study import capability, sweep  # noqa: PLC0415

    monkeypatch.setattr("orchestrator.engine.scenario.DEFAULT_FMU_DIR", fmu_dir)
    calls: list[str] = []

    def fake(case: sweep.Case, timeout: float = 0.0, shipment: object = None) -> dict[str, object]:
        calls.append(case.case_id)
        status = "ok" if len(calls) == 1 else "interrupted"
        window = {"held": True, "max_distance_m": 1.0, "max_heading_error_deg": 1.0}
        return {"case_id": case.case_id, "seed": case.seed, "status": status, "windows": [window]}

    monkeypatch.setattr(capability, "run_case", fake)
    options = CapabilityOptions(directions=1, failures=("intact",), settle=10.0, window=10.0)
    with pytest.raises(sweep.SweepInterrupted, match="resumes"):
        run_capability(options, tmp_path / "cap", serial=True)
    rows = pd.read_csv(tmp_path / "cap" / "capability.csv")
    assert rows["case_id"].tolist() == calls[:1]


@pytest.mark.fmu
@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--directions", "0"], "--directions: must be a whole number > 0, not 0"),
        (["--directions", "-3"], "--directions: must be a whole number > 0, not -3"),
        (["--failures", "intact,D"], "--failures: unknown case 'D'"),
        (["--controller", "lqr"], "--controller: unknown 'lqr'"),
        (["--resolution", "0"], "--resolution: must be > 0 [m/s], not 0"),
        (["--resolution", "-0.5"], "--resolution: must be > 0 [m/s]"),
        (["--window", "900", "--duration", "800"], "900 s is longer than the run"),
        (["--seeds", "one"], "--seeds"),
        (["--set", "plant.mass=-5"], "mass"),
        (["--set", "controller.no_such=1"], "no_such"),
    ],
)
def test_bad_capability_input_is_one_message_and_exit_2(
    args: list[str], message: str, fmu_dir: Path, tmp_path: Path
) -> None:
    proc = run_cli(fmu_dir, "capability", *args, "--out", str(tmp_path / "cap"), timeout=120)
    assert proc.returncode == 2, proc.stderr[-3000:]
    assert message in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "cap" / "capability.csv").exists()
