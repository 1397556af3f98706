"""Reliability end to end, through the command line as a user runs it: faults at sea survived,
bad input refused with a clear message, Ctrl-C losing nothing, runs reproducible, random valid
scenarios never crashing and random malformed ones giving only validation errors."""

from __future__ import annotations

import copy
import json
import math
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
import tomllib
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from orchestrator.engine.scenario import ScenarioError, _validate, load_scenario

from .conftest import ROOT

pytestmark = [pytest.mark.fmu]
CLI = [sys.executable, "-m", "orchestrator"]


def _env(fmu_dir: Path) -> dict[str, str]:
    return {**os.environ, "VERENIKI_FMU_DIR": str(fmu_dir)}


def _run(fmu_dir: Path, *args: str, timeout: float = 600.0) -> subprocess.CompletedProcess[str]:
    proc = _start(fmu_dir, *args, session=False)
    try:
        out, err = proc.communicate(timeout=timeout)
    finally:
        proc.kill()
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


def _start(fmu_dir: Path, *args: str, session: bool = True) -> subprocess.Popen[str]:
    """The command line in a new process (group, with ``session``: a terminal's Ctrl-C)."""
    return subprocess.Popen(
        [*CLI, *args],
        cwd=ROOT,
        env=_env(fmu_dir),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=session,
    )


def _record(out: Path) -> dict[str, Any]:
    return json.loads((out / "run.json").read_text())  # type: ignore[no-any-return]


# ------------------------------------------------------------------ faults at sea


@pytest.mark.slow
@pytest.mark.parametrize(
    ("scenario", "windows"),
    [
        ("jet-failure", ["after jet B fails"]),
        ("gnss-dropout", ["through the GNSS gap", "after the gap"]),
    ],
)
def test_faults_at_sea_are_survived(
    fmu_dir: Path, tmp_path: Path, scenario: str, windows: list[str]
) -> None:
    out = tmp_path / scenario
    proc = _run(fmu_dir, "-q", "run", scenario, "--out", str(out), "--no-plots")
    assert proc.returncode == 0, proc.stderr[-3000:]
    metrics = _record(out)["metrics"]
    assert metrics["success"]
    assert [w["name"] for w in metrics["windows"]] == windows
    for w in metrics["windows"]:
        assert w["held"], w
        assert w["max_distance_m"] < 5.0  # the target circle
        assert w["max_heading_error_deg"] < 10.0
    signals = pd.read_csv(out / "signals.csv")
    if scenario == "jet-failure":  # the fault really happened: jet B off, A and C carry it
        late = signals[signals["time"] >= 210.0]
        assert not late["plant.jet_ok.B"].astype(bool).any()
        assert late["plant.jet_thrust.B"].abs().max() < 1.0  # N
        assert late["allocator.jet_thrust_cmd.B"].abs().max() == 0.0
    else:  # the position really was lost for 30 s
        gap = signals[(signals["time"] > 300.05) & (signals["time"] < 329.95)]
        assert not gap["plant.gnss_ok"].astype(bool).any()
        assert signals[signals["time"] > 330.1]["plant.gnss_ok"].astype(bool).all()


# ------------------------------------------------------------------ bad input, whole stack

# (--set, instance, fragments the message must hold: the variable, its value, what is allowed)
REFUSED_BY_AN_FMU = [
    ("paper-a", "plant.mass=-1.0", "plant", ["mass = -1.0", "must be a finite number > 0"]),
    ("paper-a", "plant.wind.components=0", "plant", ["wind.components = 0", ">= 1 and <= 10000"]),
    (
        "paper-a",
        "controller.variant=3",
        "controller",
        ["variant = 3", "must be an integer >= 1 and <= 2"],
    ),
    (
        "paper-a",
        "controller.gains_a.k=-0.5",
        "controller",
        ["gains_a.k = -0.5", "must be a finite number"],
    ),
    (
        "paper-a",
        "allocator.tul.a=-1.0",
        "allocator",
        ["tul.a = -1.0", "must be a finite number > 0"],
    ),
    ("paper-a", "allocator.saturation=7", "allocator", ["saturation = 7", "must be an integer"]),
    (
        "paper-a",
        "controller.reference.x=1e200",
        "controller",
        ["reference.x = 1e+200", "too large: the control law overflows"],
    ),
    # the model-based PID, in the system where it is the controller
    ("paper-pid", "controller.surge.zeta=0.0", "controller", ["surge.zeta = 0.0", "> 0"]),
    (
        "paper-pid",
        "controller.reference.y=-1e200",
        "controller",
        ["reference.y = -1e+200", "too large: the control law overflows"],
    ),
    # the model-based MPC, in its system
    ("paper-mpc", "controller.mpc.horizon=0", "controller", ["mpc.horizon = 0", ">= 1"]),
    (
        "paper-mpc",
        "controller.reference.x=1e200",
        "controller",
        ["reference.x = 1e+200", "too large: the MPC's command overflows"],
    ),
]
REFUSED_BY_THE_SCENARIO = [  # named by the option that gave them (the command line)
    ("plant.mass=nan", "--set plant.mass", "nan is not a valid Real value"),
    ("controller.reference.x=inf", "--set controller.reference.x", "inf is not a valid"),
    ("controller.variant=1.5", "--set controller.variant", "is Integer"),
    ("plant.masss=1.0", "--set plant.masss", "has no variable 'masss'"),
    # the plant's seed is the scenario's seed: checked before the FMU sees it
    ("plant.seed=-5", "--set plant.seed", "must be an integer in [0, 2^31)"),
]


