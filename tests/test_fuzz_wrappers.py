"""Fuzz (hypothesis): random inputs to each FMU's wrapper — NaN, ±inf, ±1e30, negative thrust,
ordinary values — give only the documented statuses: a step succeeds with every output finite,
or is refused (fmi2Discard: ``do_step`` returns False) with a logged error naming an input, and
the next step with ordinary inputs succeeds again. Never an exception, never a non-finite
output. In-process on the wrapper classes (no FMI), so thousands of steps take seconds."""

from __future__ import annotations

import math
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pythonfmu.enums import Fmi2Status

from fmus.allocator.thrust_allocator import ThrustAllocator
from fmus.controller.backstepping_controller import BacksteppingController
from fmus.controller.model_based_mpc_controller import ModelBasedMpcController
from fmus.controller.model_based_pid_controller import ModelBasedPidController
from fmus.fmi.slave import SuiteSlave
from fmus.plant.vereniki_plant import VerenikiPlant

H = 0.05
WRAPPERS: dict[str, type[SuiteSlave]] = {
    "plant": VerenikiPlant,
    "controller": BacksteppingController,
    "pid": ModelBasedPidController,
    "mpc": ModelBasedMpcController,
    "allocator": ThrustAllocator,
}
HOSTILE = [math.nan, math.inf, -math.inf, 1e30, -1e30, -5e3, 1e300]


def _slave(kind: str) -> SuiteSlave:
    slave = WRAPPERS[kind](instance_name=kind)
    slave.setup_experiment(0.0)
    slave.enter_initialization_mode()
    slave.exit_initialization_mode()
    return slave


def _inputs(slave: SuiteSlave, causality: str) -> dict[str, Any]:
    return {
        v.name: slave.values[v.name]
        for v in slave.vars.values()
        if v.causality.name == causality and isinstance(slave.values[v.name], float)
    }


def _errors(slave: SuiteSlave) -> list[str]:
    return [m.msg for m in slave.log_queue if m.status == Fmi2Status.error]


@pytest.mark.parametrize("kind", list(WRAPPERS))
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_random_inputs_give_only_documented_statuses(kind: str, data: st.DataObject) -> None:
    slave = _slave(kind)
    ordinary = _inputs(slave, "input")
    names = sorted(ordinary)
    value = st.one_of(
        st.sampled_from(HOSTILE),
        st.floats(min_value=-1e6, max_value=1e6, allow_nan=False),
    )
    for k in range(data.draw(st.integers(1, 6), label="steps")):
        chosen = data.draw(st.lists(st.sampled_from(names), min_size=1, max_size=4, unique=True))
        bad = {name: data.draw(value, label=name) for name in chosen}
        slave.values.update(bad)
        before = len(_errors(slave))
        ok = slave.do_step(k * H, H)
        assert ok in (True, False)
        if ok:
            outputs = _inputs(slave, "output")
            assert all(math.isfinite(v) for v in outputs.values()), (bad, outputs)
        else:
            new = _errors(slave)[before:]
            assert len(new) == 1, new
            assert any(name in new[0] for name in bad), (bad, new)
        slave.values.update(ordinary)  # back to ordinary inputs: the FMU goes on
        assert slave.do_step(k * H, H), _errors(slave)[-1:]


def test_a_publisher_names_its_outputs_once_and_checks_every_vector() -> None:
    slave = _slave("allocator")
    with pytest.raises(KeyError, match=r"no variable\(s\) tau_alloc.Mz"):
        slave.publisher(("tau_alloc", ("Fx", "Fy", "Mz")))
    publish = slave.publisher("tul.p", ("tau_alloc", ("Fx", "Fy", "Nz")))
    publish(0.5, [1, 2.5, -3.0])
    assert [slave.values[n] for n in ("tul.p", "tau_alloc.Fx", "tau_alloc.Nz")] == [0.5, 1.0, -3.0]
    assert isinstance(slave.values["tau_alloc.Fx"], float)  # converted by kind
    with pytest.raises(ValueError, match="2 values for a vector of 3"):
        publish(0.5, [1.0, 2.0])
    with pytest.raises(TypeError, match="takes 2 values, 1 given"):
        publish(0.5)
