"""The inputs and outputs of every FMU of the suite, declared once.

A :class:`Signals` group is a set of FMI variables named ``<prefix>.<axis>`` (``pose_meas.x``,
``.y``, ``.psi``), each axis with its unit and, for OSP's typed variable groups, its x/y/z axis;
a group without axes is the single variable ``<prefix>`` (``lyapunov``). An :class:`Interface`
is an FMU's groups in declaration order, with the OSP variable groups they form. Everything else
derives from these declarations:

- the wrappers' FMI variables, their readers and publishers (:mod:`fmus.fmi.slave`);
- the names the numerics give in their error messages (``pose_meas.y = nan: must be finite``);
- the build's interface contract and the ``<modelName>_OspModelDescription.xml`` groups
  (:mod:`fmus.catalogue`).

Plain Python data, no dependency: carried inside every FMU (the numerics import it for names).
The names are the contract a third-party tool wires the suite by: add, never rename.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, replace
from functools import cached_property

__all__ = [
    "ALLOCATOR",
    "CONTROLLER",
    "CONTROLLER_INPUTS",
    "INITIAL_ESTIMATE",
    "JETS",
    "LOAD",
    "MPC",
    "PLANT",
    "POSE",
    "VELOCITY",
    "AllocatorSignals",
    "Axis",
    "ControllerSignals",
    "Dependencies",
    "Interface",
    "MpcSignals",
    "OspGeneric",
    "OspJet",
    "OspPlanar",
    "OspTyped",
    "PlantSignals",
    "Signals",
    "per_jet",
]

JETS = ("A", "B", "C")
"""Jet (and column) names, in the order of every per-jet array."""

Dependencies = Mapping[str, tuple[str, ...]]
"""What each output of an FMU is calculated from at initialization: output → knowns.

A key is an output's full name (``sea.current_speed``) or its group prefix (``pose_meas``: every
``pose_meas.<axis>``); a full name wins over its prefix. A value lists knowns (parameters or
inputs): names, ``{axis}`` for the output's axis (``initial.{axis}``), or shell patterns
(``gains_a.*``); an output calculated from nothing (``energy``, zero at the start) has ``()``.
Every output has an entry. The numerics state it next to the code that makes it true;
:mod:`fmus.fmi.structure` writes it into the ModelStructure."""


@dataclass(frozen=True)
class Axis:
    """One component of a group: its name, unit, OSP axis and (optionally) its own description."""

    name: str
    unit: str | None = None
    osp: str | None = None  # "x", "y" or "z" in OSP's typed groups
    doc: str | None = None  # replaces the group's description for this variable


POSE = (Axis("x", "m", "x"), Axis("y", "m", "y"), Axis("psi", "rad", "z"))
VELOCITY = (Axis("u", "m/s", "x"), Axis("v", "m/s", "y"), Axis("r", "rad/s", "z"))
LOAD = (Axis("Fx", "N", "x"), Axis("Fy", "N", "y"), Axis("Nz", "N.m", "z"))


def per_jet(unit: str | None = None) -> tuple[Axis, ...]:
    """One axis per jet (A, B, C), all of one unit."""
    return tuple(Axis(j, unit) for j in JETS)


@dataclass(frozen=True)
class Signals:
    """A group of inputs or outputs: ``prefix.<axis>`` for each axis, or ``prefix`` alone.

    ``description`` may hold ``{axis}`` (the axis name); literal braces are doubled (``{{I}}``).
    Inputs start at ``start`` (by default 0, or true for a Boolean); outputs are calculated.
    """

    prefix: str
    axes: tuple[Axis, ...]
    causality: str  # "input" or "output"
    description: str
    kind: type = float
    start: float | bool | None = None

    @cached_property
    def names(self) -> tuple[str, ...]:
        """The FMI names, in axis order."""
        if not self.axes:
            return (self.prefix,)
        return tuple(f"{self.prefix}.{a.name}" for a in self.axes)

    @cached_property
    def units(self) -> tuple[str | None, ...]:
        """The unit of each name."""
        return tuple(a.unit for a in self.axes) if self.axes else (None,)

    @property
    def initial(self) -> float | bool:
        """The start value of an input."""
        if self.start is not None:
            return self.start
        return True if self.kind is bool else 0.0

    def describe(self) -> tuple[str, ...]:
        """The description of each name."""
        if not self.axes:
            return (self.description.format(axis=self.prefix),)
        return tuple(a.doc or self.description.format(axis=a.name) for a in self.axes)

    def only(self, *axes: str) -> Signals:
        """The same group restricted to ``axes`` (in the given order)."""
        by_name = {a.name: a for a in self.axes}
        return replace(self, axes=tuple(by_name[a] for a in axes))


# ---------------------------------------------------------------- OSP variable groups


@dataclass(frozen=True)
class OspPlanar:
    """A ``Generic`` group ``name`` of a planar triple: the first two axes as a linear group
    (LinearDisplacement, LinearVelocity or Force by unit), the third as the angular one."""

    signals: Signals
    name: str | None = None  # default: the prefix


@dataclass(frozen=True)
class OspJet:
    """A ``Generic`` group ``name`` of one jet: its thrust (Force) and its angle (AzimuthAngle)."""

    name: str
    thrust: Signals
    angle: Signals
    jet: str


@dataclass(frozen=True)
class OspTyped:
    """A typed group (``kind``, e.g. AzimuthAngle, LinearDisplacement) of some axes of a group."""

    kind: str
    name: str
    signals: Signals
    axes: tuple[str, ...]
    with_axis: bool = True  # write each variable's OSP axis


@dataclass(frozen=True)
class OspGeneric:
    """A ``Generic`` group of whole groups' variables, with their units."""

    name: str
    signals: tuple[Signals, ...]