@pytest.mark.parametrize(("scenario", "setting", "instance", "fragments"), REFUSED_BY_AN_FMU)
def test_bad_value_an_fmu_refuses_fails_the_run_cleanly(
    fmu_dir: Path, tmp_path: Path, scenario: str, setting: str, instance: str, fragments: list[str]
) -> None:
    out = tmp_path / "run"
    proc = _run(fmu_dir, "run", scenario, "--duration", "2", "--no-plots", "--out", str(out),
                "--set", setting)  # fmt: skip
    assert proc.returncode == 1
    assert "Traceback" not in proc.stderr
    first = proc.stderr.strip().splitlines()[0]  # the one line a user reads
    assert first.startswith(f"run failed: FMU instance '{instance}' failed at t = "), first
    for fragment in fragments:
        assert fragment in first, first
    record = _record(out)
    assert record["status"] == "failed"
    assert record["failed_instance"] == instance
    signals = pd.read_csv(out / "signals.csv")  # what was recorded up to the failure
    assert list(signals.columns)[:2] == ["time", "plant.pose.x"]
    initialized = "fmi2ExitInitializationMode" not in record["error"]
    assert len(signals) == (record["macro_steps_done"] + 1 if initialized else 0)


@pytest.mark.parametrize(("setting", "key", "message"), REFUSED_BY_THE_SCENARIO)
def test_bad_value_the_scenario_refuses_is_one_message_exit_2(
    fmu_dir: Path, tmp_path: Path, setting: str, key: str, message: str
) -> None:
    proc = _run(fmu_dir, "run", "paper-a", "--out", str(tmp_path / "run"), "--set", setting)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert f"  - {key}: " in proc.stderr
    assert message in proc.stderr
    assert not (tmp_path / "run").exists()  # refused before anything ran


# ------------------------------------------------------------------ interrupts


def _wait_for(path: Path, rows: int, timeout: float = 120.0) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if path.is_file() and len(path.read_text().splitlines()) > rows:
            return
        time.sleep(0.1)
    raise AssertionError(f"{path} did not get {rows} rows in {timeout} s")


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_interrupting_a_run_keeps_everything_recorded(
    fmu_dir: Path, tmp_path: Path, signum: int
) -> None:
    out = tmp_path / "run"
    proc = _start(fmu_dir, "run", "station-keeping", "--no-plots", "--out", str(out))
    _wait_for(out / "signals.csv", 50)
    os.killpg(proc.pid, signum)  # as a terminal's Ctrl-C: the whole process group
    _, err = proc.communicate(timeout=60)
    name = signal.Signals(signum).name
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    assert err.strip().startswith(f"interrupted by {name} at t = ")
    record = _record(out)
    assert record["status"] == "interrupted"
    assert record["signal"] == name
    signals = pd.read_csv(out / "signals.csv")  # flushed, whole rows, readable
    assert len(signals) >= 50
    assert np.isfinite(signals.to_numpy(dtype=float)).all()
    # every step done was recorded (every 2nd: the scenario records at 0.1 s, steps at 0.05 s)
    assert signals["time"].iloc[-1] == pytest.approx(record["interrupted_at"], abs=0.1)


