"""Tests of fmus.fmi.osp: OspModelDescription writer, XSD validation and semantic checks."""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from lxml import etree

from fmus.fmi.osp import (
    GROUP_KINDS,
    OSP_NS,
    OSP_XSD,
    OspGroup,
    OspVariable,
    _schema,
    check_groups,
    osp_model_description,
    validate_osp_model_description,
)
from fmus.fmi.units import UNITS

NS = {"osp": OSP_NS}
XS = {"xs": "http://www.w3.org/2001/XMLSchema"}
V = OspVariable
G = OspGroup


def _jet(letter: str) -> OspGroup:
    return G(
        "Generic",
        f"jet_{letter}",
        children=(
            G("Force", f"jet_{letter}.thrust", (V(f"jet_thrust.{letter}", "N"),)),
            G("AzimuthAngle", f"jet_{letter}.angle", (V(f"jet_angle.{letter}", "rad"),)),
        ),
    )


GROUPS: tuple[OspGroup, ...] = (
    _jet("A"),
    _jet("B"),
    G(
        "Generic",
        "pose",
        children=(
            G("LinearDisplacement", "pose.position", (V("eta.x", "m", "x"), V("eta.y", "m", "y"))),
            G("AngularDisplacement", "pose.heading", (V("eta.psi", "rad", "z"),)),
        ),
    ),
    G(
        "Generic",
        "tau_c",
        children=(
            G("Force", "tau_c.force", (V("tau_c.Fx", "N", "x"), V("tau_c.Fy", "N", "y"))),
            G("Torque", "tau_c.moment", (V("tau_c.Nz", "N.m", "z"),)),
        ),
    ),
)

# name -> (causality, unit), as read from the FMU's modelDescription.xml
FMU_VARIABLES: dict[str, tuple[str, str | None]] = {
    "jet_thrust.A": ("output", "N"),
    "jet_angle.A": ("output", "rad"),
    "jet_thrust.B": ("output", "N"),
    "jet_angle.B": ("output", "rad"),
    "eta.x": ("output", "m"),
    "eta.y": ("output", "m"),
    "eta.psi": ("output", "rad"),
    "tau_c.Fx": ("input", "N"),
    "tau_c.Fy": ("input", "N"),
    "tau_c.Nz": ("input", "N.m"),
    "mode": ("parameter", None),
}


def _all(groups: tuple[OspGroup, ...]) -> list[OspGroup]:
    out: list[OspGroup] = []
    for group in groups:
        out.append(group)
        out.extend(_all(group.children))
    return out


def _doc(body: str, version: str = "1.0") -> bytes:
    return (
        f'<?xml version="1.0" encoding="UTF-8"?>\n'
        f'<OspModelDescription xmlns="{OSP_NS}" version="{version}">{body}</OspModelDescription>'
    ).encode()


UNITS_N = '<UnitDefinitions><Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit></UnitDefinitions>'
GROUPS_OK = (
    '<VariableGroups><Generic name="g"><Force name="f"><Variable ref="a" unit="N"/></Force>'
    '<Torque name="t"><Variable ref="b"/></Torque></Generic></VariableGroups>'
)


# --------------------------------------------------------------------------------------- writer


def test_realistic_groups_validate() -> None:
    xml = osp_model_description(GROUPS)
    assert validate_osp_model_description(xml) == []


def test_output_is_pretty_utf8_with_declaration_in_default_namespace() -> None:
    xml = osp_model_description(GROUPS)
    assert xml.startswith(b'<?xml version="1.0" encoding="UTF-8"?>\n')
    assert b"\n  <VariableGroups>" in xml
    assert f'<OspModelDescription xmlns="{OSP_NS}" version="1.0">'.encode() in xml
    root = etree.fromstring(xml)
    assert root.nsmap == {None: OSP_NS}
    assert all(etree.QName(el).namespace == OSP_NS for el in root.iter())
    assert [etree.QName(child).localname for child in root] == ["UnitDefinitions", "VariableGroups"]