OspEntry = OspPlanar | OspJet | OspTyped | OspGeneric


@dataclass(frozen=True)
class Interface:
    """An FMU's inputs and outputs, in declaration order, and the OSP groups they form."""

    groups: tuple[Signals, ...]
    osp: tuple[OspEntry, ...] = ()

    def __add__(self, other: Interface) -> Interface:
        return Interface(self.groups + other.groups, self.osp + other.osp)

    def described(self, descriptions: Mapping[str, str]) -> Interface:
        """The same interface with other words for the groups of the given prefixes."""
        swap = {
            g: replace(g, description=descriptions[g.prefix])
            for g in self.groups
            if g.prefix in descriptions
        }
        return Interface(tuple(swap.get(g, g) for g in self.groups), _reosp(self.osp, swap))

    def names(self, causality: str) -> list[str]:
        """Every name of that causality, in order."""
        return [n for g in self.groups if g.causality == causality for n in g.names]


def _reosp(entries: Iterable[OspEntry], swap: Mapping[Signals, Signals]) -> tuple[OspEntry, ...]:
    """OSP entries pointing at the swapped groups (descriptions do not reach OSP files)."""
    out: list[OspEntry] = []
    for e in entries:
        if isinstance(e, OspGeneric):
            out.append(replace(e, signals=tuple(swap.get(s, s) for s in e.signals)))
        elif isinstance(e, OspJet):
            out.append(
                replace(e, thrust=swap.get(e.thrust, e.thrust), angle=swap.get(e.angle, e.angle))
            )
        else:
            out.append(replace(e, signals=swap.get(e.signals, e.signals)))
    return tuple(out)


# ---------------------------------------------------------------- VerenikiPlant