SWEEP = """
title = "interrupted"
seeds = [1, 2, 3]
duration = 20.0
[[variants]]
name = "A"
scenario = "paper-a"
[grid]
"controller.mass_error" = [-0.5, 0.0]
"""


@pytest.mark.slow
def test_interrupting_a_sweep_keeps_finished_cases_and_a_rerun_resumes(
    fmu_dir: Path, tmp_path: Path
) -> None:
    path, out = tmp_path / "six.toml", tmp_path / "sweep"
    path.write_text(SWEEP)
    table = out / "cases.csv"
    proc = _start(fmu_dir, "sweep", str(path), "--out", str(out), "--workers", "2")
    _wait_for(table, 1, timeout=300)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err[-3000:]
    assert "Traceback" not in err
    assert "the same command resumes the sweep" in err
    kept = pd.read_csv(table)
    assert 1 <= len(kept) < 6
    assert (kept["status"] == "ok").all()  # an interrupted case is not a row
    again = _run(fmu_dir, "-q", "sweep", str(path), "--out", str(out), "--workers", "2")
    assert again.returncode == 0, again.stderr[-3000:]
    rows = pd.read_csv(table)
    assert len(rows) == 6
    assert rows["case_id"].is_unique
    assert (rows["status"] == "ok").all()
    pd.testing.assert_frame_equal(
        rows.iloc[: len(kept)].drop(columns="wall_time_s"), kept.drop(columns="wall_time_s")
    )


# ------------------------------------------------------------------ determinism


def test_a_run_is_byte_identical_twice_and_another_seed_differs(
    fmu_dir: Path, tmp_path: Path
) -> None:
    files = []
    for name, seed in (("a", 1), ("b", 1), ("c", 2)):
        out = tmp_path / name
        proc = _run(fmu_dir, "-q", "run", "station-keeping", "--duration", "30", "--no-plots",
                    "--out", str(out), "--set", f"plant.seed={seed}")  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        files.append((out / "signals.csv").read_bytes())
    assert files[0] == files[1]
    assert files[0] != files[2]
    a, c = (pd.read_csv(tmp_path / n / "signals.csv") for n in ("a", "c"))
    assert a["time"].equals(c["time"])
    assert (a["plant.pose_meas.x"] - c["plant.pose_meas.x"]).abs().max() > 0.1  # other noise


# ------------------------------------------------------------------ fuzz: valid scenarios

BEAUFORT_5 = 10.7  # m/s, the upper wind speed of Beaufort 5


@st.composite
def valid_overrides(draw: st.DrawFn) -> dict[str, Any]:
    """A sea state up to Beaufort 5, a start within 100 m at any heading, any jets lost."""
    angle = st.floats(-math.pi, math.pi)
    distance, bearing = draw(st.floats(0.0, 100.0)), draw(angle)
    settings_: dict[str, Any] = {
        "plant.seed": draw(st.integers(0, 2**31 - 1)),
        "plant.wind.speed": draw(st.floats(0.0, BEAUFORT_5)),
        "plant.wind.direction": draw(angle),
        "plant.current.speed": draw(st.floats(0.0, 0.514)),
        "plant.current.direction": draw(angle),
        "plant.waves.direction": draw(angle),
        "plant.waves.drift_mean": draw(st.floats(0.0, 4000.0)),
        "plant.waves.first_order": draw(st.booleans()),
        "plant.initial.x": distance * math.cos(bearing),
        "plant.initial.y": distance * math.sin(bearing),
        "plant.initial.psi": draw(angle),
    }
    for jet in "ABC":  # never, from the start, or during the run
        when = draw(st.sampled_from(["never", "start", "during"]))
        if when != "never":
            settings_[f"plant.jet_fail_time.{jet}"] = (
                0.0 if when == "start" else draw(st.floats(0.5, 19.5))
            )
    return settings_


def _toml(value: Any) -> str:
    return json.dumps(value) if not isinstance(value, bool) else str(value).lower()


