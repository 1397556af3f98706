"""Every mistake on the command line is one clear message, exit 2, no traceback, no hang.

By class: a system file that does not exist (any kind), a mistake of the command line named by
its option (not blamed on the scenario file), "did you mean" over whole settable names and over
scenario names, a worker count that is no count, the build hint that builds where the FMUs are
looked for, a sweep whose every case failed; then a fuzz of the CLI's argument lists
(Hypothesis) with the runs themselves stubbed: the only outcomes are a result or one message.
"""

from __future__ import annotations

import contextlib
import io
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from orchestrator import cli

from .conftest import run_cli


def _main(argv: list[str]) -> tuple[int, str, str]:
    """``cli.main(argv)`` in this process: (exit status, stdout, stderr); argparse's exits too."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = cli.main(argv)
        except SystemExit as exit_:
            code = exit_.code if isinstance(exit_.code, int) else 2
    return code, out.getvalue(), err.getvalue()


def _one_message(code: int, stderr: str) -> None:
    assert code == 2, stderr
    assert "Traceback" not in stderr
    assert stderr.strip(), "no message"


@pytest.mark.fmu
@pytest.mark.parametrize("system", ["nope.ssp", "nope.xml", "nope.ssd", "nowhere/"])
def test_a_missing_system_file_is_one_line(system: str, fmu_dir: Path, tmp_path: Path) -> None:
    scenario = tmp_path / "s.toml"
    scenario.write_text(f'title = "x"\nsystem = "{system}"\nduration = 1.0\n')
    proc = run_cli(fmu_dir, "run", str(scenario), timeout=60)
    _one_message(proc.returncode, proc.stderr)
    assert "system: no such file" in proc.stderr


@pytest.mark.fmu
@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["--set", "plant.mass=abc"], "--set plant.mass: plant.mass is Real"),
        (["--duration", "-5"], "--duration: must be a number > 0"),
        (["--seed", "-3"], "--seed: must be an integer"),
        (["--set", "plant.mas=1"], "did you mean mass?"),
        (["--set", "controller.k1=1"], "did you mean gains_a.k1, gains_b.k1?"),
    ],
)
def test_a_command_line_mistake_is_named_by_its_option(
    args: list[str], expected: str, fmu_dir: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr("orchestrator.engine.scenario.DEFAULT_FMU_DIR", fmu_dir)
    code, _, stderr = _main(["run", "paper-a", *args])
    _one_message(code, stderr)
    assert "error: the command line: 1 problem(s)" in stderr
    assert expected in stderr
    assert "paper-a.toml" not in stderr  # not the file's problem


@pytest.mark.fmu
def test_did_you_mean_suggests_only_what_can_be_set(
    fmu_dir: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``pose_true.x`` is an output of the plant: never suggested for ``pose_tru.x``."""
    monkeypatch.setattr("orchestrator.engine.scenario.DEFAULT_FMU_DIR", fmu_dir)
    code, _, stderr = _main(["run", "paper-a", "--set", "plant.pose_tru.x=1"])
    _one_message(code, stderr)
    assert "pose_true.x" not in stderr


def test_a_misspelt_scenario_name_gets_a_suggestion() -> None:
    code, _, stderr = _main(["run", "paper-aa"])
    _one_message(code, stderr)
    assert "did you mean paper-a" in stderr


@pytest.mark.parametrize("command", ["sweep", "capability"])
@pytest.mark.parametrize("workers", ["0", "-2"])
def test_a_worker_count_below_one_is_refused(command: str, workers: str) -> None:
    target = ["table2-smoke"] if command == "sweep" else []
    code, _, stderr = _main([command, *target, "--workers", workers])
    _one_message(code, stderr)
    assert "--workers" in stderr
    assert "must be at least 1" in stderr


def test_the_build_hint_builds_where_the_fmus_are_looked_for(tmp_path: Path) -> None:
    proc = run_cli(tmp_path, "run", "paper-a", timeout=60)  # VERENIKI_FMU_DIR: an empty folder
    _one_message(proc.returncode, proc.stderr)
    assert f"python build_fmus.py --dest {tmp_path}" in proc.stderr


@pytest.mark.fmu
def test_a_sweep_whose_every_case_failed_says_so(fmu_dir: Path, tmp_path: Path) -> None:
    sweep = tmp_path / "bad.toml"
    sweep.write_text(
        'title = "every case fails"\nseeds = [1]\nduration = 1.0\n'
        '[[variants]]\nname = "A"\nscenario = "paper-a"\n'
        'set = { "plant.mass" = -1.0 }\n'  # refused by the FMU at initialisation, every case
        '[grid]\n"controller.mass_error" = [0.0, 0.1]\n'
    )
    proc = run_cli(fmu_dir, "sweep", str(sweep), "--serial", "--out", str(tmp_path / "o"))
    assert proc.returncode == 1, proc.stderr[-2000:]
    assert "every one of its 2 cases failed" in proc.stderr
    assert "mass" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert "KeyError" not in proc.stderr


