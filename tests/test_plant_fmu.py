"""The plant FMU: the wrapper in-process, and the built FMU through fmpy in fresh subprocesses."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu
from pythonfmu.enums import Fmi2Status

from fmus.docs import interface_table
from fmus.fmi.osp import validate_osp_model_description
from fmus.numerics import plant
from fmus.numerics.errors import ParameterError
from fmus.numerics.parameters import JETS, from_flat, specs
from fmus.plant.vereniki_plant import VerenikiPlant

from .conftest import ROOT, run_fmus

H = 0.05
OUTPUTS = (
    [
        "pose.x",
        "pose.y",
        "pose.psi",
        "velocity.u",
        "velocity.v",
        "velocity.r",
        "pose_meas.x",
        "pose_meas.y",
        "pose_meas.psi",
        "velocity_meas.u",
        "velocity_meas.v",
        "velocity_meas.r",
        "gnss_ok",
    ]
    + [f"jet_thrust.{j}" for j in JETS]
    + [f"jet_angle.{j}" for j in JETS]
    + [f"jet_ok.{j}" for j in JETS]
    + [
        "tau_c.Fx",
        "tau_c.Fy",
        "tau_c.Nz",
        "tau_env.Fx",
        "tau_env.Fy",
        "tau_env.Nz",
        "energy.thrust_squared",
        "energy.thrust_impulse",
        "energy.propulsion",
    ]
)
COMMANDS = {
    "jet_thrust_cmd.A": 15_000.0,
    "jet_thrust_cmd.B": 8_000.0,
    "jet_thrust_cmd.C": 25_000.0,  # beyond J_max: saturated, not an error
    "jet_angle_cmd.A": 1.2,
    "jet_angle_cmd.B": -2.5,
    "jet_angle_cmd.C": 3.0,
}


def _flat_outputs(out: plant.PlantOutputs) -> list[float]:
    values = [
        *out.pose,
        *out.velocity,
        *out.pose_meas,
        *out.velocity_meas,
        float(out.gnss_ok),
        *out.jet_thrust,
        *out.jet_angle,
        *map(float, out.jet_ok),
        *out.tau_c,
        *out.tau_env,
        *out.energy,
    ]
    return [float(v) for v in values]


def numerics_loop(
    parameters: dict[str, Any], commands: dict[str, float], steps: int, h: float = H
) -> np.ndarray:
    """The reference: a plain Python loop over the numerics, no FMI at all."""
    p = from_flat(plant.PlantParams, parameters)
    model = plant.PlantModel.from_params(p)
    rng = np.random.default_rng(p.seed)
    state = plant.initial_state(model, 0.0, rng)
    thrust = np.array([commands[f"jet_thrust_cmd.{j}"] for j in JETS])
    angle = np.array([commands[f"jet_angle_cmd.{j}"] for j in JETS])
    rows = [_flat_outputs(plant.outputs(model, state))]
    for k in range(steps):
        state = plant.step(model, state, thrust, angle, k * h + h, rng)
        rows.append(_flat_outputs(plant.outputs(model, state)))
    return np.array(rows)


# ------------------------------------------------------------------ the wrapper in-process


def _slave(parameters: dict[str, Any] | None = None) -> VerenikiPlant:
    slave = VerenikiPlant(instance_name="plant")
    for name, value in (parameters or {}).items():
        slave.values[name] = value
    slave.setup_experiment(0.0)
    slave.enter_initialization_mode()
    return slave


def _wrapper_run(parameters: dict[str, Any], commands: dict[str, float], steps: int) -> np.ndarray:
    slave = _slave(parameters)
    slave.values.update(commands)
    slave.exit_initialization_mode()
    rows = [slave.read(OUTPUTS)]
    for k in range(steps):
        assert slave.do_step(k * H, H)
        rows.append(slave.read(OUTPUTS))
    return np.array(rows, dtype=float)


def test_wrapper_matches_numerics_loop() -> None:
    params = {
        "seed": 7,
        "waves.first_order": True,
        "jet_fail_time.B": 1.0,
        "gnss_dropout.start": 0.5,
        "gnss_dropout.duration": 1.0,
    }
    np.testing.assert_allclose(
        _wrapper_run(params, COMMANDS, 60), numerics_loop(params, COMMANDS, 60), rtol=0, atol=1e-12
    )


def test_wrapper_declares_every_parameter_with_its_default() -> None:
    slave = VerenikiPlant(instance_name="plant")
    declared = {v.name: v for v in slave.vars.values()}
    for spec in specs(plant.PlantParams):
        assert declared[spec.name].causality.name == "parameter"
        assert slave.values[spec.name] == spec.default


def test_wrapper_saturates_commands_beyond_limits() -> None:
    slave = _slave({"tau_thrust": 0.5})
    slave.values.update(
        {
            "jet_thrust_cmd.A": 1e9,
            "jet_thrust_cmd.B": -5e4,
            "jet_thrust_cmd.C": 20_000.0,
            "jet_angle_cmd.A": 40.0,
        }
    )
    slave.exit_initialization_mode()
    for k in range(400):  # 20 s: 40 τ_J, and 16 τ_φ after the rate-limited turn
        assert slave.do_step(k * H, H)
    thrust = slave.read(["jet_thrust.A", "jet_thrust.B", "jet_thrust.C"])
    np.testing.assert_allclose(thrust, [20_000.0, 0.0, 20_000.0], atol=1e-3)
    assert abs(slave.values["jet_angle.A"] - math.remainder(40.0, 2 * math.pi)) < 1e-6


def test_wrapper_refuses_bad_parameters_naming_each() -> None:
    slave = _slave(
        {
            "mass": 0.0,
            "tau_angle": -1.0,
            "noise.position": -0.5,
            "wind.direction": math.inf,
            "thrust_max": float("nan"),
        }
    )
    with pytest.raises(ParameterError) as info:
        slave.exit_initialization_mode()
    assert {p.name for p in info.value.problems} == {
        "mass",
        "tau_angle",
        "noise.position",
        "wind.direction",
        "thrust_max",
    }
    messages = [m.msg for m in slave.log_queue if m.status == Fmi2Status.error]
    assert any("mass = 0.0: must be a finite number > 0" in m for m in messages)
    assert any("wind.direction = inf" in m for m in messages)
    assert not slave.do_step(0.0, H)  # never steps on a model it could not build


@pytest.mark.parametrize("name", ["jet_thrust_cmd.B", "jet_angle_cmd.C"])
@pytest.mark.parametrize("bad", [float("nan"), math.inf, -math.inf])
def test_wrapper_refuses_non_finite_input_and_keeps_state(name: str, bad: float) -> None:
    slave = _slave()
    slave.values.update(COMMANDS)
    slave.exit_initialization_mode()
    assert slave.do_step(0.0, H)
    before = slave.read(OUTPUTS)
    state = slave._state
    slave.values[name] = bad
    assert slave.do_step(H, H) is False
    assert slave._state is state
    assert slave.read(OUTPUTS) == before
    assert any(name in m.msg and m.status == Fmi2Status.error for m in slave.log_queue)
    slave.values[name] = COMMANDS[name]  # recovers once the input is finite again
    assert slave.do_step(H, H)


# ------------------------------------------------------------------ the built FMU


@pytest.mark.fmu
def test_built_fmu_is_standards_clean(fmu_dir: Path) -> None:
    fmu = fmu_dir / "VerenikiPlant.fmu"
    assert validate_fmu(str(fmu)) == []
    assert validate_osp_model_description(fmu_dir / "VerenikiPlant_OspModelDescription.xml") == []
    md = read_model_description(str(fmu))
    assert md.modelName == md.coSimulation.modelIdentifier == "VerenikiPlant"
    assert md.defaultExperiment is not None
    assert md.defaultExperiment.stepSize == "0.05"
    assert all(v.description for v in md.modelVariables)
    units = {u.name for u in md.unitDefinitions}
    reals = [v for v in md.modelVariables if v.type == "Real"]
    assert all(v.unit in units for v in reals if v.unit)
    assert {v.name: v.unit for v in reals}["tau_c.Nz"] == "N.m"


@pytest.mark.fmu
def test_built_fmu_matches_numerics_loop(fmu_dir: Path, tmp_path: Path) -> None:
    params = {"seed": 3, "waves.first_order": True}
    result = run_fmus(
        [
            {
                "fmu": str(fmu_dir / "VerenikiPlant.fmu"),
                "instance": "plant",
                "parameters": params,
                "inputs": COMMANDS,
                "steps": 200,
                "step_size": H,
                "outputs": OUTPUTS,
            }
        ],
        tmp_path,
    )
    run = result["runs"][0]
    assert run["error"] is None
    np.testing.assert_allclose(
        np.array(run["trajectory"]), numerics_loop(params, COMMANDS, 200), rtol=0, atol=1e-12
    )


@pytest.mark.fmu
def test_built_fmu_refuses_bad_parameters(fmu_dir: Path, tmp_path: Path) -> None:
    result = run_fmus(
        [
            {
                "fmu": str(fmu_dir / "VerenikiPlant.fmu"),
                "instance": "plant",
                "parameters": {
                    "mass": -1.0,
                    "tau_thrust": 0.0,
                    "current.direction": float("nan"),
                    "noise.heading": -0.1,
                },
                "steps": 1,
                "step_size": H,
                "outputs": OUTPUTS,
            }
        ],
        tmp_path,
    )
    run = result["runs"][0]
    assert run["failed_at"] == 0
    assert "fmi2ExitInitializationMode" in run["error"]
    errors = [m for inst, status, m in result["log"] if inst == "plant" and status >= 3]
    for expected in (
        "mass = -1.0: must be a finite number > 0",
        "tau_thrust = 0.0: must be a finite number > 0",
        "current.direction = nan: must be a finite number",
        "noise.heading = -0.1: must be a finite number >= 0",
    ):
        assert any(expected in m for m in errors), (expected, errors)


@pytest.mark.fmu
def test_built_fmu_refuses_non_finite_input(fmu_dir: Path, tmp_path: Path) -> None:
    result = run_fmus(
        [
            {
                "fmu": str(fmu_dir / "VerenikiPlant.fmu"),
                "instance": "plant",
                "inputs": COMMANDS,
                "steps": 4,
                "step_size": H,
                "outputs": OUTPUTS,
                "events": [[2, {"jet_angle_cmd.A": float("nan")}], [3, {"jet_angle_cmd.A": 1.2}]],
                "continue_on_error": True,
            }
        ],
        tmp_path,
    )
    run = result["runs"][0]
    assert run["failed_at"] == 3
    assert "fmi2DoStep" in run["error"]
    assert "discard" in run["error"]
    traj = run["trajectory"]
    assert traj[3] == traj[2]  # the refused step left the state (and outputs) as they were
    assert traj[4] != traj[3]
    assert any("jet_angle_cmd.A = nan: must be finite" in m for _, _, m in result["log"])


@pytest.mark.fmu
def test_readme_interface_table_is_the_built_interface(fmu_dir: Path) -> None:
    readme = (ROOT / "fmus" / "plant" / "README.md").read_text()
    assert interface_table(fmu_dir / "VerenikiPlant.fmu") in readme, (
        "fmus/plant/README.md is out of date: run `python build_fmus.py && python -m fmus.docs`"
    )
