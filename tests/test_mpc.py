"""The model-based MPC controller (Table II's last row): its law against hand-computed cases, the
receding horizon, bad parameters and inputs, its wrapper and built FMU, a host without OSQP, and
its constraint set respected in whole co-simulations (saturated, and after a jet failure)."""

from __future__ import annotations

import math
import subprocess
import sys
import zipfile
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from fmpy.validation import validate_fmu
from pythonfmu.enums import Fmi2Status

from fmus.controller.backstepping_controller import BacksteppingController
from fmus.controller.model_based_mpc_controller import ModelBasedMpcController
from fmus.docs import interface_table
from fmus.numerics import model_based_mpc as mbm
from fmus.numerics.allocation import pseudo_inverse
from fmus.numerics.errors import InputError, ParameterError
from fmus.numerics.geometry import control_matrix
from fmus.numerics.kinematics import rotation
from fmus.numerics.parameters import from_flat
from fmus.numerics.platform import D_AG, D_DC, D_DG, THRUST_MAX

from .conftest import ROOT, run_cli, run_fmus
from .numerics.numerics_support import SHIP
from .test_controller_fmu import (
    H,
    bad_runs,
    case_runs,
    check_bad_runs,
    input_sequence,
    law_run,
    wrapper_run,
)
from .test_controller_fmu import _slave as _controller_slave

ZERO3 = np.zeros(3)
B = control_matrix(D_AG, D_DG, D_DC)
POLYGON_TOLERANCE = 1e-3  # relative: the published τ is inside the 16-gon to the solver's eps


@cache
def _model(**flat: object) -> mbm.MpcModel:
    return mbm.MpcModel.from_params(from_flat(mbm.MpcControllerParams, flat))


def _fresh(**flat: object) -> mbm.MpcModel:
    """A model with a solver of its own (the solver is warm-started: stateful)."""
    return mbm.MpcModel.from_params(from_flat(mbm.MpcControllerParams, flat))


def _inputs(eta: Any, nu: Any = ZERO3, tau_c: Any = ZERO3, jet_ok: Any = (True,) * 3) -> Any:
    return mbm.MpcInputs(
        np.array(eta, float), np.array(nu, float), np.array(tau_c, float), ZERO3, ZERO3,
        jet_ok=tuple(jet_ok),
    )  # fmt: skip


def _jet_force_ratio(tau: np.ndarray, available: np.ndarray) -> float:
    """max_i |f_i| / J_max of the MPC's own command through the allocator's pseudo-inverse."""
    f = pseudo_inverse(B, available) @ tau
    return float(np.max(np.hypot(f[0::2], f[1::2]))) / THRUST_MAX


# ------------------------------------------------------------------ the law, by hand


@pytest.mark.parametrize("vessel", [{}, SHIP], ids=["platform", "ship"])
@pytest.mark.parametrize("coriolis", [True, False])
@pytest.mark.parametrize("mass_error", [0.0, -0.4])
def test_feedback_linearisation_gives_the_planned_inertial_acceleration(
    vessel: dict[str, float], coriolis: bool, mass_error: float
) -> None:
    """On the controller's own model, τ = T(ψ)·a − h makes G accelerate at a in {I}:
    d/dt(R(ψ)ν) = R(ψ)(ν̇ + r·J·ν) with M̂ν̇ = τ + h(ν) (drag, damping, ĉ)."""
    model = _model(coriolis=coriolis, mass_error=mass_error, **vessel)
    rng = np.random.default_rng(3)
    for _ in range(20):
        psi = rng.uniform(-math.pi, math.pi)
        nu = rng.normal(0.0, [0.8, 0.8, 0.02])
        a = rng.normal(0.0, [0.05, 0.05, 1e-3])
        est = [1.0, 2.0, psi, *nu, 0.0, 0.0, 0.0]
        _, h = mbm.mpc_state(model, est, [0.0] * 3, [0.0] * 3, [0.0] * 3)
        tau = model.solver.input_matrix(psi) @ a - h
        nu_dot = (tau + model.hydro(nu)) / model.mass
        transport = nu[2] * np.array([-nu[1], nu[0]])  # r·J·ν
        accel_i = rotation(psi) @ (nu_dot[:2] + transport)
        np.testing.assert_allclose(accel_i, a[:2], rtol=1e-9, atol=1e-12)
        assert nu_dot[2] == pytest.approx(a[2], rel=1e-9, abs=1e-15)


