"""Catalogue entry of BacksteppingController.fmu: its contract (interfaces.md) and OSP groups."""

from __future__ import annotations

from ..fmi.osp import OspGroup, OspVariable
from .common import BODY, LOAD, PLANAR, Contract, FmuSpec, planar_group, vector

__all__ = ["controller"]

_GAINS = ("k", "k1", "c_u", "c_v", "c_psi", "c_r", "c_Fx", "c_Fy", "c_Nz")
_BIAS = (("bx", "N", "x"), ("by", "N", "y"), ("bn", "N.m", "z"))


def controller() -> FmuSpec:
    """The backstepping controller, case A and B, with its optional observer."""
    contract: list[Contract] = []
    for prefix, axes in (
        ("pose_meas", PLANAR),
        ("velocity_meas", BODY),
        ("tau_c", LOAD),
        ("reference", PLANAR + BODY),
    ):
        contract += vector(prefix, axes, "input")
    for prefix, axes in (("tau_cmd", LOAD), ("error", PLANAR), ("estimate", PLANAR + BODY)):
        contract += vector(prefix, axes, "output")
    contract += [
        Contract("estimate.bx", "output", "Real", "N"),
        Contract("estimate.by", "output", "Real", "N"),
        Contract("estimate.bn", "output", "Real", "N.m"),
        Contract("lyapunov", "output", "Real"),
        Contract("variant", "parameter", "Integer"),
        Contract("observer", "parameter", "Integer"),
        Contract("bias_feedforward", "parameter", "Boolean"),
        Contract("mass_error", "parameter", "Real"),
        Contract("m11", "parameter", "Real", "kg"),
        Contract("m33", "parameter", "Real", "kg.m2"),
        Contract("drag", "parameter", "Real", "N.s2/m2"),
        Contract("derivative_filter_time", "parameter", "Real", "s"),
        Contract("gains_a.tau1", "parameter", "Real", "s"),
        Contract("gains_b.tau2", "parameter", "Real", "s"),
    ]
    for case, extra in (("gains_a", ()), ("gains_b", ("c_px", "c_py", "c_pz"))):
        names = (*_GAINS, *extra, "lambda_p", "lambda_psi")
        contract += [Contract(f"{case}.{n}", "parameter", "Real") for n in names]

    groups = [
        planar_group("pose_meas", PLANAR),
        planar_group("velocity_meas", BODY),
        planar_group("tau_c", LOAD),
        planar_group("reference", PLANAR, name="reference_pose"),
        planar_group("reference", BODY, name="reference_velocity"),
        planar_group("tau_cmd", LOAD),
        planar_group("error", PLANAR),
        planar_group("estimate", PLANAR, name="estimate_pose"),
        planar_group("estimate", BODY, name="estimate_velocity"),
        planar_group("estimate", _BIAS, name="estimate_bias"),
        OspGroup("Generic", "diagnostics", (OspVariable("lyapunov"), OspVariable("gnss_ok"))),
    ]
    return FmuSpec(
        "BacksteppingController",
        "controller",
        "backstepping_controller",
        tuple(contract),
        tuple(groups),
        contract_prefixes=("ekf.",),
    )
