"""OSP-IS 1.0.1 ``OspModelDescription`` files: writer, XSD validator and semantic checker.

The Open Simulation Platform's interface specification (OSP-IS) places a companion file
``<modelName>_OspModelDescription.xml`` beside an FMU. It groups the FMU's variables into typed
*variable groups* (``Force``, ``LinearDisplacement``, ...) so that a configuration tool can
connect whole groups at once and check that units and causalities agree.

The layout follows the vendored ``schemas/osp/OspModelDescription-1.0.1.xsd``:

* every element is in the namespace :data:`OSP_NS` (``elementFormDefault="qualified"``),
  including ``Unit``/``BaseUnit``/``DisplayUnit``: ``fmi2Unit.xsd`` has no target namespace and
  is *included*, so its declarations take on the OSP namespace (a chameleon include);
* the root ``OspModelDescription`` has the fixed attribute ``version="1.0"`` and holds
  ``UnitDefinitions`` then ``VariableGroups``;
* the content of ``VariableGroups`` and of ``Generic`` is an ``xs:sequence``, so the group
  elements must appear in the schema's order (``Variable``, ``Generic``, ``Force``, ``Torque``,
  ...), whatever order the caller gives them in. :func:`osp_model_description` sorts them.

Units come from :data:`fmus.fmi.units.UNITS`, the same table the modelDescription.xml writer uses.
"""

from __future__ import annotations

import functools
from collections import Counter
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from xml.etree.ElementTree import Element

from lxml import etree

from .units import UNITS, unit_definitions

__all__ = [
    "AXES",
    "GROUP_KINDS",
    "OSP_NS",
    "OSP_XSD",
    "OspGroup",
    "OspVariable",
    "check_groups",
    "osp_model_description",
    "validate_osp_model_description",
]

OSP_NS = "https://open-simulation-platform.com/OspModelDescription/1.0.1"
"""Target namespace of OspModelDescription-1.0.1.xsd."""

OSP_XSD = Path(__file__).resolve().parent / "schemas" / "osp" / "OspModelDescription-1.0.1.xsd"
"""The vendored schema (it includes ``fmi2Unit.xsd`` from the same folder)."""

OSP_VERSION = "1.0"
"""The fixed value of the root's ``version`` attribute."""

_DECLARATION = b'<?xml version="1.0" encoding="UTF-8"?>\n'

AXES = ("x", "y", "z")
"""Values of the XSD's ``AxisType``."""

GROUP_KINDS: dict[str, str | None] = {
    # Insertion order is the order of the elements in the XSD's GenericType and
    # VariableGroupsType sequences; the writer sorts sibling groups by it.
    "Generic": None,
    "Force": "N",
    "Torque": "N.m",
    "LinearVelocity": "m/s",
    "AngularVelocity": "rad/s",
    "LinearDisplacement": "m",
    "AngularDisplacement": "rad",
    "Volume": "m3",
    "ShaftSpeed": "rad/s",  # restriction of AngularVelocity: exactly 1 Variable
    "AzimuthAngle": "rad",  # restriction of AngularDisplacement: exactly 1 Variable
    "BladePitch": "rad",  # restriction of AngularDisplacement: exactly 1 Variable
}
"""Supported group element -> the unit every variable of it must have (``None``: any unit).

Only the groups that hold ``Variable`` elements directly are supported; the composite groups of
OSP-IS (``LinearMechanicalPort``, ``AzimuthThrusterSetpoint``, ...) are not. ``AzimuthAngle``,
``ShaftSpeed`` and ``BladePitch`` are allowed by the XSD directly under ``VariableGroups``, inside
``Generic`` and inside the thruster set-point/feedback groups.
"""

# (min, max) number of Variable elements per kind, as in the XSD (None = unbounded).
_COUNTS: dict[str, tuple[int, int | None]] = {
    "Generic": (0, None),
    "ShaftSpeed": (1, 1),
    "AzimuthAngle": (1, 1),
    "BladePitch": (1, 1),
}
_DEFAULT_COUNT = (1, 3)


@dataclass(frozen=True)
class OspVariable:
    """One ``<Variable>`` of a variable group.

    Parameters
    ----------
    ref
        Name of the FMI variable in modelDescription.xml, e.g. ``"tau_c.Fx"``.
    unit
        Name of a unit in :data:`fmus.fmi.units.UNITS`; ``None`` leaves the attribute out (the
        unit of the FMI variable then applies).
    axis
        ``"x"``, ``"y"``, ``"z"`` or ``None``.
    """

    ref: str
    unit: str | None = None
    axis: str | None = None


@dataclass(frozen=True)
class OspGroup:
    """A variable group: an element of :data:`GROUP_KINDS` with its variables.

    Parameters
    ----------
    kind
        Element name, a key of :data:`GROUP_KINDS`.
    name
        The group's name, unique within the file (nested groups included).
    variables
        The group's ``<Variable>`` elements.
    children
        Nested groups; only a ``Generic`` group may have them.
    """

    kind: str
    name: str
    variables: tuple[OspVariable, ...] = ()
    children: tuple[OspGroup, ...] = ()


