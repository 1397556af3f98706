"""Bad input: every bad parameter is a ParameterError naming it, its value and the allowed
range (all problems at once); a non-finite command is an InputError that leaves the state as
it was.
"""

from __future__ import annotations

import math
import pickle
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from fmus.numerics.errors import InputError, ParameterError, Problem, all_finite
from fmus.numerics.parameters import from_flat
from fmus.numerics.plant import PlantModel, PlantParams, initial_state, step

NAN, INF = math.nan, math.inf


def _via_replace(values: dict[str, Any]) -> object:
    return PlantParams().replace(**values)


def _via_from_flat(values: dict[str, Any]) -> object:
    return from_flat(PlantParams, values)


BUILDERS = [pytest.param(_via_replace, id="replace"), pytest.param(_via_from_flat, id="from_flat")]

# (flat name, bad value, words the allowed range must contain)
BAD_VALUES = [
    # non-finite
    ("mass", NAN, "finite number > 0"),
    ("mass", INF, "finite number > 0"),
    ("inertia_zz", -INF, "finite number > 0"),
    ("drag", NAN, "finite number >= 0"),
    ("initial.x", NAN, "finite number"),
    ("initial.psi", INF, "finite number"),
    ("jet_angle0.B", -INF, "finite number"),
    ("jet_fail_time.C", NAN, "finite number"),
    ("gnss_dropout.start", INF, "finite number"),
    # non-finite directions
    ("wind.direction", NAN, "finite number"),
    ("current.direction", INF, "finite number"),
    ("waves.direction", -INF, "finite number"),
    # mass ≤ 0
    ("mass", 0.0, "> 0"),
    ("mass", -425_000.0, "> 0"),
    ("inertia_zz", 0.0, "> 0"),
    ("added_mass", -1.0, ">= 0"),
    # time constants ≤ 0
    ("tau_thrust", 0.0, "> 0"),
    ("tau_thrust", -1.0, "> 0"),
    ("tau_angle", 0.0, "> 0"),
    ("tau_angle", -1.25, "> 0"),
    ("current.time_constant", 0.0, "> 0"),
    ("waves.drift_time_constant", -100.0, "> 0"),
    # thrust_max ≤ 0
    ("thrust_max", 0.0, "> 0"),
    ("thrust_max", -20_000.0, "> 0"),
    # negative noise
    ("noise.position", -1.0, ">= 0"),
    ("noise.heading", -0.01, ">= 0"),
    ("noise.velocity", -1e-9, ">= 0"),
    ("noise.yaw_rate", -1.0, ">= 0"),
    ("current.std", -0.05, ">= 0"),
    ("waves.drift_std", -1.0, ">= 0"),
    # other ranges
    ("jet_thrust0.A", -1.0, ">= 0"),
    ("sensor_period", 0.0, "> 0"),
    ("max_step", -0.05, "> 0"),
    ("wind.speed", -7.0, ">= 0"),
    ("angle_rate_max", 0.0, "> 0"),
    ("seed", -1, ">= 0"),
    ("seed", 2.5, "an integer"),
    ("wind.components", 0, ">= 1"),
    ("coriolis", 1, "true or false"),
    ("wind.gusts", "yes", "true or false"),
    ("mass", "425000", "finite number"),
]


@pytest.mark.parametrize("build", BUILDERS)
@pytest.mark.parametrize(("name", "value", "allowed"), BAD_VALUES)
def test_bad_value_is_a_parameter_error_naming_it(
    build: Callable[[dict[str, Any]], object], name: str, value: object, allowed: str
) -> None:
    with pytest.raises(ParameterError) as info:
        build({name: value})
    err = info.value
    assert isinstance(err, ValueError)
    assert [p.name for p in err.problems] == [name]
    msg = str(err)
    assert name in msg
    assert repr(value) in msg  # nan, inf, -1.0, 'yes' …
    assert allowed in msg


@pytest.mark.parametrize("build", BUILDERS)
def test_unknown_parameter_name(build: Callable[[dict[str, Any]], object]) -> None:
    with pytest.raises(ParameterError, match=r"wind\.sped = 3\.0: unknown parameter"):
        build({"wind.sped": 3.0})
    with pytest.raises(ParameterError, match=r"jet_thrust0\.D"):
        build({"jet_thrust0.D": 1.0})


@pytest.mark.parametrize("build", BUILDERS)
def test_several_bad_values_are_all_listed(build: Callable[[dict[str, Any]], object]) -> None:
    bad = {
        "mass": -1.0,
        "tau_thrust": 0.0,
        "noise.position": -1.0,
        "wind.direction": NAN,
        "thrust_max": INF,
        "jet_fail_time.B": NAN,
    }
    with pytest.raises(ParameterError) as info:
        build(bad)
    assert sorted(p.name for p in info.value.problems) == sorted(bad)
    msg = str(info.value)
    assert msg.startswith("6 invalid parameter(s)")
    for name, value in bad.items():
        assert f"{name} = {value!r}: must be" in msg


