"""What the suite builds: each FMU's wrapper, interface contract and OSP variable groups.

The contract is ``shared/spec/interfaces.md`` in code: the names, causalities, types and units a
third-party tool wires the suite by. The build checks every FMU it writes against it, so a
renamed variable fails the build instead of a user's system. Build-time only: not carried
inside the FMUs.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .fmi.osp import OspGroup, OspVariable
from .numerics.parameters import JETS

__all__ = ["CATALOGUE", "Contract", "FmuSpec"]

_PLANAR = (("x", "m", "x"), ("y", "m", "y"), ("psi", "rad", "z"))
_BODY = (("u", "m/s", "x"), ("v", "m/s", "y"), ("r", "rad/s", "z"))
_LOAD = (("Fx", "N", "x"), ("Fy", "N", "y"), ("Nz", "N.m", "z"))
_LINEAR = {"m": "LinearDisplacement", "m/s": "LinearVelocity", "N": "Force"}
_ANGULAR = {"rad": "AngularDisplacement", "rad/s": "AngularVelocity", "N.m": "Torque"}


@dataclass(frozen=True)
class Contract:
    """One variable a tool may rely on: (name, causality, FMI type, unit)."""

    name: str
    causality: str
    type: str
    unit: str | None = None


@dataclass(frozen=True)
class FmuSpec:
    """One FMU of the suite."""

    model_name: str
    package: str  # folder under fmus/ holding the wrapper
    module: str  # wrapper module in that folder
    contract: tuple[Contract, ...]
    osp_groups: tuple[OspGroup, ...]
    contract_prefixes: tuple[str, ...] = field(default=())  # "wind." …: parameters that must exist


def _vec(prefix: str, axes: tuple[tuple[str, str, str], ...], causality: str) -> list[Contract]:
    return [Contract(f"{prefix}.{a}", causality, "Real", u) for a, u, _ in axes]


def _planar_group(prefix: str, axes: tuple[tuple[str, str, str], ...]) -> OspGroup:
    """Generic ``prefix`` holding a linear group (x, y) and an angular one (z)."""
    lin = tuple(OspVariable(f"{prefix}.{a}", u, ax) for a, u, ax in axes[:2])
    ang = (OspVariable(f"{prefix}.{axes[2][0]}", axes[2][1], "z"),)
    return OspGroup(
        "Generic",
        prefix,
        children=(
            OspGroup(_LINEAR[axes[0][1]], f"{prefix}.linear", lin),
            OspGroup(_ANGULAR[axes[2][1]], f"{prefix}.angular", ang),
        ),
    )


def _jet_group(name: str, thrust: str, angle: str) -> OspGroup:
    return OspGroup(
        "Generic",
        name,
        children=(
            OspGroup("Force", f"{name}.thrust", (OspVariable(thrust, "N"),)),
            OspGroup("AzimuthAngle", f"{name}.angle", (OspVariable(angle, "rad"),)),
        ),
    )


def _plant() -> FmuSpec:
    contract = [Contract(f"jet_thrust_cmd.{j}", "input", "Real", "N") for j in JETS]
    contract += [Contract(f"jet_angle_cmd.{j}", "input", "Real", "rad") for j in JETS]
    for prefix, axes in (
        ("pose", _PLANAR),
        ("velocity", _BODY),
        ("pose_meas", _PLANAR),
        ("velocity_meas", _BODY),
        ("tau_c", _LOAD),
        ("tau_env", _LOAD),
    ):
        contract += _vec(prefix, axes, "output")
    contract.append(Contract("gnss_ok", "output", "Boolean"))
    for j in JETS:
        contract += [
            Contract(f"jet_thrust.{j}", "output", "Real", "N"),
            Contract(f"jet_angle.{j}", "output", "Real", "rad"),
            Contract(f"jet_ok.{j}", "output", "Boolean"),
        ]
    contract += [
        Contract("energy.thrust_squared", "output", "Real", "N2.s"),
        Contract("energy.thrust_impulse", "output", "Real", "N.s"),
        Contract("energy.propulsion", "output", "Real", "J"),
    ]
    contract += _vec("initial", _PLANAR + _BODY, "parameter")
    contract.append(Contract("seed", "parameter", "Integer"))
    for name, unit in (
        ("mass", "kg"),
        ("added_mass", "kg"),
        ("inertia_zz", "kg.m2"),
        ("d_AG", "m"),
        ("d_DG", "m"),
        ("d_DC", "m"),
        ("drag", "N.s2/m2"),
        ("tau_thrust", "s"),
        ("tau_angle", "s"),
        ("thrust_max", "N"),
        ("angle_rate_max", "rad/s"),
        ("sensor_period", "s"),
        ("max_step", "s"),
        ("gnss_dropout.start", "s"),
        ("gnss_dropout.duration", "s"),
    ):
        contract.append(Contract(name, "parameter", "Real", unit))
    contract.append(Contract("coriolis", "parameter", "Boolean"))
    for j in JETS:
        contract += [
            Contract(f"jet_thrust0.{j}", "parameter", "Real", "N"),
            Contract(f"jet_angle0.{j}", "parameter", "Real", "rad"),
            Contract(f"jet_fail_time.{j}", "parameter", "Real", "s"),
        ]

    groups = [
        _jet_group(f"jet_{j}_command", f"jet_thrust_cmd.{j}", f"jet_angle_cmd.{j}") for j in JETS
    ]
    groups += [_jet_group(f"jet_{j}_feedback", f"jet_thrust.{j}", f"jet_angle.{j}") for j in JETS]
    groups += [
        _planar_group(p, axes)
        for p, axes in (
            ("pose", _PLANAR),
            ("pose_meas", _PLANAR),
            ("velocity", _BODY),
            ("velocity_meas", _BODY),
            ("tau_c", _LOAD),
            ("tau_env", _LOAD),
        )
    ]
    groups.append(
        OspGroup(
            "Generic",
            "energy",
            tuple(
                OspVariable(f"energy.{n}", u)
                for n, u in (
                    ("thrust_squared", "N2.s"),
                    ("thrust_impulse", "N.s"),
                    ("propulsion", "J"),
                )
            ),
        )
    )
    groups.append(
        OspGroup(
            "Generic",
            "status",
            (OspVariable("gnss_ok"), *tuple(OspVariable(f"jet_ok.{j}") for j in JETS)),
        )
    )
    return FmuSpec(
        "VerenikiPlant",
        "plant",
        "vereniki_plant",
        tuple(contract),
        tuple(groups),
        contract_prefixes=("wind.", "current.", "waves.", "noise."),
    )


CATALOGUE: tuple[FmuSpec, ...] = (_plant(),)
"""Every FMU ``build_fmus.py`` builds, in build order."""
