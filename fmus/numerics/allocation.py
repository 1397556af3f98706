"""The thrust allocator: pseudo-inverse allocation over the available jets, and the TUL heuristic.

``docs/allocation.md``; paper sections II.B.1 and IV.

1. Allocation (2b), (3): f = B_a⁺·τ_cmd, B_a⁺ = B_aᵀ(B_a·B_aᵀ)⁻¹, where B_a keeps the columns of
   the jets whose ``jet_ok`` is true. With two jets B_a is 3×4 and still of full rank (every
   pair of distinct jet positions spans the planar wrenches), so τ is reached exactly; with one
   jet B_a is 3×2 and f is the least-squares answer (B_aᵀB_a)⁻¹B_aᵀ·τ_cmd; with none, f = 0.
   J_i = √(f_2i−1² + f_2i²), φ_i = atan2(f_2i−1, f_2i), wrapped to (−π, π]. A jet that is lost,
   or whose allocated thrust is below ``min_thrust_for_angle``, keeps its last angle command.
2. TUL (section IV): d = ‖(x, y) − (x_R, y_R)‖, p = 1 for d ≥ d_init, exp((d − d_init)/a) for
   r ≤ d < d_init, exp((r − d_init)/a) for d < r (never above 1); each J_i is limited to
   p·J_max (``saturation`` 0, the paper), or all J_i are scaled by one factor (``saturation`` 1,
   which keeps the direction of τ).
3. ``parasitic_reduction``: J_i,cmd·max(0, cos(φ_i,cmd − φ_i)) with φ_i the jet's actual angle.
4. τ_alloc = B·f of the final commands (thrusts and angle commands).

Pure functions over an explicit, immutable :class:`AllocatorState` (d_init once latched, the
last angle commands, whether the "τ unreachable" warning was given). Nothing is mutated.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from ..interfaces import AllocatorSignals as S
from .errors import InputError, Problem, all_finite
from .geometry import control_matrix, jet_load
from .kinematics import wrap_angle, wrap_angles
from .parameters import JETS, ParamSet, group, param
from .platform import D_AG, D_DC, D_DG, THRUST_MAX

__all__ = [
    "INITIAL_DEPENDENCIES",
    "SATURATION_CLIP",
    "SATURATION_SCALE",
    "TUL_A_CASE_A",
    "TUL_A_CASE_B",
    "TUL_A_CASE_B_PRINTED",
    "AllocatorInputs",
    "AllocatorModel",
    "AllocatorOutputs",
    "AllocatorParams",
    "AllocatorState",
    "TulParams",
    "allocate_forces",
    "check_inputs",
    "initial_state",
    "parasitic_factor",
    "pseudo_inverse",
    "saturate",
    "step",
    "thrusts_and_angles",
    "tul_factor",
    "unreachable_patterns",
]

TUL_A_CASE_A = 143.72
"""[m] the paper's case A ``tul.a``: p = 0.850 inside the circle from the paper's start."""
TUL_A_CASE_B = 25.41
"""[m] case B ``tul.a`` giving the paper's p = 0.40 (the value Table I's energy fits)."""
TUL_A_CASE_B_PRINTED = 45.58
"""[m] case B ``tul.a`` as printed in the paper: it gives p = 0.60, not the printed 0.4."""

SATURATION_CLIP = 0
"""``saturation``: clip each jet to p·J_max on its own (the paper)."""
SATURATION_SCALE = 1
"""``saturation``: scale every jet by one factor, keeping the direction of τ when it binds."""

_FULL_RANK = 3


# ---------------------------------------------------------------- parameters


def _distance(default: float, doc: str) -> Any:
    """A column distance of the nominal platform; it may be 0 here: what the allocator needs,
    B_a of full rank, is checked in :meth:`AllocatorParams._cross_checks`."""
    return param(default, unit="m", ge=0.0, doc=doc)


@dataclass(frozen=True)
class TulParams(ParamSet):
    """The Thrust Upper Limit heuristic (paper section IV); defaults are the paper's case A."""

    enabled: bool = param(False, doc="apply the Thrust Upper Limit heuristic (off: p = 1)")
    a: float = param(
        TUL_A_CASE_A,
        unit="m",
        gt=0.0,
        doc=(
            "TUL decay length a: 143.72 = paper case A (p 0.85), 25.41 = case B (p 0.40), "
            "45.58 = case B as printed (p 0.60)"
        ),
    )
    radius: float = param(5.0, unit="m", gt=0.0, doc="radius r of the target circle")
    d_init: float = param(
        0.0,
        unit="m",
        ge=0.0,
        doc="initial distance d_init to the target (0 = latch at the first step)",
    )


