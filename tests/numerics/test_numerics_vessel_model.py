"""The controllers' vessel model (:mod:`fmus.numerics.vessel_model`): the platform's model by
default, and a ship's (m22 ≠ m11, linear damping, no Morison term) when set."""

from __future__ import annotations

import numpy as np
import pytest
from numerics_support import SHIP

from fmus.numerics import backstepping as bs
from fmus.numerics import pid
from fmus.numerics.dp_control import EstimatedModel, ModelOptions
from fmus.numerics.hydrodynamics import coriolis, morison_drag
from fmus.numerics.model_based_mpc import MpcControllerParams
from fmus.numerics.parameters import ParameterError, from_flat

RNG = np.random.default_rng(11)
VELOCITIES = RNG.normal(0.0, [0.8, 0.8, 0.02], size=(50, 3))


def _model(**flat: object) -> EstimatedModel:
    return EstimatedModel.from_options(from_flat(ModelOptions, flat))


def test_the_default_is_the_platform_model() -> None:
    """m22 = 0 means m11, no damping: the plant's own drag and Coriolis load, to the bit."""
    model = _model()
    assert model.m22 == model.m11
    for nu in VELOCITIES:
        want = morison_drag(model.options.drag, model.positions, nu, np.zeros(2))
        np.testing.assert_array_equal(model.hydro(nu), want + coriolis(model.m11, nu))


def test_the_mass_error_scales_every_mass_but_not_the_damping() -> None:
    model = _model(mass_error=-0.4, **SHIP)
    np.testing.assert_allclose(model.mass, [0.6 * 2.6e6, 0.6 * 4.2e6, 0.6 * 2.0e9], rtol=1e-15)
    assert model.vessel.damping == (5e4, 2e5, 1e8)


def test_coriolis_does_no_work_and_the_damping_dissipates() -> None:
    """νᵀĉ(ν) = 0 for any diagonal M̂ (the Munk moment balances the sway/surge terms);
    νᵀ(−Dν) = −(d11 u² + d22 v² + d33 r²)."""
    conservative = _model(**{**SHIP, "d11": 0.0, "d22": 0.0, "d33": 0.0})
    damped = _model(**SHIP)
    for nu in VELOCITIES:
        c = conservative.hydro(nu)
        assert abs(nu @ c) <= 1e-12 * np.linalg.norm(nu) * np.linalg.norm(c)
        want = -(5e4 * nu[0] ** 2 + 2e5 * nu[1] ** 2 + 1e8 * nu[2] ** 2)
        assert nu @ damped.hydro(nu) == pytest.approx(want, rel=1e-9)


def test_the_munk_moment_turns_a_ship_broadside() -> None:
    """Moving ahead and to starboard (u, v > 0) with m22 > m11 gives (m11 − m22)·u·v < 0."""
    model = _model(**{**SHIP, "d33": 0.0})
    nu = np.array([1.0, 0.5, 0.0])
    assert model.hydro(nu)[2] == pytest.approx((2.6e6 - 4.2e6) * 0.5, rel=1e-12)


@pytest.mark.parametrize("flat", [SHIP, {**SHIP, "drag": 9000.0}, {}], ids=["ship", "drag", "0"])
def test_the_jacobian_is_the_derivative_of_the_load(flat: dict[str, float]) -> None:
    model = _model(**flat)
    h = 1e-6
    for nu in VELOCITIES[:10]:
        fd = np.column_stack(
            [(model.hydro(nu + h * e) - model.hydro(nu - h * e)) / (2 * h) for e in np.eye(3)]
        )
        np.testing.assert_allclose(model.hydro_jacobian(nu), fd, rtol=1e-6, atol=1e-3)


def test_the_ekf_predicts_with_the_same_model() -> None:
    model = _model(**SHIP)
    x = np.array([1.0, 2.0, 0.3, 0.4, -0.2, 0.01, 0.0, 0.0, 0.0])
    tau_c = np.array([1e4, -2e4, 3e5])
    dx = model.observer.derivative(x, tau_c)
    np.testing.assert_allclose(dx[3:6], (model.hydro(x[3:6]) + tau_c) / model.mass, rtol=1e-14)


@pytest.mark.parametrize("params", [bs.ControllerParams, pid.PidParams, MpcControllerParams])
@pytest.mark.parametrize("name", ["m22", "d11", "d22", "d33"])
def test_a_negative_mass_or_damping_is_refused_by_name(params: type, name: str) -> None:
    with pytest.raises(ParameterError, match=rf"{name} = -1\.0: must be a finite number >= 0"):
        from_flat(params, {name: -1.0})