def test_the_state_holds_the_actual_acceleration_of_the_measured_load() -> None:
    """α = R(ψ)(τ_c + h)/m̂: the acceleration the measured τ_c gives, the lag's state."""
    model = _model()
    psi, nu, tau_c = 0.4, np.array([0.3, -0.2, 0.01]), np.array([20e3, -5e3, 3e5])
    est = [-3.0, 4.0, psi, *nu, 0.0, 0.0, 0.0]
    s, h = mbm.mpc_state(model, est, tau_c.tolist(), [1.0, 1.0, 0.1], [0.0] * 3)
    np.testing.assert_allclose(s[:, 0], [-4.0, 3.0, psi - 0.1], rtol=1e-12)
    np.testing.assert_allclose(s[:2, 1], rotation(psi) @ nu[:2], rtol=1e-12)
    assert s[2, 1] == pytest.approx(nu[2])
    np.testing.assert_allclose(
        s[:2, 2], rotation(psi) @ ((tau_c[:2] + h[:2]) / model.mass[:2]), rtol=1e-12
    )
    assert s[2, 2] == pytest.approx((tau_c[2] + h[2]) / model.m33, rel=1e-12)


def test_a_small_error_at_rest_gets_the_lqr_command() -> None:
    """1 m, 0.5 m and 1° off at rest, no constraint active: τ = T(ψ)(−K·s), h = 0 (no drag at
    rest), to the solver's tolerance."""
    model = _fresh()
    eta = np.array([1.0, -0.5, math.radians(1.0)])
    _, out = mbm.control_step(model, mbm.controller_init(), _inputs(eta), H)
    s = np.zeros((3, 3))
    s[:, 0] = eta
    a = model.solver.lqr(s)
    want = np.array([*(model.m11 * rotation(eta[2]).T @ a[:2]), model.m33 * a[2]])
    np.testing.assert_allclose(out.tau_cmd, want, rtol=1e-3, atol=1.0)
    assert out.status == 0
    assert _jet_force_ratio(out.tau_cmd, np.ones(3, bool)) < 0.9  # unsaturated indeed


def test_a_large_error_saturates_inside_the_polygons() -> None:
    """From the paper's start (28 m off, heading −20°, moving): the command is on the polygon's
    boundary (the constraint is active) and never outside it; with jet B lost, too."""
    for jet_ok in ((True, True, True), (True, False, True)):
        model = _fresh()
        eta, nu = np.array([-20.0, -20.0, math.radians(-20.0)]), np.array([0.1, -0.1, -0.01])
        _, out = mbm.control_step(model, mbm.controller_init(), _inputs(eta, nu, jet_ok=jet_ok), H)
        ratio = _jet_force_ratio(out.tau_cmd, np.array(jet_ok))
        assert math.cos(math.pi / 16) * (1 - POLYGON_TOLERANCE) <= ratio <= 1 + POLYGON_TOLERANCE
        if not jet_ok[1]:
            f = pseudo_inverse(B, np.array(jet_ok)) @ out.tau_cmd
            assert f[2] == f[3] == 0.0


def test_the_command_is_held_between_solves() -> None:
    """A solve every mpc.period = 0.25 s: at 0.05 s samples the command changes every 5th."""
    model = _fresh()
    state = mbm.controller_init()
    commands = []
    for k in range(20):
        eta = np.array([-10.0 + 0.1 * k, 3.0, 0.05])
        state, out = mbm.control_step(model, state, _inputs(eta), H)
        commands.append(out.tau_cmd.copy())
    changed = [k for k in range(1, 20) if not np.array_equal(commands[k], commands[k - 1])]
    assert changed == [5, 10, 15]