_ANGLE_KNOWNS = (  # below min_thrust_for_angle a jet keeps its angle
    "tau_cmd.*", "jet_ok.*", "jet_angle.*", "d_AG", "d_DG", "d_DC", "min_thrust_for_angle",
)  # fmt: skip
_THRUST_KNOWNS = (
    *_ANGLE_KNOWNS, "pose_meas.*", "reference.*", "tul.*", "thrust_max", "saturation",
    "parasitic_reduction",
)  # fmt: skip
INITIAL_DEPENDENCIES = {
    "jet_thrust_cmd": _THRUST_KNOWNS,
    "jet_angle_cmd": _ANGLE_KNOWNS,
    "tau_alloc": _THRUST_KNOWNS,
    "tul.p": ("pose_meas.*", "reference.*", "tul.*"),
    "tul.limit": ("pose_meas.*", "reference.*", "tul.*", "thrust_max"),
    "tul.distance": ("pose_meas.*", "reference.*"),
}
"""What the allocation at initialization (:func:`step` without latching) computes each output
from: d_init is the current distance unless ``tul.d_init`` gives it, so p is 1 at the start of
a run unless ``tul.d_init`` is set."""


@dataclass(frozen=True)
class AllocatorParams(ParamSet):
    """Every number of the allocator (``docs/allocation.md``); defaults are the paper's."""

    _root: ClassVar[bool] = True

    tul: TulParams = group(TulParams, "Thrust Upper Limit heuristic")
    d_AG: float = _distance(D_AG, "distance from G to column A")
    d_DG: float = _distance(D_DG, "distance from G to D, the BC midpoint")
    d_DC: float = _distance(D_DC, "distance from D to columns B and C")
    thrust_max: float = param(THRUST_MAX, unit="N", gt=0.0, doc="jet thrust limit J_max")
    min_thrust_for_angle: float = param(
        50.0, unit="N", ge=0.0, doc="below this allocated thrust a jet keeps its last angle command"
    )
    saturation: int = param(
        SATURATION_CLIP,
        ge=0,
        le=1,
        doc=(
            "0 = clip each jet to p*J_max (paper); "
            "1 = scale all jets by one factor (keeps tau's direction)"
        ),
    )
    parasitic_reduction: bool = param(
        False, doc="scale each thrust command by max(0, cos(angle command - actual jet angle))"
    )

    def _cross_checks(self) -> list[Problem]:
        patterns = unreachable_patterns(control_matrix(self.d_AG, self.d_DG, self.d_DC))
        if not patterns:
            return []
        jets = "; ".join("+".join(p) for p in patterns)
        return [
            Problem(
                "d_AG, d_DG, d_DC",
                (self.d_AG, self.d_DG, self.d_DC),
                f"must give B_a of full rank 3 for all jets and every pair of jets (rank-deficient"
                f" for jets {jets}: two jets (nearly) coincide)",
            )
        ]


# ---------------------------------------------------------------- pure functions


def _columns(available: NDArray[np.bool_]) -> NDArray[np.intp]:
    """Indices of the columns of B (and entries of f) belonging to the available jets."""
    return np.flatnonzero(np.repeat(np.asarray(available, dtype=bool), 2))


def _pattern(mask: int) -> NDArray[np.bool_]:
    """The availability (3,) booleans of bit mask Σ 2^i over the available jets i."""
    return np.array([bool(mask >> i & 1) for i in range(len(JETS))])


def unreachable_patterns(B: NDArray[np.float64]) -> list[tuple[str, ...]]:
    """The sets of two or three jets whose B_a is rank-deficient (numerically), as jet names."""
    found = []
    for mask in range(2 ** len(JETS)):
        available = _pattern(mask)
        if available.sum() >= 2 and np.linalg.matrix_rank(B[:, _columns(available)]) < _FULL_RANK:
            found.append(tuple(j for j, ok in zip(JETS, available, strict=True) if ok))
    return found


