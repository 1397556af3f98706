"""Catalogue entry of ThrustAllocator.fmu: its contract (interfaces.md) and OSP groups."""

from __future__ import annotations

from ..fmi.osp import OspGroup, OspVariable
from ..numerics.parameters import JETS
from .common import LINEAR, LOAD, PLANAR, Contract, FmuSpec, jet_group, planar_group, vector

__all__ = ["allocator"]

_XY = PLANAR[:2]


def _displacement(prefix: str) -> OspGroup:
    """A LinearDisplacement (x, y) group."""
    return OspGroup(
        LINEAR["m"], prefix, tuple(OspVariable(f"{prefix}.{a}", u, ax) for a, u, ax in _XY)
    )


def allocator() -> FmuSpec:
    """The thrust allocator: pseudo-inverse allocation, TUL, saturation options."""
    contract = vector("tau_cmd", LOAD, "input")
    contract += vector("pose_meas", _XY, "input")
    contract += vector("reference", _XY, "input")
    for j in JETS:
        contract += [
            Contract(f"jet_ok.{j}", "input", "Boolean"),
            Contract(f"jet_angle.{j}", "input", "Real", "rad"),
            Contract(f"jet_thrust_cmd.{j}", "output", "Real", "N"),
            Contract(f"jet_angle_cmd.{j}", "output", "Real", "rad"),
        ]
    contract += [
        Contract("tul.p", "output", "Real"),
        Contract("tul.limit", "output", "Real", "N"),
        Contract("tul.distance", "output", "Real", "m"),
    ]
    contract += vector("tau_alloc", LOAD, "output")
    lengths = ("tul.a", "tul.radius", "tul.d_init", "d_AG", "d_DG", "d_DC")
    contract += [Contract(name, "parameter", "Real", "m") for name in lengths]
    forces = ("thrust_max", "min_thrust_for_angle")
    contract += [Contract(name, "parameter", "Real", "N") for name in forces]
    contract += [
        Contract("tul.enabled", "parameter", "Boolean"),
        Contract("saturation", "parameter", "Integer"),
        Contract("parasitic_reduction", "parameter", "Boolean"),
    ]

    groups = [planar_group("tau_cmd", LOAD), planar_group("tau_alloc", LOAD)]
    groups += [
        jet_group(f"jet_{j}_command", f"jet_thrust_cmd.{j}", f"jet_angle_cmd.{j}") for j in JETS
    ]
    # The actual jet angles, each an AzimuthAngle like the plant's jet_<i>_feedback.angle.
    groups += [
        OspGroup("AzimuthAngle", f"jet_{j}_angle", (OspVariable(f"jet_angle.{j}", "rad"),))
        for j in JETS
    ]
    groups += [_displacement("pose_meas"), _displacement("reference")]
    groups.append(
        OspGroup(
            "Generic",
            "tul",
            (
                OspVariable("tul.p"),
                OspVariable("tul.limit", "N"),
                OspVariable("tul.distance", "m"),
            ),
        )
    )
    groups.append(OspGroup("Generic", "status", tuple(OspVariable(f"jet_ok.{j}") for j in JETS)))
    return FmuSpec(
        "ThrustAllocator", "allocator", "thrust_allocator", tuple(contract), tuple(groups)
    )
