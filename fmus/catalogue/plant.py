"""Catalogue entry of VerenikiPlant.fmu: its contract (interfaces.md) and OSP groups."""

from __future__ import annotations

from ..fmi.osp import OspGroup, OspVariable
from ..numerics.parameters import JETS
from .common import BODY, LOAD, PLANAR, Contract, FmuSpec, jet_group, planar_group, vector

__all__ = ["plant"]


def plant() -> FmuSpec:
    """The plant: the platform, its jets and its sea."""
    contract = [Contract(f"jet_thrust_cmd.{j}", "input", "Real", "N") for j in JETS]
    contract += [Contract(f"jet_angle_cmd.{j}", "input", "Real", "rad") for j in JETS]
    for prefix, axes in (
        ("pose", PLANAR),
        ("velocity", BODY),
        ("pose_meas", PLANAR),
        ("velocity_meas", BODY),
        ("tau_c", LOAD),
        ("tau_env", LOAD),
    ):
        contract += vector(prefix, axes, "output")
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
    contract += vector("initial", PLANAR + BODY, "parameter")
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
        jet_group(f"jet_{j}_command", f"jet_thrust_cmd.{j}", f"jet_angle_cmd.{j}") for j in JETS
    ]
    groups += [jet_group(f"jet_{j}_feedback", f"jet_thrust.{j}", f"jet_angle.{j}") for j in JETS]
    groups += [
        planar_group(p, axes)
        for p, axes in (
            ("pose", PLANAR),
            ("pose_meas", PLANAR),
            ("velocity", BODY),
            ("velocity_meas", BODY),
            ("tau_c", LOAD),
            ("tau_env", LOAD),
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