@pytest.mark.parametrize(
    ("values", "name", "allowed"),
    [
        ({"jet_thrust0.B": 25_000.0}, "jet_thrust0.B", "<= thrust_max = 20000"),
        ({"wind.f_min": 0.5, "wind.f_max": 0.1}, "wind.f_max", "> wind.f_min = 0.5"),
        ({"max_step": 2.0}, "max_step", "<= min(tau_thrust, tau_angle) = 1"),
    ],
)
def test_cross_parameter_rules(values: dict[str, Any], name: str, allowed: str) -> None:
    with pytest.raises(ParameterError) as info:
        PlantParams().replace(**values)
    assert [p.name for p in info.value.problems] == [name]
    assert allowed in str(info.value)


def test_unknown_name_and_bad_value_are_listed_together() -> None:
    # from_flat's docstring: "For unknown names and for every value out of range (all listed
    # together)"; ParameterError: "lists every problem at once".
    with pytest.raises(ParameterError) as info:
        from_flat(PlantParams, {"wind.sped": 3.0, "mass": -1.0})
    assert sorted(p.name for p in info.value.problems) == ["mass", "wind.sped"]


@pytest.mark.parametrize(
    ("name", "value"),
    [("seed", NAN), ("seed", INF), ("wind.components", NAN), ("wind.components", -INF)],
)
def test_non_finite_integer_parameter_is_a_parameter_error(name: str, value: float) -> None:
    with pytest.raises(ParameterError, match=name.replace(".", r"\.")):
        PlantParams().replace(**{name: value})


@pytest.mark.parametrize("name", ["wind.components", "seed"])
def test_integral_float_for_integer_parameter_is_rejected_or_usable(name: str) -> None:
    value = {"wind.components": 64.0, "seed": 3.0}[name]
    try:
        p = PlantParams().replace(**{name: value})
    except ParameterError:
        return  # rejecting it is fine too
    model = PlantModel.from_params(p)
    initial_state(model, 0.0, np.random.default_rng(p.seed))


# ---------------------------------------------------------------- bad commands


@pytest.mark.parametrize(
    ("thrust", "angle", "names"),
    [
        ([0.0, NAN, 0.0], [0.0, 0.0, 0.0], ["jet_thrust_cmd.B"]),
        ([INF, 0.0, 0.0], [0.0, 0.0, 0.0], ["jet_thrust_cmd.A"]),
        ([0.0, 0.0, 0.0], [0.0, 0.0, -INF], ["jet_angle_cmd.C"]),
        (
            [0.0, 0.0, -INF],
            [NAN, 0.0, INF],
            ["jet_thrust_cmd.C", "jet_angle_cmd.A", "jet_angle_cmd.C"],
        ),
    ],
)
def test_non_finite_command_is_an_input_error_and_the_state_is_kept(
    thrust: list[float], angle: list[float], names: list[str]
) -> None:
    model = PlantModel.from_params(PlantParams())
    rng = np.random.default_rng(1)
    state = initial_state(model, 0.0, rng)
    state = step(model, state, np.full(3, 5_000.0), np.zeros(3), 0.3, rng)
    x, noise, t = state.x.copy(), state.noise.copy(), state.t
    rng_state = rng.bit_generator.state
    with pytest.raises(InputError) as info:
        step(model, state, np.array(thrust), np.array(angle), 0.5, rng)
    err = info.value
    assert isinstance(err, ValueError)
    assert [p.name for p in err.problems] == names
    for name in names:
        assert name in str(err)
    assert "must be finite" in str(err)
    # Untouched: the state, and the generator (no draw was taken).
    np.testing.assert_array_equal(state.x, x)
    np.testing.assert_array_equal(state.noise, noise)
    assert state.t == t
    assert rng.bit_generator.state == rng_state
    # And the run goes on from it as if nothing happened.
    again = step(model, state, np.full(3, 5_000.0), np.zeros(3), 0.5, rng)
    assert again.t == 0.5


def test_step_backwards_in_time_is_a_value_error() -> None:
    model = PlantModel.from_params(PlantParams())
    rng = np.random.default_rng(1)
    state = step(model, initial_state(model, 0.0, rng), np.zeros(3), np.zeros(3), 1.0, rng)
    with pytest.raises(ValueError, match="before the state's time"):
        step(model, state, np.zeros(3), np.zeros(3), 0.5, rng)


def test_errors_survive_pickling() -> None:
    """Sweeps raise these in worker processes: the parent must get the same problems back."""
    for err in (
        ParameterError([Problem("mass", -1.0, "must be > 0")]),
        InputError([Problem("jet_thrust_cmd.A", float("inf"), "must be finite")]),
    ):
        back = pickle.loads(pickle.dumps(err))
        assert type(back) is type(err)
        assert back.problems == err.problems
        assert str(back) == str(err)


@settings(max_examples=300, deadline=None)
@given(
    vectors=st.lists(
        st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=0, max_size=4),
        max_size=5,
    )
)
@example(vectors=[[1e308, 1e308, -1e308]])  # finite values whose sum overflows: still finite
@example(vectors=[[math.inf, -math.inf]])  # a sum of nan from infinities: not finite
def test_all_finite_is_exact_whatever_the_sums(vectors: list[list[float]]) -> None:
    expected = all(math.isfinite(v) for vec in vectors for v in vec)
    assert all_finite(vectors) is expected
    assert all_finite([np.array(vec, dtype=float) for vec in vectors]) is expected