class PlantSignals:
    """The plant's groups."""

    jet_thrust_cmd = Signals(
        "jet_thrust_cmd",
        per_jet("N"),
        "input",
        "commanded thrust of jet {axis} (saturated to [0, thrust_max])",
    )
    jet_angle_cmd = Signals(
        "jet_angle_cmd",
        per_jet("rad"),
        "input",
        "commanded angle of jet {axis} (it turns the short way)",
    )
    pose = Signals("pose", POSE, "output", "true pose of G in {{I}}: {axis}")
    velocity = Signals("velocity", VELOCITY, "output", "true body velocity in {{B}}: {axis}")
    pose_meas = Signals("pose_meas", POSE, "output", "measured pose (GNSS, compass; noisy): {axis}")
    velocity_meas = Signals(
        "velocity_meas", VELOCITY, "output", "measured body velocity (Doppler, gyro): {axis}"
    )
    gnss_ok = Signals("gnss_ok", (), "output", "GNSS position valid (false during a dropout)", bool)
    jet_thrust = Signals("jet_thrust", per_jet("N"), "output", "actual thrust of jet {axis}")
    jet_angle = Signals(
        "jet_angle", per_jet("rad"), "output", "actual angle of jet {axis}, in (-pi, pi]"
    )
    jet_ok = Signals(
        "jet_ok", per_jet(), "output", "jet {axis} available (false after its failure)", bool
    )
    tau_c = Signals("tau_c", LOAD, "output", "actual control load of the jets on G, {{B}}: {axis}")
    tau_env = Signals("tau_env", LOAD, "output", "wind + wave-drift load on G, {{B}}: {axis}")
    energy = Signals(
        "energy",
        (
            Axis("thrust_squared", "N2.s", doc="integral of sum J_i^2 dt (Table I)"),
            Axis("thrust_impulse", "N.s", doc="integral of sum J_i dt"),
            Axis(
                "propulsion",
                "J",
                doc="ideal jet energy, integral of sum J_i^1.5 / sqrt(2 rho A_n) dt",
            ),
        ),
        "output",
        "",
    )
    sea = Signals(
        "sea",
        (
            Axis("wind_speed", "m/s"),
            Axis("wind_direction", "rad"),
            Axis("current_speed", "m/s"),
            Axis("current_direction", "rad"),
            Axis("drift_force", "N"),
            Axis("wave_direction", "rad"),
        ),
        "output",
        "the sea at G: {axis} (mean + gust wind; directions toward, in {{I}})",
    )


PLANT = Interface(
    (
        PlantSignals.jet_thrust_cmd,
        PlantSignals.jet_angle_cmd,
        PlantSignals.pose,
        PlantSignals.velocity,
        PlantSignals.pose_meas,
        PlantSignals.velocity_meas,
        PlantSignals.gnss_ok,
        PlantSignals.jet_thrust,
        PlantSignals.jet_angle,
        PlantSignals.jet_ok,
        PlantSignals.tau_c,
        PlantSignals.tau_env,
        PlantSignals.energy,
        PlantSignals.sea,
    ),
    (
        *(
            OspJet(f"jet_{j}_command", PlantSignals.jet_thrust_cmd, PlantSignals.jet_angle_cmd, j)
            for j in JETS
        ),
        *(
            OspJet(f"jet_{j}_feedback", PlantSignals.jet_thrust, PlantSignals.jet_angle, j)
            for j in JETS
        ),
        OspPlanar(PlantSignals.pose),
        OspPlanar(PlantSignals.pose_meas),
        OspPlanar(PlantSignals.velocity),
        OspPlanar(PlantSignals.velocity_meas),
        OspPlanar(PlantSignals.tau_c),
        OspPlanar(PlantSignals.tau_env),
        OspGeneric("energy", (PlantSignals.energy,)),
        OspGeneric("status", (PlantSignals.gnss_ok, PlantSignals.jet_ok)),
    ),
)
"""VerenikiPlant: jet commands in; true and measured motion, jets, loads, energy, sea out."""


# ---------------------------------------------------------------- the controllers