def test_a_failed_solve_falls_back_warns_once_and_counts() -> None:
    """max_iter = 1: every solve fails; the command is finite and inside the polygons, one
    warning names the status, and every failure is counted."""
    model = _fresh(**{"mpc.max_iter": 1})
    state, warnings = mbm.controller_init(), []
    for k in range(11):
        eta = np.array([-20.0 + 0.2 * k, -20.0, -0.3])
        state, out = mbm.control_step(model, state, _inputs(eta), H)
        if out.warning:
            warnings.append(out.warning)
        assert np.all(np.isfinite(out.tau_cmd))
        assert _jet_force_ratio(out.tau_cmd, np.ones(3, bool)) <= 1 + POLYGON_TOLERANCE
    assert out.status == 1
    assert out.failures == 3  # solves at samples 0, 5 and 10
    assert warnings == [
        "MPC solve failed (maximum iterations reached): using the saturated LQR command "
        "until a solve succeeds"
    ]


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("mpc.horizon", 0),
        ("mpc.period", 0.0),
        ("mpc.polygon_sides", 2),
        ("mpc.thrust_max", -1.0),
        ("mpc.lag", math.nan),
        ("mass_error", -1.0),
        ("observer", 2),
    ],
)
def test_bad_parameters_are_refused_naming_them(name: str, value: float) -> None:
    with pytest.raises(ParameterError) as info:
        from_flat(mbm.MpcControllerParams, {name: value})
    assert [p.name for p in info.value.problems] == [name]
    assert f"{name} = {value!r}" in str(info.value)


@pytest.mark.parametrize("field", ["pose_meas", "velocity_meas", "tau_c", "reference_pose"])
def test_non_finite_input_is_refused_and_state_kept(field: str) -> None:
    model = _fresh(observer=1)
    good = _inputs([-20.0, -20.0, -0.3], [0.1, -0.1, -0.01])
    state, _ = mbm.control_step(model, mbm.controller_init(), good, H)
    bad_value = np.array([1.0, math.nan, 0.0])
    bad = mbm.MpcInputs(**{**good.__dict__, field: bad_value})
    with pytest.raises(InputError, match="must be finite"):
        mbm.control_step(model, state, bad, H)
    again, _ = mbm.control_step(model, state, good, H)  # the state given is still usable
    assert again.estimator.observer is not None


def test_inputs_that_overflow_the_law_are_refused() -> None:
    with pytest.raises(InputError, match=r"pose_meas\.y = -1e\+200"):
        mbm.control_step(_fresh(), mbm.controller_init(), _inputs([0.0, -1e200, 0.0]), H)


# ------------------------------------------------------------------ the wrapper in-process

CASES = {"defaults": {}, "observer": {"observer": 1, "mass_error": -0.3}}


def numerics_run(parameters: dict[str, Any], rows: np.ndarray) -> np.ndarray:
    """The reference: the MPC numerics called directly (a solver of its own), one sample a step."""
    return law_run(_fresh(**parameters), mbm.controller_init, mbm.control_step, rows)


@pytest.mark.parametrize("case", sorted(CASES))
def test_wrapper_matches_numerics(case: str) -> None:
    rows = input_sequence()
    got = wrapper_run(CASES[case], rows, ModelBasedMpcController)
    np.testing.assert_allclose(got, numerics_run(CASES[case], rows), rtol=0, atol=1e-9)


def test_wrapper_has_the_controller_interface_and_its_own_additions() -> None:
    def signals(slave: Any) -> dict[str, tuple[Any, ...]]:
        return {
            v.name: (v.causality, v.variability, type(v).__name__, getattr(v, "unit", None))
            for v in slave.vars.values()
            if v.causality.name in ("input", "output")
        }

    mine = signals(ModelBasedMpcController(instance_name="a"))
    theirs = signals(BacksteppingController(instance_name="b"))
    assert {k: v for k, v in mine.items() if k in theirs} == theirs
    extra = sorted(set(mine) - set(theirs))
    assert extra == [
        "jet_ok.A", "jet_ok.B", "jet_ok.C",
        "mpc.failures", "mpc.iterations", "mpc.solve_time", "mpc.status",
    ]  # fmt: skip


