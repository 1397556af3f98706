"""What an FMU's catalogue entry is made of, derived from its declared interface and parameters.

The contract (every variable a tool may rely on: name, causality, FMI type, unit) and the OSP
variable groups both come from :mod:`fmus.interfaces` and the FMU's parameter set, so that the
build checks the built FMU against the one declaration the wrapper was made from.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..fmi.osp import OspGroup, OspVariable
from ..interfaces import Interface, OspEntry, OspGeneric, OspJet, OspPlanar, OspTyped, Signals
from ..numerics.parameters import ParamSet, specs

__all__ = ["ANGULAR", "LINEAR", "Contract", "FmuSpec", "catalogue_entry", "contract", "osp_groups"]

LINEAR = {"m": "LinearDisplacement", "m/s": "LinearVelocity", "N": "Force"}
ANGULAR = {"rad": "AngularDisplacement", "rad/s": "AngularVelocity", "N.m": "Torque"}
_FMI_TYPE = {float: "Real", int: "Integer", bool: "Boolean"}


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
    doc: str = "README.md"  # its documentation in the wrapper folder (interface table markers)
    requirements: tuple[str, ...] = ()  # Python packages the host needs beyond numpy


def contract(interface: Interface, parameters: type[ParamSet]) -> tuple[Contract, ...]:
    """Every input and output of ``interface`` and every parameter of ``parameters``."""
    signals = [
        Contract(name, g.causality, _FMI_TYPE[g.kind], unit)
        for g in interface.groups
        for name, unit in zip(g.names, g.units, strict=True)
    ]
    params = [Contract(s.name, "parameter", _FMI_TYPE[s.kind], s.unit) for s in specs(parameters)]
    return (*signals, *params)


def _variables(signals: Signals, axes: bool = True) -> tuple[OspVariable, ...]:
    return tuple(
        OspVariable(name, axis.unit, axis.osp if axes else None)
        for name, axis in zip(signals.names, signals.axes, strict=True)
    )


def _group(entry: OspEntry) -> OspGroup:
    if isinstance(entry, OspPlanar):
        name = entry.name or entry.signals.prefix
        lin, ang = (
            entry.signals.only(*[a.name for a in entry.signals.axes[:2]]),
            entry.signals.only(entry.signals.axes[2].name),
        )
        return OspGroup(
            "Generic",
            name,
            children=(
                OspGroup(LINEAR[str(lin.axes[0].unit)], f"{name}.linear", _variables(lin)),
                OspGroup(ANGULAR[str(ang.axes[0].unit)], f"{name}.angular", _variables(ang)),
            ),
        )
    if isinstance(entry, OspJet):
        thrust, angle = entry.thrust.only(entry.jet), entry.angle.only(entry.jet)
        return OspGroup(
            "Generic",
            entry.name,
            children=(
                OspGroup("Force", f"{entry.name}.thrust", _variables(thrust, axes=False)),
                OspGroup("AzimuthAngle", f"{entry.name}.angle", _variables(angle, axes=False)),
            ),
        )
    if isinstance(entry, OspTyped):
        chosen = entry.signals.only(*entry.axes)
        return OspGroup(entry.kind, entry.name, _variables(chosen, axes=entry.with_axis))
    assert isinstance(entry, OspGeneric)
    variables = tuple(
        OspVariable(name, unit)
        for signals in entry.signals
        for name, unit in zip(signals.names, signals.units, strict=True)
    )
    return OspGroup("Generic", entry.name, variables)


def osp_groups(interface: Interface) -> tuple[OspGroup, ...]:
    """The OSP variable groups ``interface`` declares."""
    return tuple(_group(entry) for entry in interface.osp)


def catalogue_entry(
    model_name: str,
    package: str,
    module: str,
    interface: Interface,
    parameters: type[ParamSet],
    doc: str = "README.md",
    requirements: tuple[str, ...] = (),
) -> FmuSpec:
    """The catalogue entry of an FMU from its interface and parameter set."""
    return FmuSpec(
        model_name,
        package,
        module,
        contract(interface, parameters),
        osp_groups(interface),
        doc,
        requirements,
    )