def pseudo_inverse(B: NDArray[np.float64], available: NDArray[np.bool_]) -> NDArray[np.float64]:
    """B_a⁺ laid out in the full f, shape (6, 3): the rows of lost jets are zero.

    Two or three jets: B_aᵀ(B_a·B_aᵀ)⁻¹ (the minimum-norm exact solution, B_a of full row rank).
    One jet: (B_aᵀB_a)⁻¹B_aᵀ (least squares, B_a of full column rank). None: zero.
    ``B`` (3, 6) of eq. (2b); ``available`` (3,) booleans.
    """
    cols = _columns(available)
    P = np.zeros((B.shape[1], B.shape[0]))
    Ba = B[:, cols]
    if cols.size >= B.shape[0]:
        P[cols] = Ba.T @ np.linalg.inv(Ba @ Ba.T)
    elif cols.size > 0:
        P[cols] = np.linalg.inv(Ba.T @ Ba) @ Ba.T
    return P


def _forces_scalar(rows: list[list[float]], tau: list[float]) -> tuple[list[float], int]:
    """(g, e) with f = B_a⁺·τ = g·2ᵉ, on Python floats (``rows`` = B_a⁺ as rows): τ is scaled
    by a power of two (exact) to max|τ| < 1, so any finite τ, up to the float limit, gives a
    finite g and no NaN."""
    e = math.frexp(max(map(abs, tau)))[1]
    s0, s1, s2 = (math.ldexp(t, -e) for t in tau)
    return [r0 * s0 + r1 * s1 + r2 * s2 for r0, r1, r2 in rows], e


def _jet_scalar(fx: float, fy: float) -> tuple[float, float]:
    """Eq. (3) for one jet: J = √(f_x² + f_y²) and φ = atan2(f_x, f_y) in (−π, π]."""
    return math.hypot(fx, fy), wrap_angle(math.atan2(fx, fy))


def _ldexp(x: NDArray[np.float64], e: int) -> NDArray[np.float64]:
    """x·2ᵉ, exact; +inf (silently) beyond the float range."""
    with np.errstate(over="ignore"):
        return np.ldexp(x, e)


def allocate_forces(P: NDArray[np.float64], tau: NDArray[np.float64]) -> NDArray[np.float64]:
    """f = B_a⁺·τ [N], shape (6,), for ``P`` from :func:`pseudo_inverse` and τ (3,) [N, N, N·m]."""
    g, e = _forces_scalar(P.tolist(), np.asarray(tau, dtype=float).tolist())
    return _ldexp(np.array(g), e)


