"""The pieces every FMU's catalogue entry is made of: contract entries and OSP groups."""

from __future__ import annotations

from dataclasses import dataclass, field

from ..fmi.osp import OspGroup, OspVariable

__all__ = [
    "ANGULAR",
    "BODY",
    "LINEAR",
    "LOAD",
    "PLANAR",
    "Contract",
    "FmuSpec",
    "jet_group",
    "planar_group",
    "vector",
]

PLANAR = (("x", "m", "x"), ("y", "m", "y"), ("psi", "rad", "z"))
BODY = (("u", "m/s", "x"), ("v", "m/s", "y"), ("r", "rad/s", "z"))
LOAD = (("Fx", "N", "x"), ("Fy", "N", "y"), ("Nz", "N.m", "z"))
LINEAR = {"m": "LinearDisplacement", "m/s": "LinearVelocity", "N": "Force"}
ANGULAR = {"rad": "AngularDisplacement", "rad/s": "AngularVelocity", "N.m": "Torque"}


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
    doc: str = "README.md"  # its documentation in the wrapper folder (interface table markers)


def vector(prefix: str, axes: tuple[tuple[str, str, str], ...], causality: str) -> list[Contract]:
    return [Contract(f"{prefix}.{a}", causality, "Real", u) for a, u, _ in axes]


def planar_group(
    prefix: str, axes: tuple[tuple[str, str, str], ...], name: str | None = None
) -> OspGroup:
    """Generic ``name`` (default ``prefix``): a linear group (x, y) and an angular one (z)."""
    name = name or prefix
    lin = tuple(OspVariable(f"{prefix}.{a}", u, ax) for a, u, ax in axes[:2])
    ang = (OspVariable(f"{prefix}.{axes[2][0]}", axes[2][1], "z"),)
    return OspGroup(
        "Generic",
        name,
        children=(
            OspGroup(LINEAR[axes[0][1]], f"{name}.linear", lin),
            OspGroup(ANGULAR[axes[2][1]], f"{name}.angular", ang),
        ),
    )


def jet_group(name: str, thrust: str, angle: str) -> OspGroup:
    return OspGroup(
        "Generic",
        name,
        children=(
            OspGroup("Force", f"{name}.thrust", (OspVariable(thrust, "N"),)),
            OspGroup("AzimuthAngle", f"{name}.angle", (OspVariable(angle, "rad"),)),
        ),
    )
