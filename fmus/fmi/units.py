"""SI units of the suite, as FMI 2.0 ``<UnitDefinitions>`` and OSP ``<Unit>`` elements.

pythonfmu 0.7 cannot declare units, so the FMI layer writes them itself: every unit a variable
names must be defined here, with its exponents of the SI base units (FMI 2.0 standard, 2.2.2).
The same table feeds the OspModelDescription files, so the two never disagree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from xml.etree.ElementTree import Element, SubElement

__all__ = ["UNITS", "DisplayUnit", "Unit", "unit_definitions"]

_BASE = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


@dataclass(frozen=True)
class DisplayUnit:
    """A unit shown to people: value_display = factor * value + offset."""

    name: str
    factor: float = 1.0
    offset: float = 0.0


@dataclass(frozen=True)
class Unit:
    """An SI unit: ``name`` and the integer exponents of the base units."""

    name: str
    kg: int = 0
    m: int = 0
    s: int = 0
    rad: int = 0
    display: tuple[DisplayUnit, ...] = field(default=())

    def exponents(self) -> dict[str, int]:
        """Non-zero base-unit exponents, in FMI's attribute order."""
        values = {"kg": self.kg, "m": self.m, "s": self.s, "rad": self.rad}
        return {key: values[key] for key in _BASE if values.get(key, 0) != 0}

    def element(self, tag: str = "Unit") -> Element:
        """The ``<Unit>`` element (FMI 2.0 and OSP-IS share its form)."""
        unit = Element(tag, {"name": self.name})
        SubElement(unit, "BaseUnit", {k: str(v) for k, v in self.exponents().items()})
        for disp in self.display:
            attrib = {"name": disp.name, "factor": repr(disp.factor)}
            if disp.offset:
                attrib["offset"] = repr(disp.offset)
            SubElement(unit, "DisplayUnit", attrib)
        return unit


_DEG = DisplayUnit("deg", factor=180.0 / math.pi)

UNITS: dict[str, Unit] = {
    u.name: u
    for u in (
        Unit("m", m=1),
        Unit("m2", m=2),
        Unit("m3", m=3),
        Unit("s", s=1),
        Unit("1/s", s=-1),
        Unit("Hz", s=-1),
        Unit("kg", kg=1),
        Unit("kg.m2", kg=1, m=2),
        Unit("kg/m3", kg=1, m=-3),
        Unit("rad", rad=1, display=(_DEG,)),
        Unit("m/s", m=1, s=-1),
        Unit("rad/s", rad=1, s=-1, display=(DisplayUnit("deg/s", factor=180.0 / math.pi),)),
        Unit("N", kg=1, m=1, s=-2, display=(DisplayUnit("kN", factor=1e-3),)),
        Unit("N.m", kg=1, m=2, s=-2, display=(DisplayUnit("kN.m", factor=1e-3),)),
        Unit("N.s", kg=1, m=1, s=-1),
        Unit("N.s/m", kg=1, s=-1),
        Unit("N.m.s", kg=1, m=2, s=-1),
        Unit("N2.s", kg=2, m=2, s=-3, display=(DisplayUnit("kN2.s", factor=1e-6),)),
        Unit("J", kg=1, m=2, s=-2, display=(DisplayUnit("kWh", factor=1.0 / 3.6e6),)),
        Unit("N.s2/m2", kg=1, m=-1),
    )
}


def unit_definitions(names: set[str] | list[str], tag: str = "UnitDefinitions") -> Element:
    """``<UnitDefinitions>`` holding the named units, sorted by name.

    Raises
    ------
    KeyError
        If a name is not in :data:`UNITS` (a unit must be defined before a variable uses it).
    """
    missing = sorted(set(names) - set(UNITS))
    if missing:
        raise KeyError(f"units not defined in fmus.fmi.units.UNITS: {missing}")
    root = Element(tag)
    for name in sorted(set(names)):
        root.append(UNITS[name].element())
    return root