def _q(tag: str) -> str:
    """Clark notation ``{OSP_NS}tag``."""
    return f"{{{OSP_NS}}}{tag}"


def _walk(groups: Sequence[OspGroup]) -> Iterator[OspGroup]:
    """All groups, depth first, parents before children."""
    for group in groups:
        yield group
        yield from _walk(group.children)


def _kind_rank(group: OspGroup) -> int:
    return list(GROUP_KINDS).index(group.kind)


def _to_osp(element: Element, parent: Any) -> None:
    """Copy a namespace-less ElementTree element (and its subtree) under ``parent`` in OSP_NS."""
    child = etree.SubElement(parent, _q(element.tag), dict(element.attrib))
    for sub in element:
        _to_osp(sub, child)


def _check_writable(group: OspGroup) -> None:
    """Raise ValueError for what cannot be written at all (the XSD judges the rest)."""
    if group.kind not in GROUP_KINDS:
        raise ValueError(
            f"group {group.name!r}: kind {group.kind!r} is not one of {sorted(GROUP_KINDS)}"
        )
    if group.children and group.kind != "Generic":
        raise ValueError(
            f"{group.kind} group {group.name!r}: only a Generic group may contain groups"
        )
    for var in group.variables:
        if var.unit is not None and var.unit not in UNITS:
            raise ValueError(
                f"{group.kind} group {group.name!r}: variable {var.ref!r} has unit {var.unit!r},"
                " which is not defined in fmus.fmi.units.UNITS"
            )
        if var.axis is not None and var.axis not in AXES:
            raise ValueError(
                f"{group.kind} group {group.name!r}: variable {var.ref!r} has axis {var.axis!r},"
                f" not one of {AXES}"
            )


def _group_element(group: OspGroup, parent: Any) -> None:
    element = etree.SubElement(parent, _q(group.kind), {"name": group.name})
    for var in group.variables:
        attrib = {"ref": var.ref}
        if var.unit is not None:
            attrib["unit"] = var.unit
        if var.axis is not None:
            attrib["axis"] = var.axis
        etree.SubElement(element, _q("Variable"), attrib)
    for child in sorted(group.children, key=_kind_rank):  # stable: same kinds keep their order
        _group_element(child, element)


def osp_model_description(groups: Sequence[OspGroup]) -> bytes:
    """Serialise variable groups to an OspModelDescription document.

    Sibling groups are written in the order the XSD's sequences require (all ``Generic`` first,
    then ``Force``, ``Torque``, ... as in :data:`GROUP_KINDS`); groups of the same kind keep the
    order given. ``UnitDefinitions`` lists exactly the units the variables name, sorted by name,
    with their ``BaseUnit`` exponents and ``DisplayUnit`` elements from
    :data:`fmus.fmi.units.UNITS`; it is left out when no variable names a unit.

    Parameters
    ----------
    groups
        The top-level variable groups.

    Returns
    -------
    bytes
        UTF-8 XML with an XML declaration, pretty-printed, default namespace :data:`OSP_NS`.

    Raises
    ------
    ValueError
        If a group's kind is not in :data:`GROUP_KINDS`, a non-``Generic`` group has children, a
        variable's unit is not in :data:`~fmus.fmi.units.UNITS` or its axis is not in
        :data:`AXES`. Variable counts and name uniqueness are not checked here: see
        :func:`validate_osp_model_description` and :func:`check_groups`.
    """
    all_groups = list(_walk(groups))
    for group in all_groups:
        _check_writable(group)
    used = {var.unit for group in all_groups for var in group.variables if var.unit is not None}

    root = etree.Element(_q("OspModelDescription"), {"version": OSP_VERSION}, nsmap={None: OSP_NS})
    if used:
        _to_osp(unit_definitions(sorted(used)), root)
    variable_groups = etree.SubElement(root, _q("VariableGroups"))
    for group in sorted(groups, key=_kind_rank):
        _group_element(group, variable_groups)
    body: bytes = etree.tostring(root, encoding="UTF-8", pretty_print=True)
    return _DECLARATION + body


@functools.cache
def _schema() -> Any:
    """The parsed OspModelDescription-1.0.1 schema (parsed once, from its file for the include)."""
    return etree.XMLSchema(etree.parse(str(OSP_XSD)))


def validate_osp_model_description(xml: bytes | str | Path) -> list[str]:
    """Validate a document against the vendored OspModelDescription-1.0.1.xsd.

    Parameters
    ----------
    xml
        The document as bytes, as text (a ``str`` starting, after white space, with ``<``), or
        the path of a file (a :class:`~pathlib.Path`, or any other ``str``).

    Returns
    -------
    list of str
        One message per problem, ``"line N: ..."``, in document order; empty if the document is
        valid. A document that is not well-formed XML (or a file that cannot be read) gives one
        problem instead of an exception.
    """
    parser = etree.XMLParser(resolve_entities=False, no_network=True)
    path: str | None = None
    if isinstance(xml, Path) or (isinstance(xml, str) and not xml.lstrip().startswith("<")):
        path = str(xml)
    try:
        if path is not None:
            document = etree.parse(path, parser)
        else:
            data = xml.encode("utf-8") if isinstance(xml, str) else xml
            document = etree.ElementTree(etree.fromstring(data, parser))
    except etree.XMLSyntaxError as exc:
        return [f"not well-formed XML: {exc}"]
    except OSError as exc:
        return [f"cannot read {path}: {exc}"]
    schema = _schema()
    if schema.validate(document):
        return []
    return [f"line {error.line}: {error.message}" for error in schema.error_log]