def test_wrapper_refuses_bad_parameters() -> None:
    slave = _controller_slave(
        {"mpc.horizon": 0, "mass_error": -1.0, "mpc.period": -1.0}, ModelBasedMpcController
    )
    with pytest.raises(ParameterError):
        slave.exit_initialization_mode()
    messages = [m.msg for m in slave.log_queue if m.status == Fmi2Status.error]
    for text in ("mpc.horizon = 0", "mass_error = -1.0", "mpc.period = -1.0"):
        assert any(text in m for m in messages), (text, messages)


def test_wrapper_publishes_the_solver_record_and_plans_with_the_jets_it_is_given() -> None:
    slave = _controller_slave({}, ModelBasedMpcController)
    slave.values.update({"pose_meas.x": -20.0, "pose_meas.y": -20.0, "jet_ok.B": False})
    slave.exit_initialization_mode()
    assert slave.do_step(0.0, H)
    assert slave.values["mpc.status"] == 0
    assert slave.values["mpc.iterations"] > 0
    assert slave.values["mpc.failures"] == 0
    assert slave.values["mpc.solve_time"] > 0.0
    tau = np.array(slave.read(("tau_cmd.Fx", "tau_cmd.Fy", "tau_cmd.Nz")))
    f = pseudo_inverse(B, np.array([True, False, True])) @ tau
    assert np.max(np.hypot(f[0::2], f[1::2])) <= THRUST_MAX * (1 + POLYGON_TOLERANCE)


# ------------------------------------------------------------------ the built FMU


@pytest.mark.fmu
def test_built_fmu_is_clean_documented_and_lists_its_requirements(fmu_dir: Path) -> None:
    fmu = fmu_dir / "ModelBasedMpcController.fmu"
    assert validate_fmu(str(fmu)) == []
    doc = (ROOT / "fmus" / "controller" / "ModelBasedMpcController.md").read_text()
    assert interface_table(fmu) in doc, "run `python build_fmus.py && python -m fmus.docs`"
    with zipfile.ZipFile(fmu) as z:
        requirements = z.read("resources/requirements.txt").decode().split()
        docs = {n for n in z.namelist() if n.startswith("documentation/")}
    assert requirements == ["numpy", "osqp>=1.0", "scipy"]
    assert docs == {"documentation/ModelBasedMpcController.md"}


@pytest.mark.fmu
def test_built_fmu_matches_numerics_and_refuses_bad_input(fmu_dir: Path, tmp_path: Path) -> None:
    rows = input_sequence()
    fmu = str(fmu_dir / "ModelBasedMpcController.fmu")
    runs = case_runs(fmu, CASES, rows) + bad_runs(fmu, {"mpc.polygon_sides": 1})
    result = run_fmus(runs, tmp_path)
    for case, run in zip(sorted(CASES), result["runs"], strict=False):
        assert run["error"] is None, run["error"]
        np.testing.assert_allclose(
            np.array(run["trajectory"]), numerics_run(CASES[case], rows), rtol=0, atol=1e-9
        )
    check_bad_runs(result, ["mpc.polygon_sides = 1"])


NO_OSQP = r"""
import sys
class Block:
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in ('osqp', 'fmus'):
            raise ModuleNotFoundError(name + ' is not installed here', name=name)
sys.meta_path.insert(0, Block())
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
log = []
callbacks = fmi2CallbackFunctions()
callbacks.logger = fmi2CallbackLoggerTYPE(lambda env, inst, status, cat, msg: log.append(msg))
md = read_model_description(sys.argv[1])
slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(sys.argv[1]),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="controller")
try:
    slave.instantiate(loggingOn=True, callbacks=callbacks)
    print("instantiated")
except Exception as err:
    print("refused:", err)
for message in log:
    print("log:", message.decode().replace("\n", " "))
"""