class ControllerSignals:
    """Every DP controller's groups: BacksteppingController, ModelBasedPidController, …"""

    pose_meas = Signals("pose_meas", POSE, "input", "measured pose in {{I}}: {axis}")
    velocity_meas = Signals("velocity_meas", VELOCITY, "input", "measured body velocity: {axis}")
    tau_c = Signals("tau_c", LOAD, "input", "actual control load on G, {{B}}: {axis}")
    reference_pose = Signals("reference", POSE, "input", "reference pose in {{I}} (target): {axis}")
    reference_velocity = Signals("reference", VELOCITY, "input", "reference body velocity: {axis}")
    gnss_ok = Signals("gnss_ok", (), "input", "GNSS position valid (observer fuses it)", bool)
    tau_cmd = Signals(
        "tau_cmd", LOAD, "output", "commanded load tau_c,des to the allocator (7c): {axis}"
    )
    error = Signals("error", POSE, "output", "tracking error (psi_e wrapped to (-pi, pi]): {axis}")
    lyapunov = Signals("lyapunov", (), "output", "Lyapunov function V_f of (34), diagnostics")
    estimate = Signals(
        "estimate",
        (*POSE, *VELOCITY, Axis("bx", "N", "x"), Axis("by", "N", "y"), Axis("bn", "N.m", "z")),
        "output",
        "pose, velocity and bias the law uses (observer, or measurement): {axis}",
    )


CONTROLLER = Interface(
    (
        ControllerSignals.pose_meas,
        ControllerSignals.velocity_meas,
        ControllerSignals.tau_c,
        ControllerSignals.reference_pose,
        ControllerSignals.reference_velocity,
        ControllerSignals.gnss_ok,
        ControllerSignals.tau_cmd,
        ControllerSignals.error,
        ControllerSignals.lyapunov,
        ControllerSignals.estimate,
    ),
    (
        OspPlanar(ControllerSignals.pose_meas),
        OspPlanar(ControllerSignals.velocity_meas),
        OspPlanar(ControllerSignals.tau_c),
        OspPlanar(ControllerSignals.reference_pose, "reference_pose"),
        OspPlanar(ControllerSignals.reference_velocity, "reference_velocity"),
        OspPlanar(ControllerSignals.tau_cmd),
        OspPlanar(ControllerSignals.error),
        OspPlanar(ControllerSignals.estimate.only("x", "y", "psi"), "estimate_pose"),
        OspPlanar(ControllerSignals.estimate.only("u", "v", "r"), "estimate_velocity"),
        OspPlanar(ControllerSignals.estimate.only("bx", "by", "bn"), "estimate_bias"),
        OspGeneric("diagnostics", (ControllerSignals.lyapunov, ControllerSignals.gnss_ok)),
    ),
)
"""The controller interface: measurements, actual load and reference in; τ_cmd and more out.
Every controller FMU has exactly these (a system swaps one for another by its ``source``)."""

CONTROLLER_INPUTS = (
    ControllerSignals.pose_meas,
    ControllerSignals.velocity_meas,
    ControllerSignals.tau_c,
    ControllerSignals.reference_pose,
    ControllerSignals.reference_velocity,
)
"""The controller's Real inputs, in the order of the numerics' input vectors."""

INITIAL_ESTIMATE: Dependencies = {
    "error": ("pose_meas.{axis}", "reference.{axis}"),
    **{f"estimate.{a.name}": (f"pose_meas.{a.name}",) for a in POSE},
    **{
        f"estimate.{a}": ("velocity_meas.u", "velocity_meas.v", "pose_meas.psi", "velocity_frame")
        for a in ("u", "v")
    },
    "estimate.r": ("velocity_meas.r",),
    **{f"estimate.{a}": () for a in ("bx", "by", "bn")},
}
"""Every controller's initial error and estimate: the measurement (the observer starts at the
first step's inputs), in the body frame (an earth-frame velocity rotated by the measured
heading), no bias yet."""


