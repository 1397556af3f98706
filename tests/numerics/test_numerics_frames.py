"""The controllers' frame options (``force_frame``, ``velocity_frame``): another vendor's
allocator or observer may give and take loads and rates in the earth frame {I}. A law fed the
earth-frame form of the same motion must command the earth-frame form of the same load: the
laws are equivariant under the change of frame, step after step, for all three controllers."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from fmus.numerics import backstepping as bs
from fmus.numerics import model_based_mpc as mbm
from fmus.numerics import pid
from fmus.numerics.dp_control import BODY, EARTH, ControllerInputs
from fmus.numerics.parameters import ParameterError, from_flat

LAWS: dict[str, tuple[type, Callable[..., Any], Callable[[], Any], Callable[..., Any]]] = {
    "backstepping": (bs.ControllerParams, bs.ControllerModel.from_params, bs.controller_init,
                     bs.control_step),
    "pid": (pid.PidParams, pid.PidModel.from_params, pid.controller_init, pid.control_step),
    "mpc": (mbm.MpcControllerParams, mbm.MpcModel.from_params, mbm.controller_init,
            mbm.control_step),
}  # fmt: skip


def _rot(vector: np.ndarray, psi: float) -> np.ndarray:
    """R(ψ) on (x, y), the third component kept: {B} → {I}."""
    c, s = math.cos(psi), math.sin(psi)
    return np.array([c * vector[0] - s * vector[1], s * vector[0] + c * vector[1], vector[2]])


def _inputs(law: str, **vectors: np.ndarray) -> ControllerInputs:
    cls = mbm.MpcInputs if law == "mpc" else ControllerInputs
    extra = {"jet_ok": (True, True, True)} if law == "mpc" else {}
    return cls(**vectors, **extra)  # type: ignore[arg-type]


@pytest.mark.parametrize("law", list(LAWS))
def test_earth_frame_signals_give_the_earth_frame_command(law: str) -> None:
    params_cls, model_of, init, step = LAWS[law]
    body = model_of(from_flat(params_cls, {}))
    earth = model_of(from_flat(params_cls, {"force_frame": EARTH, "velocity_frame": EARTH}))
    s_body, s_earth = init(), init()
    rng = np.random.default_rng(7)
    for k in range(40):  # a drifting, turning platform: headings up to about ±2 rad
        psi, psi_ref = 2.0 * math.sin(0.1 * k), 0.5 * math.cos(0.07 * k)
        pose = np.array([8.0 * math.cos(0.05 * k), -5.0 + 0.1 * k, psi])
        nu = rng.normal(0.0, [0.3, 0.3, 0.01])
        tau_c = rng.normal(0.0, [2e4, 2e4, 3e5])
        ref_pose, ref_nu = np.array([1.0, 2.0, psi_ref]), np.array([0.05, -0.02, 0.001])
        given = {"pose_meas": pose, "reference_pose": ref_pose, "gnss_ok": True}
        in_body = _inputs(law, velocity_meas=nu, tau_c=tau_c, reference_velocity=ref_nu, **given)
        in_earth = _inputs(
            law,
            velocity_meas=_rot(nu, psi),
            tau_c=_rot(tau_c, psi),
            reference_velocity=_rot(ref_nu, psi_ref),
            **given,
        )
        s_body, out_body = step(body, s_body, in_body, 0.05)
        s_earth, out_earth = step(earth, s_earth, in_earth, 0.05)
        np.testing.assert_allclose(
            out_earth.tau_cmd, _rot(out_body.tau_cmd, psi), rtol=1e-9, atol=1e-6, err_msg=f"{k}"
        )
        np.testing.assert_allclose(out_earth.estimate, out_body.estimate, rtol=1e-9, atol=1e-9)
        assert out_earth.lyapunov == pytest.approx(out_body.lyapunov, rel=1e-9, abs=1e-9)


@pytest.mark.parametrize("law", list(LAWS))
def test_the_frames_default_to_the_body_and_refuse_other_values(law: str) -> None:
    params_cls = LAWS[law][0]
    options = from_flat(params_cls, {})
    model_options = getattr(options, "model", options)
    assert (model_options.force_frame, model_options.velocity_frame) == (BODY, BODY)
    with pytest.raises(ParameterError, match=r"force_frame = 2: must be an integer >= 0 and <= 1"):
        from_flat(params_cls, {"force_frame": 2})