def test_round_trip_finds_every_ref_unit_axis_and_group() -> None:
    root = etree.fromstring(osp_model_description(GROUPS))
    written = {
        (el.get("ref"), el.get("unit"), el.get("axis"))
        for el in root.iterfind(".//osp:Variable", NS)
    }
    expected = {(v.ref, v.unit, v.axis) for g in _all(GROUPS) for v in g.variables}
    assert written == expected
    for group in _all(GROUPS):
        (element,) = root.xpath(f"//osp:{group.kind}[@name=$n]", namespaces=NS, n=group.name)
        assert [v.get("ref") for v in element.iterfind("osp:Variable", NS)] == [
            v.ref for v in group.variables
        ]
        assert len(element.xpath("./*[@name]")) == len(group.children)


def test_unit_definitions_are_exactly_the_units_used() -> None:
    root = etree.fromstring(osp_model_description(GROUPS))
    units = root.findall("osp:UnitDefinitions/osp:Unit", NS)
    assert [u.get("name") for u in units] == ["N", "N.m", "m", "rad"]
    for unit in units:
        base = unit.find("osp:BaseUnit", NS)
        assert base is not None
        assert {k: int(v) for k, v in base.attrib.items()} == UNITS[unit.get("name")].exponents()
        displays = [d.get("name") for d in unit.findall("osp:DisplayUnit", NS)]
        assert displays == [d.name for d in UNITS[unit.get("name")].display]
    (deg,) = root.findall("osp:UnitDefinitions/osp:Unit[@name='rad']/osp:DisplayUnit", NS)
    assert deg.get("name") == "deg"


def test_no_units_no_unit_definitions() -> None:
    xml = osp_model_description([G("Generic", "g", (V("mode"),))])
    assert b"UnitDefinitions" not in xml
    assert validate_osp_model_description(xml) == []


def test_empty_groups_validate() -> None:
    assert validate_osp_model_description(osp_model_description([])) == []


def test_siblings_are_written_in_xsd_order() -> None:
    groups = [
        G("AzimuthAngle", "top.angle", (V("jet_angle.A", "rad"),)),
        G("Force", "top.thrust", (V("jet_thrust.A", "N"),)),
        G(
            "Generic",
            "g",
            (V("mode"),),
            children=(
                G("Torque", "g.t2", (V("tau_c.Nz", "N.m"),)),
                G("AzimuthAngle", "g.angle", (V("jet_angle.B", "rad"),)),
                G("Force", "g.f", (V("tau_c.Fx", "N"),)),
                G("Torque", "g.t1", (V("tau_c.Nz", "N.m"),)),
                G("Generic", "g.inner"),
            ),
        ),
    ]
    xml = osp_model_description(groups)
    assert validate_osp_model_description(xml) == []
    root = etree.fromstring(xml)
    top = root.find("osp:VariableGroups", NS)
    assert top is not None
    assert [c.get("name") for c in top] == ["g", "top.thrust", "top.angle"]
    assert [c.get("name") or c.get("ref") for c in top[0]] == [
        "mode",
        "g.inner",
        "g.f",
        "g.t2",
        "g.t1",
        "g.angle",
    ]


def test_group_kinds_follow_the_xsd_sequences() -> None:
    xsd = etree.parse(str(OSP_XSD))
    for type_name in ("GenericType", "VariableGroupsType"):
        order = xsd.xpath(
            f"//xs:complexType[@name='{type_name}']/xs:sequence/xs:element/@name", namespaces=XS
        )
        assert [k for k in order if k in GROUP_KINDS] == list(GROUP_KINDS), type_name
    assert {
        "Generic",
        "Force",
        "Torque",
        "LinearDisplacement",
        "AngularDisplacement",
        "LinearVelocity",
        "AngularVelocity",
        "AzimuthAngle",
    } <= set(GROUP_KINDS)
    assert all(unit is None or unit in UNITS for unit in GROUP_KINDS.values())


@pytest.mark.parametrize(
    ("groups", "match"),
    [
        ([G("Thrust", "x", (V("a"),))], "kind 'Thrust'"),
        ([G("Generic", "g", children=(G("Bogus", "b"),))], "kind 'Bogus'"),
        ([G("Force", "f", (V("a", "kN"),))], "unit 'kN'"),
        ([G("Force", "f", (V("a", "N", "w"),))], "axis 'w'"),
        ([G("Force", "f", (V("a", "N"),), children=(G("Generic", "g"),))], "only a Generic"),
    ],
)
def test_writer_rejects_what_it_cannot_write(groups: list[OspGroup], match: str) -> None:
    with pytest.raises(ValueError, match=re.escape(match)):
        osp_model_description(groups)