class MpcSignals:
    """What the model-based MPC adds to the controller interface: the jets it may plan with (an
    input a system may leave unconnected: all jets) and the QP solver's record."""

    jet_ok = Signals(
        "jet_ok",
        per_jet(),
        "input",
        "jet {axis} available: the MPC plans with the available jets' capacity (default all)",
        bool,
    )
    solver = Signals(
        "mpc",
        (
            Axis(
                "status",
                doc="0 = the QP was solved; > 0 the saturated LQR command was used "
                "(1 maximum iterations, 2 infeasible, 3 non-finite result, 4 other)",
            ),
            Axis("iterations", doc="the QP solver's iterations at the last solve"),
            Axis("failures", doc="solves that failed so far (each fell back to the LQR command)"),
        ),
        "output",
        "",
        int,
    )
    solve_time = Signals(
        "mpc",
        (
            Axis(
                "solve_time", "s", doc="wall time of the last QP solve (benchmarks only: it varies)"
            ),
        ),
        "output",
        "",
    )


MPC = Interface(
    (MpcSignals.jet_ok, MpcSignals.solver, MpcSignals.solve_time),
    (
        OspGeneric("jet_status", (MpcSignals.jet_ok,)),
        OspGeneric("mpc", (MpcSignals.solver, MpcSignals.solve_time)),
    ),
)
"""The model-based MPC's additions to :data:`CONTROLLER`."""


# ---------------------------------------------------------------- ThrustAllocator


class AllocatorSignals:
    """The allocator's groups."""

    tau_cmd = Signals("tau_cmd", LOAD, "input", "commanded {axis} on G, in {{B}}")
    pose_meas = Signals("pose_meas", POSE[:2], "input", "measured {axis} of G in {{I}}")
    reference = Signals(
        "reference", POSE[:2], "input", "target-circle centre {axis}_R in {{I}} (TUL)"
    )
    jet_ok = Signals(
        "jet_ok", per_jet(), "input", "jet {axis} available (false: not allocated)", bool
    )
    jet_angle = Signals(
        "jet_angle", per_jet("rad"), "input", "actual angle of jet {axis} (parasitic_reduction)"
    )
    jet_thrust_cmd = Signals(
        "jet_thrust_cmd", per_jet("N"), "output", "thrust command of jet {axis}, <= tul.limit"
    )
    jet_angle_cmd = Signals(
        "jet_angle_cmd", per_jet("rad"), "output", "angle command of jet {axis}, in (-pi, pi]"
    )
    tul = Signals(
        "tul",
        (
            Axis("p", doc="TUL factor p in [0, 1] (1 with tul.enabled false)"),
            Axis("limit", "N", doc="thrust limit p*thrust_max of every jet"),
            Axis("distance", "m", doc="distance d from pose_meas to reference"),
        ),
        "output",
        "",
    )
    tau_alloc = Signals("tau_alloc", LOAD, "output", "allocated {axis}: B*f of the commands")


ALLOCATOR = Interface(
    (
        AllocatorSignals.tau_cmd,
        AllocatorSignals.pose_meas,
        AllocatorSignals.reference,
        AllocatorSignals.jet_ok,
        AllocatorSignals.jet_angle,
        AllocatorSignals.jet_thrust_cmd,
        AllocatorSignals.jet_angle_cmd,
        AllocatorSignals.tul,
        AllocatorSignals.tau_alloc,
    ),
    (
        OspPlanar(AllocatorSignals.tau_cmd),
        OspPlanar(AllocatorSignals.tau_alloc),
        *(
            OspJet(
                f"jet_{j}_command",
                AllocatorSignals.jet_thrust_cmd,
                AllocatorSignals.jet_angle_cmd,
                j,
            )
            for j in JETS
        ),
        *(
            OspTyped(
                "AzimuthAngle", f"jet_{j}_angle", AllocatorSignals.jet_angle, (j,), with_axis=False
            )
            for j in JETS
        ),
        OspTyped("LinearDisplacement", "pose_meas", AllocatorSignals.pose_meas, ("x", "y")),
        OspTyped("LinearDisplacement", "reference", AllocatorSignals.reference, ("x", "y")),
        OspGeneric("tul", (AllocatorSignals.tul,)),
        OspGeneric("status", (AllocatorSignals.jet_ok,)),
    ),
)
"""ThrustAllocator: τ_cmd, position, target and jet state in; jet commands and TUL out."""