@pytest.mark.fmu
def test_a_host_without_osqp_gets_one_error_at_instantiation_naming_it(fmu_dir: Path) -> None:
    proc = subprocess.run(
        [sys.executable, "-c", NO_OSQP, str(fmu_dir / "ModelBasedMpcController.fmu")],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0].startswith("refused:")
    logged = [line for line in lines if line.startswith("log:")]
    assert len(logged) == 1
    assert "needs the Python package 'osqp'" in logged[0]
    assert "pip install osqp" in logged[0]


# ------------------------------------------------------------------ whole co-simulations


def _cosimulate(fmu_dir: Path, out: Path, *settings: str) -> pd.DataFrame:
    args = ["-q", "run", "paper-mpc", "--no-plots", "--out", str(out)]
    for setting in settings:
        args += ["--set", setting]
    proc = run_cli(fmu_dir, *args)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return pd.read_csv(out / "signals.csv")


def _force_ratios(signals: pd.DataFrame) -> np.ndarray:
    """Per row, the largest jet force of the MPC's own command over J_max, with the jets the
    plant reports available."""
    tau = signals[[f"controller.tau_cmd.{a}" for a in ("Fx", "Fy", "Nz")]].to_numpy()
    ok = signals[[f"plant.jet_ok.{j}" for j in "ABC"]].to_numpy().astype(bool)
    return np.array([_jet_force_ratio(t, o) for t, o in zip(tau, ok, strict=True)])


@pytest.mark.fmu
@pytest.mark.slow
def test_paper_mpc_saturates_within_its_constraint_set_and_does_the_task(
    fmu_dir: Path, tmp_path: Path
) -> None:
    """The paper's task (107 s from its start, default sea, TUL off). Measured (seed 1): on the
    polygon's boundary for the first ≈ 20 s, enters the circle at 41.2 s for good (one
    crossing), ends 2.2 m off (no integral action: the sea's steady load), ∫ΣJ² = 2.13e4
    kN²·s; every solve succeeded."""
    signals = _cosimulate(fmu_dir, tmp_path / "run")
    ratio = _force_ratios(signals)
    assert ratio.max() <= 1 + POLYGON_TOLERANCE
    assert (ratio >= math.cos(math.pi / 16) * (1 - POLYGON_TOLERANCE)).sum() > 100  # saturated
    assert signals["controller.mpc.failures"].iloc[-1] == 0
    distance = np.hypot(signals["plant.pose.x"], signals["plant.pose.y"])
    inside = (distance <= 5.0).to_numpy()
    assert inside[-1]
    assert np.count_nonzero(inside[1:] != inside[:-1]) == 1


@pytest.mark.fmu
@pytest.mark.slow
def test_after_a_jet_failure_the_mpc_plans_with_the_jets_left(
    fmu_dir: Path, tmp_path: Path
) -> None:
    """Jet B fails at 30 s, during the saturated approach: from the next solve on (one period)
    the MPC's own command fits the two jets left; the task is still done. Measured (seed 1):
    enters at 47.2 s for good."""
    signals = _cosimulate(fmu_dir, tmp_path / "run", "plant.jet_fail_time.B=30.0")
    t = signals["time"].to_numpy()
    failed = ~signals["plant.jet_ok.B"].astype(bool).to_numpy()
    assert failed[t >= 30.0].all()
    ratio = _force_ratios(signals)
    settled = (t < 30.0) | (t >= 30.0 + 0.25 + 1e-9)  # the command held from before is exempt
    assert ratio[settled].max() <= 1 + POLYGON_TOLERANCE
    assert ratio[t >= 30.25].max() >= math.cos(math.pi / 16) * (1 - POLYGON_TOLERANCE)
    distance = np.hypot(signals["plant.pose.x"], signals["plant.pose.y"]).to_numpy()
    assert distance[-1] < 5.0