# ------------------------------------------------------------------------------------ validator


def test_hand_written_document_is_valid() -> None:
    assert validate_osp_model_description(_doc(UNITS_N + GROUPS_OK)) == []


@pytest.mark.parametrize(
    ("xml", "expected"),
    [
        (_doc(UNITS_N + GROUPS_OK, version="1.0.1"), "version"),
        (_doc(GROUPS_OK + UNITS_N), "UnitDefinitions"),  # UnitDefinitions after VariableGroups
        (  # Torque before Force inside Generic
            _doc(
                '<VariableGroups><Generic name="g"><Torque name="t"><Variable ref="b"/></Torque>'
                '<Force name="f"><Variable ref="a"/></Force></Generic></VariableGroups>'
            ),
            "Force",
        ),
        (
            _doc('<VariableGroups><Force name="f"><Variable unit="N"/></Force></VariableGroups>'),
            "'ref' is required",
        ),
        (_doc("<VariableGroups><Force name='f'/></VariableGroups>"), "Missing child"),
        (  # 4 Variables in a Force
            _doc(
                '<VariableGroups><Force name="f">'
                + '<Variable ref="a"/>' * 4
                + "</Force></VariableGroups>"
            ),
            "Variable",
        ),
        (  # 2 Variables in an AzimuthAngle
            _doc(
                '<VariableGroups><AzimuthAngle name="f"><Variable ref="a"/><Variable ref="b"/>'
                "</AzimuthAngle></VariableGroups>"
            ),
            "Variable",
        ),
        (
            _doc(
                '<VariableGroups><Force name="f"><Variable ref="a" axis="w"/></Force>'
                "</VariableGroups>"
            ),
            "axis",
        ),
        (
            _doc('<VariableGroups><Force><Variable ref="a"/></Force></VariableGroups>'),
            "'name' is required",
        ),
        (  # the fmi2Unit elements take the OSP namespace (chameleon include): BaseUnit must too
            _doc(
                '<UnitDefinitions><Unit name="N"><BaseUnit xmlns="" kg="1"/></Unit>'
                "</UnitDefinitions>"
            ),
            "BaseUnit",
        ),
        (  # no namespace at all
            b'<OspModelDescription version="1.0"><VariableGroups/></OspModelDescription>',
            "No matching global declaration",
        ),
    ],
)
def test_broken_documents_give_problems(xml: bytes, expected: str) -> None:
    problems = validate_osp_model_description(xml)
    assert problems
    assert any(expected in p for p in problems), problems
    assert all(p.startswith("line ") for p in problems)


def test_document_with_all_three_defects_gives_a_problem_for_each() -> None:
    xml = _doc(
        '<VariableGroups><Force name="f"><Variable unit="N"/></Force></VariableGroups>' + UNITS_N,
        version="2.0",
    )
    problems = validate_osp_model_description(xml)
    assert any("version" in p for p in problems), problems
    assert any("'ref' is required" in p for p in problems), problems
    assert any("UnitDefinitions" in p for p in problems), problems


def test_validator_accepts_path_str_and_text(tmp_path: Path) -> None:
    xml = osp_model_description(GROUPS)
    file = tmp_path / "vessel_OspModelDescription.xml"
    file.write_bytes(xml)
    assert validate_osp_model_description(file) == []
    assert validate_osp_model_description(str(file)) == []
    assert validate_osp_model_description(xml.decode("utf-8")) == []
    broken = tmp_path / "broken_OspModelDescription.xml"
    broken.write_bytes(xml.replace(b'version="1.0">', b'version="9">'))
    assert validate_osp_model_description(broken)


def test_validator_reports_unreadable_input_instead_of_raising(tmp_path: Path) -> None:
    (problem,) = validate_osp_model_description(b"<OspModelDescription version='1.0'>")
    assert "not well-formed" in problem
    (problem,) = validate_osp_model_description(tmp_path / "missing.xml")
    assert problem


def test_schema_is_parsed_once() -> None:
    assert _schema() is _schema()


# -------------------------------------------------------------------------------- check_groups


def test_correct_groups_have_no_problems() -> None:
    assert check_groups(GROUPS, FMU_VARIABLES) == []