_WORDS = st.sampled_from(
    [
        "run", "sweep", "capability", "export", "list", "compare", "host-env", "build",
        "paper-a", "paper-aa", "table2-smoke", "nope.toml", "nope.ssp", "--set", "plant.mass=abc",
        "plant.mass=2", "x=1", "=", "--duration", "-5", "0", "1e400", "nan", "--seed", "-1",
        "--workers", "--directions", "--failures", "intact,D", "--resolution", "--window",
        "--settle", "--controller", "lqr", "--seeds", "1-x", "--out", "--algorithm", "jacobi",
        "--scheduler", "-q", "-v", "--help", "--static-only", "--full", "--only", "",
    ]
)  # fmt: skip


@settings(
    max_examples=150,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(argv=st.lists(_WORDS, max_size=7))
def test_the_cli_gives_a_result_or_one_message(
    argv: list[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """With the runs stubbed (nothing simulated), any argument list ends in an exit status and,
    for a mistake, a message: never a traceback, never an exception out of ``main``."""

    def stub(*args: Any, **kwargs: Any) -> Any:
        raise cli.ScenarioError("stub", [("", "the fuzz does not run anything")])

    for name in ("run_scenario", "run_sweep", "export_scenario"):
        monkeypatch.setattr(cli, name, stub)
    monkeypatch.setattr("orchestrator.study.capability.run_capability", stub)
    monkeypatch.setattr(cli, "_cmd_build", lambda args: 0)
    monkeypatch.setattr(cli, "_cmd_compare", lambda args: 0)
    monkeypatch.chdir(tmp_path)
    code, _, stderr = _main(argv)
    assert code in (0, 1, 2), (argv, stderr)
    assert "Traceback" not in stderr, (argv, stderr)
    if code == 2:
        assert stderr.strip(), argv


@pytest.mark.fmu
@pytest.mark.parametrize(
    ("args", "env", "expected"),
    [
        (["export", "paper-a", "{file}"], {}, "File exists"),
        (["compare", "--out", "{file}"], {}, "Not a directory"),
        (
            ["-q", "run", "paper-a", "--duration", "1", "--out", "{tmp}/r"],
            {"VERENIKI_UNPACK_DIR": "{file}/sub"},
            "Not a directory",
        ),
        (["sweep", "{tmp}/bad.toml"], {}, "not valid TOML"),
    ],
)
def test_a_path_that_cannot_be_used_is_one_message(
    args: list[str], env: dict[str, str], expected: str, fmu_dir: Path, tmp_path: Path
) -> None:
    import os  # noqa: PLC0415
    import subprocess  # noqa: PLC0415
    import sys  # noqa: PLC0415

    (tmp_path / "afile").write_text("not a folder")
    (tmp_path / "bad.toml").write_text("title = \n")
    fill = {"file": str(tmp_path / "afile"), "tmp": str(tmp_path)}
    argv = [a.format(**fill) for a in args]
    environ = {**os.environ, "VERENIKI_FMU_DIR": str(fmu_dir)}
    environ.update({k: v.format(**fill) for k, v in env.items()})
    proc = subprocess.run(
        [sys.executable, "-m", "orchestrator", *argv],
        env=environ, capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip
    _one_message(proc.returncode, proc.stderr)
    assert expected in proc.stderr


def test_a_scheduler_without_workers_is_a_message_not_a_hang(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from dask.distributed import LocalCluster  # noqa: PLC0415

    from orchestrator.engine.scenario import UsageError  # noqa: PLC0415
    from orchestrator.study import sweep  # noqa: PLC0415

    monkeypatch.setattr(sweep, "WORKER_WAIT_S", 1.0)
    with LocalCluster(n_workers=0, processes=False, dashboard_address=":0") as cluster:
        address = cluster.scheduler_address
        with pytest.raises(UsageError, match="has no worker after 1 s: start one with"):  # noqa: SIM117
            with sweep.dask_client(address, None):
                pytest.fail("the work would wait for ever")


def test_a_folder_given_as_a_scenario_is_named_so(tmp_path: Path) -> None:
    code, _, stderr = _main(["run", str(tmp_path)])
    _one_message(code, stderr)
    assert "is a folder: give a scenario file" in stderr
