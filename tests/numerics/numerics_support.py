"""Shared helpers of the numerics tests: calm parameter sets and a plain stepping loop.

Not a test module (no ``test_`` prefix); the test modules beside it import it by name, which
pytest's default ``prepend`` import mode allows (this directory is put on ``sys.path``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from fmus.numerics.plant import (
    PlantModel,
    PlantOutputs,
    PlantParams,
    PlantState,
    initial_state,
    outputs,
    step,
)

CALM: dict[str, object] = {
    "wind.speed": 0.0,
    "wind.gusts": False,
    "current.speed": 0.0,
    "current.std": 0.0,
    "waves.drift_mean": 0.0,
    "waves.drift_std": 0.0,
}
"""Every environment load off (the relative-wind air drag of the platform's own motion stays)."""

AT_REST: dict[str, object] = {
    "initial.x": 0.0,
    "initial.y": 0.0,
    "initial.psi": 0.0,
    "initial.u": 0.0,
    "initial.v": 0.0,
    "initial.r": 0.0,
}
"""The platform at the origin, heading 0, at rest."""


def params(*, calm: bool = False, rest: bool = False, **flat: object) -> PlantParams:
    """Default :class:`PlantParams`, optionally calm and/or at rest, with flat-name overrides."""
    values: dict[str, object] = {}
    if calm:
        values.update(CALM)
    if rest:
        values.update(AT_REST)
    values.update(flat)
    return PlantParams().replace(**values)


Command = Callable[[int, float], tuple[Sequence[float], Sequence[float]]]


@dataclass(frozen=True)
class Run:
    """A stepped run: the model, the communication times, every output and every state."""

    model: PlantModel
    times: NDArray[np.float64]
    outs: list[PlantOutputs]
    states: list[PlantState]

    def series(self, name: str) -> NDArray[np.float64]:
        """One output stacked over the communication times, shape (n + 1, ...)."""
        return np.array([getattr(o, name) for o in self.outs])


def simulate(
    p: PlantParams,
    thrust: Sequence[float] | Command,
    angle: Sequence[float] | None = None,
    *,
    duration: float,
    dt: float,
    seed: int | None = None,
    t0: float = 0.0,
    with_outputs: bool = True,
) -> Run:
    """Step the plant from ``t0`` over ``duration`` at communication step ``dt``.

    Times come from an integer counter (t = t0 + k·dt). ``thrust`` is either a constant thrust
    command (with ``angle`` the constant angle command) or a function ``(k, t) -> (thrust,
    angle)`` giving the commands held over step k (from t to t + dt). The generator is seeded
    with ``p.seed`` unless ``seed`` is given.
    """
    model = PlantModel.from_params(p)
    rng = np.random.default_rng(p.seed if seed is None else seed)
    state = initial_state(model, t0, rng)
    n = round(duration / dt)
    times = [t0]
    states = [state]
    outs = [outputs(model, state)] if with_outputs else []
    for k in range(n):
        t = t0 + k * dt
        if callable(thrust):
            cmd_j, cmd_a = thrust(k, t)
        else:
            assert angle is not None
            cmd_j, cmd_a = thrust, angle
        t_next = t0 + (k + 1) * dt
        state = step(
            model,
            state,
            np.asarray(cmd_j, dtype=float),
            np.asarray(cmd_a, dtype=float),
            t_next,
            rng,
        )
        times.append(t_next)
        states.append(state)
        if with_outputs:
            outs.append(outputs(model, state))
    return Run(model=model, times=np.array(times), outs=outs, states=states)


def settling_time(
    times: NDArray[np.float64], values: NDArray[np.float64], target: float, band: float
) -> float:
    """First sampled time after which ``|values − target| <= band`` for good [s]."""
    outside = np.nonzero(np.abs(values - target) > band)[0]
    if outside.size == 0:
        return float(times[0])
    return float(times[outside[-1] + 1])


# A ship-like vessel model for the controllers (OSP dp-ship's scale; docs/controllers.md): a
# larger sway than surge mass (with it ĉ's Munk moment), linear damping, no Morison term.
SHIP = {"m11": 2.6e6, "m22": 4.2e6, "m33": 2.0e9, "d11": 5e4, "d22": 2e5, "d33": 1e8, "drag": 0.0}