def _one(
    groups: list[OspGroup], variables: Mapping[str, tuple[str, str | None]] | None = None
) -> str:
    problems = check_groups(groups, FMU_VARIABLES if variables is None else variables)
    assert len(problems) == 1, problems
    return problems[0]


def test_unknown_ref() -> None:
    thrust = G("Force", "jet_A.thrust", (V("jet_thrst.A", "N"),))
    msg = _one([G("Generic", "jet_A", children=(thrust,))])
    assert "'jet_A.thrust'" in msg
    assert "'jet_thrst.A'" in msg
    assert "not a variable of the FMU" in msg


def test_unit_differs_from_the_fmu() -> None:
    variables = {**FMU_VARIABLES, "eta.x": ("output", "m/s")}
    msg = _one([G("Generic", "pose", (V("eta.x", "m"),))], variables)
    assert "'pose'" in msg
    assert "'eta.x'" in msg
    assert "'m/s' in modelDescription.xml" in msg


def test_unit_does_not_fit_the_kind() -> None:
    msg = _one([G("Force", "pose.position", (V("eta.x", "m", "x"),))])
    assert "'pose.position'" in msg
    assert "'eta.x'" in msg
    assert "needs 'N'" in msg


def test_unit_of_the_fmu_applies_when_the_group_gives_none() -> None:
    assert check_groups([G("Force", "f", (V("tau_c.Fx"),))], FMU_VARIABLES) == []
    msg = _one([G("Torque", "t", (V("tau_c.Fx"),))])
    assert "'t'" in msg
    assert "'tau_c.Fx'" in msg
    assert "needs 'N.m'" in msg
    msg = _one([G("AzimuthAngle", "a", (V("mode"),))])
    assert "'a'" in msg
    assert "'mode'" in msg
    assert "unit None" in msg


def test_unit_not_defined() -> None:
    variables = {**FMU_VARIABLES, "q": ("output", "kN")}
    msg = _one([G("Generic", "g", (V("q", "kN"),))], variables)
    assert "'g'" in msg
    assert "'q'" in msg
    assert "not defined" in msg


def test_mixed_causalities_in_a_typed_group() -> None:
    group = G("Force", "tau_c.force", (V("tau_c.Fx", "N", "x"), V("jet_thrust.A", "N", "y")))
    msg = _one([group])
    assert "'tau_c.force'" in msg
    assert "'tau_c.Fx' is input" in msg
    assert "'jet_thrust.A' is output" in msg


def test_mixed_causalities_are_fine_in_generic() -> None:
    group = G("Generic", "misc", (V("tau_c.Fx", "N"), V("eta.x", "m"), V("mode")))
    assert check_groups([group], FMU_VARIABLES) == []


def test_duplicate_group_names_nested() -> None:
    groups = [
        G("Generic", "jet_A", children=(G("Force", "thrust", (V("jet_thrust.A", "N"),)),)),
        G("Generic", "jet_B", children=(G("Force", "thrust", (V("jet_thrust.B", "N"),)),)),
    ]
    msg = _one(groups)
    assert "'thrust'" in msg
    assert "used by 2 groups" in msg
    assert "'jet_thrust.A'" in msg
    assert "'jet_thrust.B'" in msg


def test_duplicate_axes() -> None:
    msg = _one([G("Force", "tau_c.force", (V("tau_c.Fx", "N", "x"), V("tau_c.Fy", "N", "x")))])
    assert "'tau_c.force'" in msg
    assert "axis 'x'" in msg
    assert "'tau_c.Fx'" in msg
    assert "'tau_c.Fy'" in msg


def test_bad_axis_value() -> None:
    msg = _one([G("Force", "f", (V("tau_c.Fx", "N", "u"),))])
    assert "'f'" in msg
    assert "'tau_c.Fx'" in msg
    assert "axis 'u'" in msg


def test_azimuth_angle_takes_exactly_one_variable() -> None:
    angles = (V("jet_angle.A", "rad"), V("jet_angle.B", "rad"))
    msg = _one([G("AzimuthAngle", "jet.angles", angles)])
    assert "'jet.angles'" in msg
    assert "'jet_angle.A'" in msg
    assert "'jet_angle.B'" in msg
    assert "exactly 1" in msg


