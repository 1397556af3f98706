"""The controller FMU: the wrapper in-process, and the built FMU through fmpy in subprocesses."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fmpy.validation import validate_fmu
from pythonfmu.enums import Fmi2Status

from fmus.controller.backstepping_controller import BacksteppingController
from fmus.docs import interface_table
from fmus.numerics import backstepping as bs
from fmus.numerics.errors import ParameterError
from fmus.numerics.parameters import from_flat

from .conftest import ROOT, run_fmus

H = 0.05
STEPS = 120
INPUTS = (
    [f"pose_meas.{a}" for a in ("x", "y", "psi")]
    + [f"velocity_meas.{a}" for a in ("u", "v", "r")]
    + [f"tau_c.{a}" for a in ("Fx", "Fy", "Nz")]
    + [f"reference.{a}" for a in ("x", "y", "psi", "u", "v", "r")]
)
OUTPUTS = (
    [f"tau_cmd.{a}" for a in ("Fx", "Fy", "Nz")]
    + [f"error.{a}" for a in ("x", "y", "psi")]
    + ["lyapunov"]
    + [f"estimate.{a}" for a in ("x", "y", "psi", "u", "v", "r", "bx", "by", "bn")]
)
CASES = {
    "paper-a": {},
    "paper-b": {"variant": 2},
    "observer-b": {"variant": 2, "observer": 1, "mass_error": -0.3},
}


def input_sequence(steps: int = STEPS, seed: int = 5) -> np.ndarray:
    """Noisy measurements of a platform drifting toward the target, a smooth τ_c."""
    rng = np.random.default_rng(seed)
    t = np.arange(steps + 1) * H
    rows = np.zeros((steps + 1, len(INPUTS)))
    rows[:, 0] = -20.0 + 0.3 * t + rng.uniform(-1, 1, t.size)
    rows[:, 1] = -20.0 + 0.2 * t + rng.uniform(-1, 1, t.size)
    rows[:, 2] = math.radians(-20.0) + 0.01 * t + rng.uniform(-0.017, 0.017, t.size)
    rows[:, 3:6] = np.array([0.3, 0.2, 0.01]) + rng.normal(0, [0.05, 0.05, 0.002], (t.size, 3))
    rows[:, 6] = 30e3 * np.sin(0.5 * t)
    rows[:, 7] = -20e3 * np.cos(0.3 * t)
    rows[:, 8] = 2e5 * np.sin(0.2 * t)
    rows[:, 9:12] = [1.0, -2.0, 0.05]  # a target off the origin
    return rows


def _out(out: bs.ControllerOutputs) -> list[float]:
    return [*out.tau_cmd, *out.error, out.lyapunov, *out.estimate]


def law_run(
    model: Any, init: Callable[[], Any], sample: Callable[..., Any], rows: np.ndarray
) -> np.ndarray:
    """A controller law called directly on ``rows`` of INPUTS: the first at initialization (Δt =
    0, state discarded, as the wrappers do), then one sample per step."""

    def inputs(row: np.ndarray) -> bs.ControllerInputs:
        return bs.ControllerInputs(row[0:3], row[3:6], row[6:9], row[9:12], row[12:15])

    state = init()
    _, first = sample(model, state, inputs(rows[0]), 0.0)
    result = [_out(first)]
    for row in rows[1:]:
        state, out = sample(model, state, inputs(row), H)
        result.append(_out(out))
    return np.array(result)


def numerics_run(parameters: dict[str, Any], rows: np.ndarray) -> np.ndarray:
    """The reference: the backstepping numerics called directly, one sample per step."""
    model = bs.ControllerModel.from_params(from_flat(bs.ControllerParams, parameters))
    return law_run(model, bs.controller_init, bs.control_step, rows)


def _events(rows: np.ndarray) -> list[list[Any]]:
    return [[k, dict(zip(INPUTS, map(float, row), strict=True))] for k, row in enumerate(rows[1:])]


# ------------------------------------------------------------------ the wrapper in-process


def _slave(parameters: dict[str, Any], cls: type = BacksteppingController) -> Any:
    slave = cls(instance_name="controller")
    slave.values.update(parameters)
    slave.setup_experiment(0.0)
    slave.enter_initialization_mode()
    return slave


def wrapper_run(
    parameters: dict[str, Any], rows: np.ndarray, cls: type = BacksteppingController
) -> np.ndarray:
    """A controller wrapper driven in-process on ``rows`` of INPUTS; OUTPUTS after each."""
    slave = _slave(parameters, cls)
    slave.values.update(dict(zip(INPUTS, rows[0], strict=True)))
    slave.exit_initialization_mode()
    got = [slave.read(OUTPUTS)]
    for k, row in enumerate(rows[1:]):
        slave.values.update(dict(zip(INPUTS, row, strict=True)))
        assert slave.do_step(k * H, H)
        got.append(slave.read(OUTPUTS))
    return np.array(got)


@pytest.mark.parametrize("case", sorted(CASES))
def test_wrapper_matches_numerics(case: str) -> None:
    rows = input_sequence()
    np.testing.assert_allclose(
        wrapper_run(CASES[case], rows), numerics_run(CASES[case], rows), rtol=0, atol=1e-12
    )


def test_wrapper_defaults_are_the_papers_gains_per_case() -> None:
    params = _slave({"variant": 2}).parameters(bs.ControllerParams)
    assert params.gains == bs.GainsB()
    assert (params.gains.k, params.gains.c_u, params.gains.tau2) == (0.5, 2.0, 0.7)
    assert _slave({}).parameters(bs.ControllerParams).gains == bs.GainsA()


def test_wrapper_refuses_bad_parameters() -> None:
    slave = _slave({"variant": 3, "gains_a.k": 0.0, "mass_error": -1.0})
    with pytest.raises(ParameterError):
        slave.exit_initialization_mode()
    messages = [m.msg for m in slave.log_queue if m.status == Fmi2Status.error]
    expected = ("variant = 3", "gains_a.k = 0.0", "mass_error = -1.0: must be a finite number > -1")
    for text in expected:
        assert any(text in m for m in messages), (text, messages)


def test_wrapper_refuses_non_finite_input_and_keeps_state() -> None:
    slave = _slave({"variant": 2, "observer": 1})
    slave.exit_initialization_mode()
    rows = input_sequence(3)
    slave.values.update(dict(zip(INPUTS, rows[1], strict=True)))
    assert slave.do_step(0.0, H)
    before, state = slave.read(OUTPUTS), slave._state
    slave.values["tau_c.Nz"] = math.inf
    assert slave.do_step(H, H) is False
    assert slave._state is state
    assert slave.read(OUTPUTS) == before
    assert any("tau_c.Nz = inf" in m.msg for m in slave.log_queue)


# ------------------------------------------------------------------ the built FMU


@pytest.mark.fmu
def test_built_fmu_is_clean_and_documented(fmu_dir: Path) -> None:
    fmu = fmu_dir / "BacksteppingController.fmu"
    assert validate_fmu(str(fmu)) == []
    readme = (ROOT / "fmus" / "controller" / "README.md").read_text()
    assert interface_table(fmu) in readme, "run `python build_fmus.py && python -m fmus.docs`"


def case_runs(fmu: str, cases: dict[str, dict[str, Any]], rows: np.ndarray) -> list[dict[str, Any]]:
    """Runs (for ``run_fmus``) of a controller FMU on ``rows`` of INPUTS, one per case."""
    return [
        {
            "fmu": fmu,
            "instance": case,
            "parameters": cases[case],
            "inputs": dict(zip(INPUTS, map(float, rows[0]), strict=True)),
            "events": _events(rows),
            "steps": STEPS,
            "step_size": H,
            "outputs": OUTPUTS,
        }
        for case in sorted(cases)
    ]


def bad_runs(fmu: str, bad_parameters: dict[str, Any]) -> list[dict[str, Any]]:
    """Two runs of a controller FMU: ``bad_params`` with ``bad_parameters``, and ``bad_input``
    with a NaN ``pose_meas.y`` at its third step."""
    events = _events(input_sequence(4))
    events[2][1] = {**events[2][1], "pose_meas.y": float("nan")}
    return [
        {
            "fmu": fmu,
            "instance": "bad_params",
            "parameters": bad_parameters,
            "steps": 1,
            "step_size": H,
            "outputs": OUTPUTS,
        },
        {
            "fmu": fmu,
            "instance": "bad_input",
            "events": events,
            "steps": 4,
            "step_size": H,
            "outputs": OUTPUTS,
            "continue_on_error": True,
        },
    ]


def check_bad_runs(result: dict[str, Any], texts: list[str]) -> None:
    """The last two runs of ``result`` are :func:`bad_runs`: refused at initialization naming
    each of ``texts``, and a refused step (discard) naming the NaN, the state kept."""
    bad_params, bad_input = result["runs"][-2:]
    logged = {(inst, m) for inst, _, m in result["log"]}
    assert bad_params["failed_at"] == 0
    for text in texts:
        assert any(i == "bad_params" and text in m for i, m in logged), text
    assert bad_input["failed_at"] == 3
    assert "discard" in bad_input["error"]
    assert any(i == "bad_input" and "pose_meas.y = nan" in m for i, m in logged)
    assert bad_input["trajectory"][3] == bad_input["trajectory"][2]


@pytest.mark.fmu
def test_built_fmu_matches_numerics(fmu_dir: Path, tmp_path: Path) -> None:
    rows = input_sequence()
    result = run_fmus(case_runs(str(fmu_dir / "BacksteppingController.fmu"), CASES, rows), tmp_path)
    for case, run in zip(sorted(CASES), result["runs"], strict=True):
        assert run["error"] is None, run["error"]
        np.testing.assert_allclose(
            np.array(run["trajectory"]), numerics_run(CASES[case], rows), rtol=0, atol=1e-12
        )


@pytest.mark.fmu
def test_built_fmu_refuses_bad_input(fmu_dir: Path, tmp_path: Path) -> None:
    fmu = str(fmu_dir / "BacksteppingController.fmu")
    result = run_fmus(bad_runs(fmu, {"variant": 0, "gains_b.tau2": -1.0}), tmp_path)
    check_bad_runs(result, ["variant = 0", "gains_b.tau2 = -1.0"])
