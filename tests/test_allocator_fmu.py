"""The allocator FMU: the wrapper in-process, and the built FMU through fmpy in subprocesses."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu
from pythonfmu.enums import Fmi2Status

from fmus.allocator.thrust_allocator import ThrustAllocator
from fmus.docs import interface_table
from fmus.fmi.osp import validate_osp_model_description
from fmus.numerics import allocation as al
from fmus.numerics.errors import InputError, ParameterError
from fmus.numerics.parameters import JETS, from_flat, specs

from .conftest import ROOT, run_fmus

H = 0.05
TAU = ("tau_cmd.Fx", "tau_cmd.Fy", "tau_cmd.Nz")
JETS_OK = tuple(f"jet_ok.{j}" for j in JETS)
OUTPUTS = (
    [f"jet_thrust_cmd.{j}" for j in JETS]
    + [f"jet_angle_cmd.{j}" for j in JETS]
    + ["tul.p", "tul.limit", "tul.distance", "tau_alloc.Fx", "tau_alloc.Fy", "tau_alloc.Nz"]
)
START: dict[str, Any] = {
    "tau_cmd.Fx": 40_000.0,
    "tau_cmd.Fy": -15_000.0,
    "tau_cmd.Nz": 2e5,
    "pose_meas.x": -20.0,
    "pose_meas.y": -20.0,
    "reference.x": 0.0,
    "reference.y": 0.0,
    "jet_angle.A": 0.4,
    "jet_angle.B": -2.0,
    "jet_angle.C": 3.0,
}
PARAMS: dict[str, Any] = {"tul.enabled": True, "tul.a": al.TUL_A_CASE_B}


def _events(steps: int) -> list[tuple[int, dict[str, Any]]]:
    """Inputs set before step k: the platform closing in, τ turning, then jets lost and back."""
    events: list[tuple[int, dict[str, Any]]] = []
    for k in range(steps):
        s = k / steps
        change: dict[str, Any] = {
            "tau_cmd.Fx": 40_000.0 * math.cos(6 * s),
            "tau_cmd.Fy": -15_000.0 + 30_000.0 * s,
            "tau_cmd.Nz": 2e5 * math.sin(9 * s),
            "pose_meas.x": -20.0 * (1 - s),
            "pose_meas.y": -20.0 * (1 - s) + 0.3 * math.sin(20 * s),
            "jet_angle.A": 0.4 + 2 * s,
        }
        if k == steps // 3:
            change["jet_ok.B"] = False
        if k == steps // 2:
            change["jet_ok.C"] = False  # one jet left: least squares, a warning
        if k == (3 * steps) // 4:
            change |= {"jet_ok.B": True, "jet_ok.C": True}
        events.append((k, change))
    return events


def numerics_loop(
    parameters: dict[str, Any],
    start: dict[str, Any],
    events: list[tuple[int, dict[str, Any]]],
    steps: int,
) -> tuple[np.ndarray, list[str]]:
    """The reference: a plain loop over the numerics, no FMI at all. Rows and warnings."""
    model = al.AllocatorModel.from_params(from_flat(al.AllocatorParams, parameters))
    values = dict.fromkeys(JETS_OK, True) | dict.fromkeys(START, 0.0) | start

    def inputs() -> al.AllocatorInputs:
        return al.AllocatorInputs.of(
            [values[n] for n in TAU],
            [values["pose_meas.x"], values["pose_meas.y"]],
            [values["reference.x"], values["reference.y"]],
            [values[n] for n in JETS_OK],
            [values[f"jet_angle.{j}"] for j in JETS],
        )

    def row(out: al.AllocatorOutputs) -> list[float]:
        scalars = [out.p, out.limit, out.distance]
        return [float(v) for v in (*out.thrust_cmd, *out.angle_cmd, *scalars, *out.tau_alloc)]

    state = al.initial_state(model, inputs().jet_angle)
    state, out = al.step(model, state, inputs(), latch=False)
    rows, warnings = [row(out)], [out.warning] if out.warning else []
    changes = dict(events)
    for k in range(steps):
        values.update(changes.get(k, {}))
        state, out = al.step(model, state, inputs())
        rows.append(row(out))
        warnings += [out.warning] if out.warning else []
    return np.array(rows), warnings


# ------------------------------------------------------------------ the wrapper in-process


def _slave(parameters: dict[str, Any] | None = None) -> ThrustAllocator:
    slave = ThrustAllocator(instance_name="allocator")
    slave.values.update(parameters or {})
    slave.setup_experiment(0.0)
    slave.enter_initialization_mode()
    return slave


def _warnings(slave: ThrustAllocator) -> list[str]:
    return [m.msg for m in slave.log_queue if m.status == Fmi2Status.warning]


def test_wrapper_matches_numerics_loop_and_warns_once() -> None:
    steps = 80
    events = _events(steps)
    slave = _slave(PARAMS)
    slave.values.update(START)
    slave.exit_initialization_mode()
    rows = [slave.read(OUTPUTS)]
    for k, change in events:
        slave.values.update(change)
        assert slave.do_step(k * H, H)
        rows.append(slave.read(OUTPUTS))
    expected, warnings = numerics_loop(PARAMS, START, events, steps)
    np.testing.assert_allclose(np.array(rows, dtype=float), expected, rtol=0, atol=1e-12)
    assert len(warnings) == 1
    assert _warnings(slave) == [f"allocator: {warnings[0]}"]
    assert "jets left: A" in warnings[0]
    # The run went through every regime: TUL below 1, saturation, and one jet lost.
    p = OUTPUTS.index("tul.p")
    assert expected[:, p].min() < 0.5
    assert expected[0, p] == expected[1, p] == 1.0
    limit = expected[:, OUTPUTS.index("tul.limit")]
    binds = expected[:, :3].max(axis=1) == limit
    assert np.any(binds & (expected[:, p] < 1.0))  # the TUL limit clipped a jet


def test_wrapper_latches_d_init_at_the_first_step_not_at_initialization() -> None:
    slave = _slave({"tul.enabled": True})
    slave.values.update(START)  # d = 28.28 m at initialization
    slave.exit_initialization_mode()
    assert slave.values["tul.p"] == 1.0
    slave.values.update({"pose_meas.x": -10.0, "pose_meas.y": 0.0})  # the master moved it
    assert slave.do_step(0.0, H)
    assert slave.values["tul.p"] == 1.0  # d_init = 10 m, latched here
    slave.values.update({"pose_meas.x": 0.0})
    assert slave.do_step(H, H)
    assert slave.values["tul.p"] == pytest.approx(math.exp((5.0 - 10.0) / 143.72), rel=1e-15)


def test_wrapper_declares_exactly_the_parameter_set_with_its_defaults() -> None:
    slave = ThrustAllocator(instance_name="allocator")
    declared = {v.name: v for v in slave.vars.values() if v.causality.name == "parameter"}
    expected = specs(al.AllocatorParams)
    assert list(declared) == [spec.name for spec in expected]
    assert [slave.values[spec.name] for spec in expected] == [spec.default for spec in expected]
    assert all(spec.doc in declared[spec.name].description for spec in expected)
    assert [slave.values[n] for n in JETS_OK] == [True, True, True]


def test_wrapper_refuses_bad_parameters_naming_each() -> None:
    slave = _slave({"tul.a": 0.0, "tul.radius": -1.0, "thrust_max": 0.0, "d_AG": math.nan})
    with pytest.raises(ParameterError) as info:
        slave.exit_initialization_mode()
    assert {p.name for p in info.value.problems} == {"tul.a", "tul.radius", "thrust_max", "d_AG"}
    messages = [m.msg for m in slave.log_queue if m.status == Fmi2Status.error]
    assert any("tul.a = 0.0: must be a finite number > 0" in m for m in messages)
    assert any("d_AG = nan: must be a finite number >= 0" in m for m in messages)
    assert not slave.do_step(0.0, H)  # never steps on a model it could not build


def test_wrapper_refuses_a_rank_deficient_geometry() -> None:
    slave = _slave({"d_DC": 0.0})
    with pytest.raises(ParameterError):
        slave.exit_initialization_mode()
    (message,) = [m.msg for m in slave.log_queue if m.status == Fmi2Status.error]
    assert "invalid parameter d_AG, d_DG, d_DC = (27.64, 13.82, 0.0)" in message
    assert "rank-deficient for jets B+C" in message


@pytest.mark.parametrize("name", ["tau_cmd.Fx", "tau_cmd.Nz", "pose_meas.y", "reference.x"])
@pytest.mark.parametrize("bad", [float("nan"), math.inf, -math.inf])
def test_wrapper_refuses_non_finite_input_and_keeps_state(name: str, bad: float) -> None:
    slave = _slave({"tul.enabled": True})
    slave.values.update(START)
    slave.exit_initialization_mode()
    assert slave.do_step(0.0, H)
    state, before = slave._state, slave.read(OUTPUTS)
    slave.values[name] = bad
    assert slave.do_step(H, H) is False
    assert (slave._state is state, slave.read(OUTPUTS)) == (True, before)
    errors = [m.msg for m in slave.log_queue if m.status == Fmi2Status.error]
    assert errors == [
        f"allocator: step at t = {H:g} s refused: non-finite input: {name} = {bad}: must be finite"
    ]
    slave.values[name] = START[name]  # recovers once the input is finite again
    assert slave.do_step(H, H)
    assert slave._state is not state


def test_wrapper_refuses_non_finite_start_input() -> None:
    slave = _slave()
    slave.values["tau_cmd.Fy"] = math.nan
    with pytest.raises(InputError, match=r"tau_cmd\.Fy = nan: must be finite"):
        slave.exit_initialization_mode()
    assert not slave.do_step(0.0, H)


# ------------------------------------------------------------------ the built FMU


@pytest.mark.fmu
def test_built_fmu_is_standards_clean(fmu_dir: Path) -> None:
    fmu = fmu_dir / "ThrustAllocator.fmu"
    assert validate_fmu(str(fmu)) == []
    osp = fmu_dir / "ThrustAllocator_OspModelDescription.xml"
    assert validate_osp_model_description(osp) == []
    md = read_model_description(str(fmu))
    assert md.modelName == md.coSimulation.modelIdentifier == "ThrustAllocator"
    assert md.defaultExperiment is not None
    assert (md.defaultExperiment.stopTime, md.defaultExperiment.stepSize) == ("107.0", "0.05")
    assert all(v.description for v in md.modelVariables)
    variables = {v.name: v for v in md.modelVariables}
    assert variables["tau_alloc.Nz"].unit == "N.m"
    assert (variables["jet_ok.B"].type, variables["jet_ok.B"].start) == ("Boolean", "true")
    assert (variables["saturation"].type, variables["saturation"].start) == ("Integer", "0")


def _run_built(
    fmu_dir: Path, tmp_path: Path, steps: int, **run: Any
) -> tuple[dict[str, Any], list[tuple[int, str]]]:
    """One instance ``allocator`` of the built FMU through fmpy in a fresh subprocess.

    Returns the run and its log as (status, message).
    """
    config = {"fmu": str(fmu_dir / "ThrustAllocator.fmu"), "instance": "allocator"}
    config |= {"steps": steps, "step_size": H, "outputs": OUTPUTS, **run}
    result = run_fmus([config], tmp_path)
    log = [(status, m) for inst, status, m in result["log"] if inst == "allocator"]
    return result["runs"][0], log


@pytest.mark.fmu
def test_built_fmu_matches_numerics_loop_and_warns_once(fmu_dir: Path, tmp_path: Path) -> None:
    steps = 200
    events = _events(steps)
    params = PARAMS | {"saturation": al.SATURATION_SCALE, "parasitic_reduction": True}
    run, log = _run_built(fmu_dir, tmp_path, steps, parameters=params, inputs=START, events=events)
    assert run["error"] is None
    expected, warnings = numerics_loop(params, START, events, steps)
    np.testing.assert_allclose(np.array(run["trajectory"]), expected, rtol=0, atol=1e-12)
    assert len(warnings) == 1
    assert [m for status, m in log if status == 1] == [f"allocator: {warnings[0]}"]


@pytest.mark.fmu
@pytest.mark.parametrize(
    ("parameters", "expected"),
    [
        (
            {"tul.a": -1.0, "tul.radius": 0.0, "thrust_max": float("inf"), "saturation": 3},
            [
                "tul.a = -1.0: must be a finite number > 0",
                "tul.radius = 0.0: must be a finite number > 0",
                "thrust_max = inf: must be a finite number > 0",
                "saturation = 3: must be an integer >= 0 and <= 1",
            ],
        ),
        ({"d_DC": 0.0}, ["d_AG, d_DG, d_DC = (27.64, 13.82, 0.0): must give B_a of full rank 3"]),
    ],
    ids=["ranges", "geometry"],
)
def test_built_fmu_refuses_bad_parameters(
    fmu_dir: Path, tmp_path: Path, parameters: dict[str, Any], expected: list[str]
) -> None:
    run, log = _run_built(fmu_dir, tmp_path, 1, parameters=parameters)
    assert (run["failed_at"], run["trajectory"]) == (0, [])
    assert "fmi2ExitInitializationMode" in run["error"]
    errors = [m for status, m in log if status >= 3]
    assert all(any(message in m for m in errors) for message in expected), (expected, errors)


@pytest.mark.fmu
def test_built_fmu_refuses_non_finite_input(fmu_dir: Path, tmp_path: Path) -> None:
    events = [
        [2, {"pose_meas.x": float("nan")}],
        [3, {"pose_meas.x": -19.0, "tau_cmd.Fx": float("-inf")}],
        [4, {"tau_cmd.Fx": 1_000.0}],
    ]
    run, log = _run_built(fmu_dir, tmp_path, 5, inputs=START, events=events, continue_on_error=True)
    assert run["failed_at"] == 3
    assert "fmi2DoStep" in run["error"]
    assert "discard" in run["error"]
    traj = run["trajectory"]
    assert traj[4] == traj[3] == traj[2]  # the refused steps left the outputs as they were
    assert traj[5] != traj[4]
    errors = [m for status, m in log if status >= 3]
    assert any("pose_meas.x = nan: must be finite" in m for m in errors)
    assert any("tau_cmd.Fx = -inf: must be finite" in m for m in errors)


@pytest.mark.fmu
def test_readme_interface_table_is_the_built_interface(fmu_dir: Path) -> None:
    readme = (ROOT / "fmus" / "allocator" / "README.md").read_text()
    assert interface_table(fmu_dir / "ThrustAllocator.fmu") in readme, (
        "fmus/allocator/README.md is out of date: run `python build_fmus.py && python -m fmus.docs`"
    )