def test_force_takes_one_to_three_variables() -> None:
    refs = ("tau_c.Fx", "tau_c.Fy", "jet_thrust.A", "jet_thrust.B")
    variables = dict.fromkeys(refs, ("output", "N"))
    msg = _one([G("Force", "f4", tuple(V(ref, "N") for ref in refs))], variables)
    assert "'f4'" in msg
    assert all(f"'{ref}'" in msg for ref in refs)
    assert "1 to 3" in msg
    msg = _one([G("Force", "f0")])
    assert "'f0'" in msg
    assert "0 variables" in msg


def test_unknown_kind_and_children_of_a_typed_group() -> None:
    msg = _one([G("Thrust", "t", (V("jet_thrust.A", "N"),))])
    assert "'t'" in msg
    assert "kind 'Thrust'" in msg
    msg = _one([G("Force", "f", (V("tau_c.Fx", "N"),), children=(G("Generic", "inner"),))])
    assert "'f'" in msg
    assert "'inner'" in msg


def test_every_problem_is_reported() -> None:
    groups = [
        G(
            "Generic",
            "tau_c",
            children=(
                G(
                    "Force",
                    "tau_c",
                    (
                        V("tau_c.Fx", "N", "x"),
                        V("tau_c.Fx2", "N", "x"),
                        V("eta.x", "m"),
                        V("jet_thrust.A", "N"),
                    ),
                ),
            ),
        ),
    ]
    problems = check_groups(groups, FMU_VARIABLES)
    joined = "\n".join(problems)
    for fragment in (
        "used by 2 groups",
        "'tau_c.Fx2' is not a variable",
        "needs 'N'",
        "different causalities",
        "axis 'x'",
        "1 to 3",
    ):
        assert fragment in joined, problems


# --------------------------------------------- the writer, the XSD and check_groups agree


_TYPED = [kind for kind in GROUP_KINDS if kind != "Generic"]


@pytest.mark.parametrize("kind", _TYPED)
def test_variable_count_limits_agree_with_the_xsd(kind: str) -> None:
    unit = GROUP_KINDS[kind]
    limit = 1 if kind in {"AzimuthAngle", "ShaftSpeed", "BladePitch"} else 3
    for n, ok in ((0, False), (1, True), (limit, True), (limit + 1, False)):
        refs = [f"v{i}" for i in range(n)]
        group = G(kind, "g", tuple(V(ref, unit, None) for ref in refs))
        variables = dict.fromkeys(refs, ("output", unit))
        xml = osp_model_description([group])
        assert (validate_osp_model_description(xml) == []) is ok, (kind, n)
        assert (check_groups([group], variables) == []) is ok, (kind, n)


@st.composite
def _group_trees(draw: st.DrawFn, depth: int = 2) -> OspGroup:
    kinds = list(GROUP_KINDS) if depth > 0 else _TYPED
    kind = draw(st.sampled_from(kinds))
    name = draw(st.uuids()).hex
    if kind == "Generic":
        units = [u for u in GROUP_KINDS.values() if u is not None]
        variables = tuple(
            V(draw(st.uuids()).hex, draw(st.sampled_from([None, *units])))
            for _ in range(draw(st.integers(0, 3)))
        )
        children = tuple(draw(st.lists(_group_trees(depth - 1), max_size=4)))
        return G(kind, name, variables, children)
    limit = 1 if kind in {"AzimuthAngle", "ShaftSpeed", "BladePitch"} else 3
    axes = draw(st.permutations(["x", "y", "z"]))
    n = draw(st.integers(1, limit))
    with_axis = draw(st.booleans())
    return G(
        kind,
        name,
        tuple(
            V(draw(st.uuids()).hex, GROUP_KINDS[kind], axes[i] if with_axis else None)
            for i in range(n)
        ),
    )


@settings(max_examples=60, deadline=None)
@given(st.lists(_group_trees(), max_size=5))
def test_well_formed_groups_always_validate_and_check(groups: list[OspGroup]) -> None:
    tree = tuple(groups)
    variables = {
        v.ref: ("output", v.unit if v.unit is not None else GROUP_KINDS[g.kind])
        for g in _all(tree)
        for v in g.variables
    }
    assert validate_osp_model_description(osp_model_description(tree)) == []
    assert check_groups(tree, variables) == []