@pytest.mark.slow
@settings(max_examples=12, deadline=None, suppress_health_check=list(HealthCheck))
@given(overrides=valid_overrides())
def test_random_valid_scenarios_give_a_result_or_a_clear_error(
    fmu_dir: Path, tmp_path_factory: pytest.TempPathFactory, overrides: dict[str, Any]
) -> None:
    out = tmp_path_factory.mktemp("fuzz") / "run"
    sets = [arg for key, v in overrides.items() for arg in ("--set", f"{key}={_toml(v)}")]
    proc = _run(
        fmu_dir,
        "-q",
        "run",
        "station-keeping",
        "--duration",
        "20",
        "--no-plots",
        "--out",
        str(out),
        *sets,
        timeout=300,
    )  # fmt: skip  (a hang fails here)
    assert "Traceback" not in proc.stderr, proc.stderr[-3000:]
    record = _record(out)
    if proc.returncode == 0:
        assert record["status"] == "completed"
        signals = pd.read_csv(out / "signals.csv")
        assert len(signals) == 201
        assert np.isfinite(signals.to_numpy(dtype=float)).all()
        energy = record["metrics"]["energy_thrust_squared_kN2s"]
        assert math.isfinite(energy)
        assert energy >= 0.0
    else:  # a clear error: which instance, when, why
        assert proc.returncode == 1, proc.stderr[-3000:]
        assert record["status"] == "failed"
        assert proc.stderr.startswith("run failed: FMU instance '"), proc.stderr[-3000:]


# ------------------------------------------------------------------ fuzz: malformed scenarios

KEYS = ["title", "duration", "step", "algorithm", "seed", "system", "order", "colour"]
TABLES = ["target", "parameters", "record", "steps", "events", "windows", "grid"]
scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(2**40), 2**40),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
)
values = st.recursive(
    scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=10), inner, max_size=4)
    ),
    max_leaves=10,
)


def _problems(load: Callable[[], object]) -> list[tuple[str, str]] | None:
    """The problems of a ScenarioError, or None if it loads; any other exception escapes."""
    try:
        load()
    except ScenarioError as err:
        return err.problems
    return None


def _dump(data: dict[str, Any]) -> str:
    """A TOML-ish rendering: often valid TOML, often not; both must give a ScenarioError."""
    lines = []
    for key, value in data.items():
        if isinstance(value, dict):
            lines.append(f"[{key}]")
            lines += [f"{json.dumps(k)} = {json.dumps(v)}" for k, v in value.items()]
        elif value is not None:
            lines.insert(0, f"{key} = {json.dumps(value)}")
    return "\n".join(lines) + "\n"


@settings(
    max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    data=st.dictionaries(st.sampled_from(KEYS + TABLES), values, max_size=6),
    raw=st.one_of(st.none(), st.text(max_size=80), st.binary(max_size=40)),
)
def test_random_malformed_scenarios_give_only_validation_errors(
    fmu_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, data: dict[str, Any],
    raw: str | bytes | None,
) -> None:  # fmt: skip
    monkeypatch.setattr("orchestrator.engine.scenario.DEFAULT_FMU_DIR", fmu_dir)
    path = tmp_path / "random.toml"
    if raw is None:
        path.write_text(_dump(data))
    elif isinstance(raw, bytes):
        path.write_bytes(raw)
    else:
        path.write_text(raw)
    problems = _problems(lambda: load_scenario(path))
    assert problems is None or problems  # None: a random file that is a valid scenario
    assert all(isinstance(msg, str) and msg for _, msg in problems or [])


def _paths(node: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every key path of a parsed TOML document, tables and arrays included."""
    items = node.items() if isinstance(node, dict) else enumerate(node)
    out = []
    for key, value in items:
        out.append((*prefix, key))
        if isinstance(value, (dict, list)):
            out += _paths(value, (*prefix, key))
    return out


BASE = {
    **tomllib.loads((ROOT / "orchestrator" / "scenarios" / "gnss-dropout.toml").read_text()),
    "events": [{"time": 1.0, "instance": "controller", "variable": "reference.x", "value": 1.0}],
    "steps": {"controller": 0.1},
}
BASE["record"] = {"interval": 0.1, "variables": {"plant": ["pose.*"]}}


@settings(
    max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(where=st.sampled_from(_paths(BASE)), value=values)
def test_a_real_scenario_with_any_value_replaced_gives_only_validation_errors(
    fmu_dir: Path, monkeypatch: pytest.MonkeyPatch, where: tuple[Any, ...], value: Any
) -> None:
    monkeypatch.setattr("orchestrator.engine.scenario.DEFAULT_FMU_DIR", fmu_dir)
    data = copy.deepcopy(BASE)
    node = data
    for key in where[:-1]:
        node = node[key]
    node[where[-1]] = value
    problems = _problems(lambda: _validate(data, "mutated", ROOT / "mutated.toml"))
    assert problems is None or problems