def thrusts_and_angles(
    f: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Eq. (3): J_i = √(f_2i−1² + f_2i²) [N] and φ_i = atan2(f_2i−1, f_2i) in (−π, π] [rad].

    ``f`` (6,) = [J_A sφ_A, J_A cφ_A, J_B sφ_B, …]; shapes (3,) out.
    """
    values = np.asarray(f, dtype=float).tolist()
    jets = [_jet_scalar(values[2 * i], values[2 * i + 1]) for i in range(len(values) // 2)]
    return np.array([j for j, _ in jets]), np.array([phi for _, phi in jets])


def tul_factor(d: float, d_init: float, radius: float, a: float) -> float:
    """p of section IV: 1 for d ≥ d_init, exp((max(d, r) − d_init)/a) below, never above 1.

    ``d``, ``d_init``, ``radius`` r and ``a`` in m. Continuous in d, with |dp/dd| ≤ 1/a.
    When d_init ≤ r (a start inside the circle) p is 1 everywhere.
    """
    return math.exp(min(0.0, max(d, radius) - d_init) / a)


def _ldexp_scalar(x: float, e: int) -> float:
    """x·2ᵉ, exact; ±inf (silently) beyond the float range, as :func:`_ldexp`."""
    try:
        return math.ldexp(x, e)
    except OverflowError:
        return math.copysign(math.inf, x)


def _saturate(thrust: list[float], limit: float, mode: int, exponent: int) -> list[float]:
    true = [_ldexp_scalar(j, exponent) for j in thrust]
    if mode == SATURATION_SCALE and max(true) > limit:
        top = max(thrust)
        return [min(j * (limit / top), limit) for j in thrust]  # free of 2^exponent
    return [min(j, limit) for j in true]


def saturate(
    thrust: NDArray[np.float64], limit: float, mode: int, exponent: int = 0
) -> NDArray[np.float64]:
    """Thrusts J = thrust·2^exponent [N] (≥ 0) limited to ``limit`` [N], finite.

    Mode 0 (:data:`SATURATION_CLIP`, the paper) clips each jet; mode 1
    (:data:`SATURATION_SCALE`) scales all by one factor, which keeps their ratios, hence the
    direction of τ = B·f. ``exponent`` lets a caller pass thrusts too large for a float.
    """
    return np.array(_saturate(np.asarray(thrust, dtype=float).tolist(), limit, mode, exponent))


def _parasitic(angle_cmd: list[float], angle: list[float]) -> list[float]:
    return [max(0.0, math.cos(c - a)) for c, a in zip(angle_cmd, angle, strict=True)]


def parasitic_factor(
    angle_cmd: NDArray[np.float64], angle: NDArray[np.float64]
) -> NDArray[np.float64]:
    """max(0, cos(φ_cmd − φ)) per jet: how much of a command pushes the way the jet points."""
    return np.array(_parasitic(np.asarray(angle_cmd).tolist(), np.asarray(angle).tolist()))


# ---------------------------------------------------------------- model, state, step


@dataclass(frozen=True)
class AllocatorModel:
    """Constants derived once from :class:`AllocatorParams`: B and B_a⁺ of every pattern."""

    params: AllocatorParams
    B: NDArray[np.float64]
    inverses: tuple[NDArray[np.float64], ...]  # indexed by Σ 2^i over the available jets i
    inverse_rows: tuple[list[list[float]], ...]  # the same, as Python floats (for step)
    B_rows: list[list[float]]

    @classmethod
    def from_params(cls, params: AllocatorParams) -> AllocatorModel:
        """Derive B of (2b) and the 8 pseudo-inverses; ``params`` was validated."""
        B = control_matrix(params.d_AG, params.d_DG, params.d_DC)
        inverses = tuple(pseudo_inverse(B, _pattern(mask)) for mask in range(2 ** len(JETS)))
        return cls(
            params=params,
            B=B,
            inverses=inverses,
            inverse_rows=tuple(P.tolist() for P in inverses),
            B_rows=B.tolist(),
        )

    def inverse(self, available: NDArray[np.bool_]) -> NDArray[np.float64]:
        """B_a⁺ (6, 3) for the given availability (3,) booleans."""
        return self.inverses[sum(1 << i for i, ok in enumerate(available) if ok)]


@dataclass(frozen=True)
class AllocatorInputs:
    """One step's inputs; arrays in (Fx, Fy, Nz), (x, y) or (A, B, C) order."""

    tau_cmd: NDArray[np.float64]  # [N, N, N·m], {B}
    pose: NDArray[np.float64]  # measured (x, y) [m], {I}
    reference: NDArray[np.float64]  # target centre (x_R, y_R) [m], {I}
    jet_ok: NDArray[np.bool_]
    jet_angle: NDArray[np.float64]  # actual jet angles [rad]

    @classmethod
    def of(
        cls,
        tau_cmd: object,
        pose: object = (0.0, 0.0),
        reference: object = (0.0, 0.0),
        jet_ok: object = (True, True, True),
        jet_angle: object = (0.0, 0.0, 0.0),
    ) -> AllocatorInputs:
        """Inputs from sequences, copied (the caller's arrays are never aliased)."""
        return cls(
            tau_cmd=np.array(tau_cmd, dtype=float),
            pose=np.array(pose, dtype=float),
            reference=np.array(reference, dtype=float),
            jet_ok=np.array(jet_ok, dtype=bool),
            jet_angle=np.array(jet_angle, dtype=float),
        )


@dataclass(frozen=True)
class AllocatorState:
    """What the allocator remembers between steps; never changed in place."""

    d_init: float | None  # [m] latched (or given) initial distance; None until the first step
    angle_cmd: NDArray[np.float64]  # last angle commands [rad], (3,)
    warned: bool  # the "τ unreachable" warning was given for the current loss


@dataclass(frozen=True)
class AllocatorOutputs:
    """What the allocator FMU publishes (``docs/interfaces.md``), plus a warning to log once."""

    thrust_cmd: NDArray[np.float64]  # [N], (3,)
    angle_cmd: NDArray[np.float64]  # [rad] in (−π, π], (3,)
    p: float
    limit: float  # p·J_max [N]
    distance: float  # d [m]
    tau_alloc: NDArray[np.float64]  # B·f of the commands [N, N, N·m]
    warning: str | None = None


_INPUTS = (S.tau_cmd, S.pose_meas, S.reference, S.jet_angle)
"""The Real inputs, in the order :func:`check_inputs` reads them (their names for messages)."""


def check_inputs(inputs: AllocatorInputs) -> None:
    """Raise :class:`InputError` naming every non-finite input (``tau_cmd.Fx``, ``pose_meas.x``)."""
    values = (inputs.tau_cmd, inputs.pose, inputs.reference, inputs.jet_angle)
    if all_finite(values):  # the common case, fast
        return
    problems = [
        Problem(name, float(v), "must be finite")
        for signals, vec in zip(_INPUTS, values, strict=True)
        for name, v in zip(signals.names, vec, strict=True)
        if not math.isfinite(v)
    ]
    if problems:
        raise InputError(problems)


def initial_state(model: AllocatorModel, jet_angle: NDArray[np.float64]) -> AllocatorState:
    """The state before the first allocation: idle jets hold their actual angle ``jet_angle``.

    d_init is ``tul.d_init`` when it is > 0, else unknown until the first latching step.
    """
    given = model.params.tul.d_init
    return AllocatorState(
        d_init=given if given > 0.0 else None,
        angle_cmd=wrap_angles(np.array(jet_angle, dtype=float)),
        warned=False,
    )


def step(
    model: AllocatorModel, state: AllocatorState, inputs: AllocatorInputs, *, latch: bool = True
) -> tuple[AllocatorState, AllocatorOutputs]:
    """Allocate τ_cmd to the jets for the current inputs.

    ``latch`` false (at initialization) computes with d_init = the current d when it is not yet
    known, without storing it; the first latching step stores it.

    Raises
    ------
    InputError
        If an input is not finite, or the distance to the target overflows (``state`` and
        ``inputs`` are untouched: nothing is mutated).
    """
    check_inputs(inputs)
    p = model.params
    ok = [bool(good) for good in inputs.jet_ok.tolist()]
    # On Python floats (it runs at every sample): the arithmetic of allocate_forces,
    # thrusts_and_angles, saturate and parasitic_factor, element by element.
    rows = model.inverse_rows[sum(1 << i for i, good in enumerate(ok) if good)]
    g, e = _forces_scalar(rows, inputs.tau_cmd.tolist())  # f = g·2ᵉ
    last = state.angle_cmd.tolist()
    thrust, angle_cmd = [], []  # thrusts in units of 2^-e N
    for i, good in enumerate(ok):
        j, phi = _jet_scalar(g[2 * i], g[2 * i + 1])
        keep = not good or _ldexp_scalar(j, e) < p.min_thrust_for_angle
        angle_cmd.append(wrap_angle(last[i]) if keep else phi)
        thrust.append(j if good else 0.0)

    (x, y), (x_R, y_R) = inputs.pose.tolist(), inputs.reference.tolist()
    d = math.hypot(x - x_R, y - y_R)
    if not math.isfinite(d):
        raise InputError([Problem("pose_meas - reference", d, "the distance must be finite")])
    d_init = d if state.d_init is None else state.d_init
    factor = tul_factor(d, d_init, p.tul.radius, p.tul.a) if p.tul.enabled else 1.0
    limit = factor * p.thrust_max
    thrust = _saturate(thrust, limit, p.saturation, e)
    if p.parasitic_reduction:
        factors = _parasitic(angle_cmd, inputs.jet_angle.tolist())
        thrust = [j * c for j, c in zip(thrust, factors, strict=True)]

    n_ok = sum(ok)
    short = n_ok < 2
    warning = None
    if short and not state.warned:
        left = ", ".join(j for j, good in zip(JETS, ok, strict=True) if good) or "none"
        warning = (
            f"only {n_ok} jet(s) available (jets left: {left}): tau_cmd is no longer"
            " reachable; allocating the least-squares best"
        )
    angles = np.array(angle_cmd)
    new_state = AllocatorState(
        d_init=d_init if latch else state.d_init, angle_cmd=angles, warned=short
    )
    out = AllocatorOutputs(
        thrust_cmd=np.array(thrust),
        angle_cmd=angles,
        p=factor,
        limit=limit,
        distance=d,
        tau_alloc=np.array(jet_load(model.B_rows, thrust, angle_cmd)),
        warning=warning,
    )
    return new_state, out