def _label(group: OspGroup) -> str:
    return f"{group.kind} group {group.name!r}"


def _check_group(group: OspGroup, variables: Mapping[str, tuple[str, str | None]]) -> list[str]:
    """The problems of one group on its own (its children are checked separately)."""
    label = _label(group)
    problems: list[str] = []
    if group.kind not in GROUP_KINDS:
        problems.append(f"{label}: kind {group.kind!r} is not one of {sorted(GROUP_KINDS)}")
    if group.children and group.kind != "Generic":
        names = ", ".join(repr(child.name) for child in group.children)
        problems.append(f"{label}: only a Generic group may contain groups, found {names}")

    required = GROUP_KINDS.get(group.kind)
    for var in group.variables:
        where = f"{label}: variable {var.ref!r}"
        fmu = variables.get(var.ref)
        if fmu is None:
            problems.append(f"{where} is not a variable of the FMU")
        if var.unit is not None and var.unit not in UNITS:
            problems.append(f"{where}: unit {var.unit!r} is not defined in fmus.fmi.units.UNITS")
        if fmu is not None and var.unit is not None and var.unit != fmu[1]:
            problems.append(
                f"{where} has unit {var.unit!r} here but {fmu[1]!r} in modelDescription.xml"
            )
        unit = var.unit if var.unit is not None else (fmu[1] if fmu is not None else None)
        if required is not None and unit != required:
            problems.append(f"{where} has unit {unit!r}, but a {group.kind} needs {required!r}")
        if var.axis is not None and var.axis not in AXES:
            problems.append(f"{where} has axis {var.axis!r}, not one of {AXES}")

    if group.kind != "Generic":
        causalities = {
            var.ref: variables[var.ref][0] for var in group.variables if var.ref in variables
        }
        if len(set(causalities.values())) > 1:
            listed = ", ".join(f"{ref!r} is {causality}" for ref, causality in causalities.items())
            problems.append(f"{label}: variables have different causalities: {listed}")

    axes = Counter(var.axis for var in group.variables if var.axis is not None)
    for axis, count in axes.items():
        if count > 1:
            refs = ", ".join(repr(var.ref) for var in group.variables if var.axis == axis)
            problems.append(f"{label}: axis {axis!r} is given to {count} variables: {refs}")

    low, high = _COUNTS.get(group.kind, _DEFAULT_COUNT)
    n = len(group.variables)
    if group.kind in GROUP_KINDS and (n < low or (high is not None and n > high)):
        allowed = f"exactly {low}" if low == high else f"{low} to {high}"
        refs = ", ".join(repr(var.ref) for var in group.variables) or "none"
        problems.append(f"{label} has {n} variables ({refs}), but a {group.kind} takes {allowed}")
    return problems


def check_groups(
    groups: Sequence[OspGroup], variables: Mapping[str, tuple[str, str | None]]
) -> list[str]:
    """Check variable groups against the FMU's variables, beyond what the XSD can check.

    The rules are those osp-validator applies to an OspModelDescription and its FMU:

    * every ``ref`` is a variable of the FMU;
    * a variable's unit, where the group gives one, is defined in
      :data:`~fmus.fmi.units.UNITS` and equals the FMU variable's unit; the unit that applies
      (the group's, else the FMU's) is the one :data:`GROUP_KINDS` requires for the kind;
    * all variables of one non-``Generic`` group share one causality;
    * group names are unique across the whole file, nested groups included;
    * axes, where given, are ``x``/``y``/``z`` and distinct within a group;
    * the number of variables fits the kind (1 to 3 for ``Force``, ``Torque``, ...; exactly 1
      for ``AzimuthAngle``, ``ShaftSpeed`` and ``BladePitch``; any for ``Generic``);
    * the kind is in :data:`GROUP_KINDS` and only ``Generic`` groups have children.

    Parameters
    ----------
    groups
        The top-level variable groups.
    variables
        The FMU's variables, ``name -> (causality, unit)`` as read from modelDescription.xml
        (``unit`` is ``None`` for a variable without one).

    Returns
    -------
    list of str
        Every problem found, each naming the group (kind and name) and, where one is concerned,
        the variable; empty if all rules hold. Nothing is raised for bad groups.
    """
    all_groups = list(_walk(groups))
    problems: list[str] = []
    for name, count in Counter(group.name for group in all_groups).items():
        if count > 1:
            uses = "; ".join(
                f"{group.kind} with "
                + (", ".join(repr(var.ref) for var in group.variables) or "no variables")
                for group in all_groups
                if group.name == name
            )
            problems.append(f"group name {name!r} is used by {count} groups: {uses}")
    for group in all_groups:
        problems.extend(_check_group(group, variables))
    return problems
