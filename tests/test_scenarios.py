"""Scenarios: the built-in ones load; every kind of mistake is reported once, with its key."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from orchestrator.engine.scenario import ScenarioError, builtin_scenarios, load_scenario
from orchestrator.study.run import _read_columns

from .conftest import ROOT

pytestmark = pytest.mark.fmu  # reads the built FMUs' model descriptions
EXPECTED = {
    "paper-a",
    "paper-a-tul",
    "paper-b",
    "paper-b-tul",
    "paper-b-tul-printed",
    "paper-efficient",
    "station-keeping",
    "jet-failure",
    "gnss-dropout",
    "paper-pid",
    "paper-mpc",
}
GOOD = """
title = "a user's scenario"
duration = 1.0
step = 0.05
[parameters.controller]
variant = 2
"""


@pytest.fixture(autouse=True)
def _built(fmu_dir: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr("orchestrator.engine.scenario.DEFAULT_FMU_DIR", fmu_dir)


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "mine.toml"
    path.write_text(text)
    return path


def test_every_builtin_scenario_loads_and_validates() -> None:
    assert set(builtin_scenarios()) == EXPECTED
    for name in EXPECTED:
        scenario = load_scenario(name)
        assert scenario.duration > 0
        assert scenario.macro_steps * scenario.step == pytest.approx(scenario.duration)
        assert {s.name for s in scenario.system.simulators} == {"plant", "controller", "allocator"}


def test_a_good_user_scenario_loads(tmp_path: Path) -> None:
    scenario = load_scenario(_write(tmp_path, GOOD))
    assert scenario.parameters == {"controller": {"variant": 2}}
    assert scenario.algorithm == "gauss-seidel"
    assert scenario.record_every == 1


def _scenario(top: dict[str, object], extra: str = "") -> str:
    lines = [f"{k} = {v!r}".replace("'", '"') for k, v in top.items()]
    return "\n".join(lines) + "\n" + GOOD.split("duration = 1.0\nstep = 0.05\n", 1)[1] + extra


@pytest.mark.parametrize(
    ("top", "extra", "key", "message"),
    [
        ({"colour": "red"}, "", "colour", "unknown key"),
        ({}, "[target]\nradius = -5.0", "target.radius", "must be a number > 0"),
        ({"step": 0.03}, "", "step", "does not divide the duration"),
        ({"step": 0.0}, "", "step", "must be a number > 0"),
        ({"algorithm": "newton"}, "", "algorithm", "must be one of"),
        ({"seed": "one"}, "", "seed", "must be an integer"),
        ({}, "[parameters.ship]\nmass = 1.0", "parameters.ship.mass", "unknown instance 'ship'"),
        ({}, "[parameters.plant]\nmas = 1.0", "parameters.plant.mas", "has no variable 'mas'"),
        ({}, "[parameters.plant]\nmass = 'heavy'", "parameters.plant.mass", "is Real"),
        (
            {},
            "[parameters.allocator]\nsaturation = 1.5",
            "parameters.allocator.saturation",
            "is Integer",
        ),
        ({}, '[parameters.plant]\n"pose.x" = 1.0', "parameters.plant.pose.x", "is an output"),
        (
            {},
            "[[events]]\ntime = 5.0\ninstance = 'controller'\nvariable = 'reference.x'\n"
            "value = 1.0",
            "events[0].time",
            "must be within the run",
        ),
        (
            {},
            "[[events]]\ntime = 0.5\ninstance = 'plant'\nvariable = 'jet_thrust_cmd.A'\n"
            "value = 1.0",
            "events[0].variable",
            "driven by a connection",
        ),
        ({}, "[[events]]\ntime = 0.5\ninstance = 'plant'", "events[0]", "missing value, variable"),
        ({}, "[record]\ninterval = 0.07", "record.interval", "multiple of step"),
        ({}, "[[windows]]\nname = 'w'\nstart = -1.0", "windows[0].start", "must be a number >= 0"),
        ({}, "[[windows]]\nname = 'w'\nstart = 0.5\nend = 0.2", "windows[0].end", "> start = 0.5"),
        ({}, "[[windows]]\nstart = 0.5", "windows[0].name", "non-empty string"),
        ({}, "[[windows]]\nname = 'w'\nstart = 0.5\nto = 1", "windows[0].to", "unknown key"),
        ({}, "[record.variables]\nplant = ['pose.q*']", "record.variables.plant", "matches no"),
    ],
)
def test_each_mistake_is_reported_with_its_key(
    tmp_path: Path, top: dict[str, object], extra: str, key: str, message: str
) -> None:
    fields = {"title": "mine", "duration": 1.0, "step": 0.05, **top}
    with pytest.raises(ScenarioError) as info:
        load_scenario(_write(tmp_path, _scenario(fields, extra)))
    problems = dict(info.value.problems)
    assert key in problems, problems
    assert message in problems[key]


def test_all_problems_come_in_one_error(tmp_path: Path) -> None:
    text = _scenario(
        {"colour": 1, "duration": 1.0, "step": 0.3},
        "[parameters.plant]\nmas = 1.0\n[record]\ninterval = 0.07\n",
    )
    with pytest.raises(ScenarioError) as info:
        load_scenario(_write(tmp_path, text))
    keys = {k for k, _ in info.value.problems}
    assert {"colour", "parameters.plant.mas", "record.interval", "step"} <= keys
    assert str(info.value).count("\n  - ") == len(info.value.problems)


def test_missing_fmu_gives_the_build_hint(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr("orchestrator.engine.scenario.DEFAULT_FMU_DIR", tmp_path / "nothing")
    with pytest.raises(ScenarioError) as info:
        load_scenario(_write(tmp_path, GOOD))
    assert f"run `python build_fmus.py --dest {tmp_path / 'nothing'}`" in str(info.value)
    assert "unknown simulator" not in str(info.value)  # its connections are not blamed again


def test_unknown_scenario_name_lists_the_builtins() -> None:
    with pytest.raises(ScenarioError, match=r"built-in: .*paper-a"):
        load_scenario("paper-z")


def _cli(*args: str, fmus: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "VERENIKI_FMU_DIR": str(fmus)}
    return subprocess.run(
        [sys.executable, "-m", "orchestrator", *args],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )


def test_cli_run_leaves_a_complete_run_folder(fmu_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    proc = _cli(
        "run",
        "paper-b-tul",
        "--duration",
        "5",
        "--out",
        str(out),
        "--set",
        "plant.seed=7",
        fmus=fmu_dir,
    )
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    run = json.loads((out / "run.json").read_text())
    assert run["status"] == "completed"
    assert run["start_values"]["plant"]["seed"] == 7
    assert set(run["fmus"]) == {"plant", "controller", "allocator"}
    assert all(f["guid"] for f in run["fmus"].values())
    assert run["metrics"]["energy_thrust_squared_kN2s"] > 0
    signals = pd.read_csv(out / "signals.csv")
    assert len(signals) == 101
    assert signals["time"].iloc[-1] == pytest.approx(5.0)
    assert {"plant.pose.x", "allocator.tul.p", "controller.tau_cmd.Fx"} <= set(signals.columns)
    assert (out / "report.md").read_text().count("plots/") >= 3
    assert len(list((out / "plots").glob("*.png"))) >= 3


def test_cli_bad_scenario_is_one_message_exit_2(fmu_dir: Path, tmp_path: Path) -> None:
    bad = _write(tmp_path, GOOD + "\n[parameters.plant]\nmas = 1.0\n")
    proc = _cli("run", str(bad), fmus=fmu_dir)
    assert proc.returncode == 2
    assert "parameters.plant.mas" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_cli_run_failure_keeps_signals_and_says_failed(fmu_dir: Path, tmp_path: Path) -> None:
    text = GOOD.replace("duration = 1.0", "duration = 2.0") + (
        "\n[parameters.plant]\nmass = -1.0\n"
    )
    out = tmp_path / "run"
    proc = _cli("run", str(_write(tmp_path, text)), "--out", str(out), fmus=fmu_dir)
    assert proc.returncode == 1
    assert "plant" in proc.stderr
    assert "mass = -1.0" in proc.stderr
    assert "Traceback" not in proc.stderr
    run = json.loads((out / "run.json").read_text())
    assert run["status"] == "failed"
    assert run["failed_instance"] == "plant"
    assert (out / "signals.csv").exists()


def test_cli_list_names_every_builtin(fmu_dir: Path) -> None:
    proc = _cli("list", fmus=fmu_dir)
    assert proc.returncode == 0
    scenarios, sweeps = proc.stdout.split("sweeps (built-in):")
    assert {line.split()[0] for line in scenarios.splitlines()[1:]} == EXPECTED
    assert {"table2", "directions", "tul-a"} <= {
        line.split()[0] for line in sweeps.splitlines()[1:]
    }


def test_windows_past_a_shortened_run_are_skipped_or_cut(tmp_path: Path) -> None:
    text = GOOD + "[[windows]]\nname = 'late'\nstart = 5.0\n[[windows]]\nname = 'cut'\n"
    text += "start = 0.5\nend = 9.0\n"
    scenario = load_scenario(_write(tmp_path, text))
    assert scenario.windows == (("cut", 0.5, 1.0),)


@pytest.mark.parametrize("every", [1, 7, 100_000])
def test_signals_are_thinned_across_chunks_keeping_the_last_row(tmp_path: Path, every: int) -> None:
    n = 250_001  # three chunks of the reader
    path = tmp_path / "signals.csv"
    pd.DataFrame({"time": np.arange(n) * 0.05, "k": np.arange(n), "other": 0.0}).to_csv(
        path, index=False
    )
    thinned = _read_columns(path, {"time", "k", "absent"}, every)
    assert list(thinned.columns) == ["time", "k"]
    expected = list(range(0, n, every))
    expected += [] if expected[-1] == n - 1 else [n - 1]
    assert thinned["k"].tolist() == expected
