"""Parameter sets: frozen dataclasses whose fields carry unit, description and allowed range.

The defaults live here once. The FMU wrappers read the same metadata to declare their FMI
parameters (name, unit, description, start value), so a parameter's documentation, its start
value in ``modelDescription.xml`` and its validation can never drift apart.

A parameter set is a tree: nested sets give dotted names (``wind.speed``), an inlined set
(:func:`inline`) lends its leaves under their own names (one set of options several parameter
sets share), and per-jet triples give ``jet_fail_time.A``/``.B``/``.C``. :func:`flatten` and
:func:`from_flat` convert between the tree and the flat FMI names; :func:`specs` lists every
leaf with its metadata.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar, TypeVar

from .errors import ParameterError, Problem

__all__ = [
    "JETS",
    "ParamSet",
    "ParamSpec",
    "flatten",
    "from_flat",
    "group",
    "inline",
    "param",
    "per_jet",
    "specs",
]

JETS = ("A", "B", "C")
"""Jet (and column) names, in the order of every per-jet array."""

T = TypeVar("T", bound="ParamSet")


@dataclass(frozen=True)
class ParamSpec:
    """One leaf parameter: its flat name, default, unit, description and allowed range."""

    name: str
    default: float | int | bool
    kind: type
    unit: str | None
    doc: str
    ge: float | None = None
    gt: float | None = None
    le: float | None = None
    lt: float | None = None
    display_unit: str | None = None
    tunable: bool = False

    def allowed(self) -> str:
        """The allowed range, in words."""
        if self.kind is bool:
            return "must be true or false"
        parts = []
        if self.gt is not None:
            parts.append(f"> {self.gt:g}")
        if self.ge is not None:
            parts.append(f">= {self.ge:g}")
        if self.lt is not None:
            parts.append(f"< {self.lt:g}")
        if self.le is not None:
            parts.append(f"<= {self.le:g}")
        what = "an integer" if self.kind is int else "a finite number"
        return f"must be {what}" + (" " + " and ".join(parts) if parts else "")

    def check(self, value: object) -> Problem | None:
        """A :class:`Problem` if ``value`` is not allowed, else ``None``."""
        if self.kind is bool:
            return None if isinstance(value, bool) else Problem(self.name, value, self.allowed())
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            return Problem(self.name, value, self.allowed())
        if self.kind is int and not isinstance(value, numbers.Integral):
            return Problem(self.name, value, self.allowed())  # 3.0 is no Integer: FMI types it
        v = float(value)
        ok = math.isfinite(v)
        ok = ok and (self.ge is None or v >= self.ge) and (self.gt is None or v > self.gt)
        ok = ok and (self.le is None or v <= self.le) and (self.lt is None or v < self.lt)
        return None if ok else Problem(self.name, value, self.allowed())


def param(
    default: float | bool,
    *,
    doc: str,
    unit: str | None = None,
    ge: float | None = None,
    gt: float | None = None,
    le: float | None = None,
    lt: float | None = None,
    display_unit: str | None = None,
    tunable: bool = False,
) -> Any:
    """A scalar parameter field (float, int or bool, from the type of ``default``)."""
    meta = _meta(type(default), doc, unit, ge, gt, le, lt, display_unit, tunable)
    return field(default=default, metadata=meta)


def _meta(
    kind: type,
    doc: str,
    unit: str | None,
    ge: float | None,
    gt: float | None,
    le: float | None,
    lt: float | None,
    display_unit: str | None,
    tunable: bool,
) -> dict[str, Any]:
    return {
        "doc": doc,
        "unit": unit,
        "ge": ge,
        "gt": gt,
        "le": le,
        "lt": lt,
        "display_unit": display_unit,
        "tunable": tunable,
        "kind": kind,
    }


def per_jet(
    default: float,
    *,
    doc: str,
    unit: str | None = None,
    ge: float | None = None,
    gt: float | None = None,
    display_unit: str | None = None,
) -> Any:
    """A parameter with one value per jet, a tuple ``(A, B, C)``; flat names ``name.A`` …"""
    meta = _meta(float, doc, unit, ge, gt, None, None, display_unit, False) | {"per_jet": True}
    return field(default_factory=lambda: (float(default),) * len(JETS), metadata=meta)


def group(factory: Callable[[], ParamSet], doc: str) -> Any:
    """A nested parameter set; its leaves are named ``<field>.<leaf>``."""
    return field(default_factory=factory, metadata={"doc": doc, "group": True})


def inline(factory: Callable[[], ParamSet], doc: str) -> Any:
    """A nested parameter set whose leaves keep their own names (no ``<field>.`` prefix)."""
    return field(default_factory=factory, metadata={"doc": doc, "group": True, "inline": True})


def _prefix(f: dataclasses.Field[Any], name: str, prefix: str) -> str:
    """The prefix of a nested set's leaves."""
    return prefix if f.metadata.get("inline") else name + "."


@dataclass(frozen=True)
class ParamSet:
    """Base of every parameter set.

    A root set (``_root = True``) validates its whole tree on construction and raises one
    :class:`ParameterError` listing every problem, each under its flat name. Subclasses add
    cross-parameter rules in :meth:`_cross_checks`.
    """

    _root: ClassVar[bool] = False

    def __post_init__(self) -> None:
        if not type(self)._root:
            return
        problems = [p for p in (s.check(v) for s, v in _leaves(self)) if p is not None]
        if not problems:
            problems = self._cross_checks()
        if problems:
            raise ParameterError(problems)

    def _cross_checks(self) -> list[Problem]:
        """Rules that join several parameters; run once every leaf is in range."""
        return []

    def replace(self: T, **flat: object) -> T:
        """A copy with some leaves changed, by flat name: ``p.replace(**{"wind.speed": 3.0})``."""
        values = flatten(self)
        values.update(flat)
        return from_flat(type(self), values)


def _leaf_spec(f: dataclasses.Field[Any], name: str, default: Any) -> ParamSpec:
    m = f.metadata
    return ParamSpec(
        name=name,
        default=default,
        kind=m["kind"],
        unit=m["unit"],
        doc=m["doc"],
        ge=m["ge"],
        gt=m["gt"],
        le=m["le"],
        lt=m["lt"],
        display_unit=m["display_unit"],
        tunable=m["tunable"],
    )


def _leaves(obj: ParamSet, prefix: str = "") -> Iterator[tuple[ParamSpec, Any]]:
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        name = prefix + f.name
        if f.metadata.get("group"):
            yield from _leaves(value, _prefix(f, name, prefix))
        elif f.metadata.get("per_jet"):
            for jet, v in zip(JETS, value, strict=True):
                yield _leaf_spec(f, f"{name}.{jet}", v), v
        else:
            yield _leaf_spec(f, name, value), value


def specs(cls: type[ParamSet]) -> list[ParamSpec]:
    """Every leaf of ``cls`` with its default value, in declaration order."""
    return [s for s, _ in _leaves(cls())]


def flatten(obj: ParamSet) -> dict[str, Any]:
    """``{flat name: value}`` of every leaf."""
    return {s.name: v for s, v in _leaves(obj)}


def _factory(f: dataclasses.Field[Any]) -> Callable[[], Any]:
    factory = f.default_factory
    assert factory is not dataclasses.MISSING, f"{f.name} needs a default factory"
    return factory


def _build(cls: type[ParamSet], values: Mapping[str, Any], prefix: str, used: set[str]) -> Any:
    kwargs: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        name = prefix + f.name
        if f.metadata.get("group"):
            sub = _factory(f)()
            kwargs[f.name] = _build(type(sub), values, _prefix(f, name, prefix), used)
        elif f.metadata.get("per_jet"):
            default = _factory(f)()
            items = []
            for jet, d in zip(JETS, default, strict=True):
                key = f"{name}.{jet}"
                used.add(key)
                items.append(values.get(key, d))
            kwargs[f.name] = tuple(items)
        elif name in values:
            used.add(name)
            kwargs[f.name] = values[name]
    return cls(**kwargs)


def from_flat(cls: type[T], values: Mapping[str, Any]) -> T:
    """Build ``cls`` from flat names; missing leaves keep their defaults.

    Raises
    ------
    ParameterError
        For unknown names and for every value out of range (all listed together).
    """
    known = {s.name for s in specs(cls)}
    unknown = [Problem(k, v, "unknown parameter") for k, v in values.items() if k not in known]
    try:
        built = _build(cls, {k: v for k, v in values.items() if k in known}, "", set())
    except ParameterError as err:
        raise ParameterError(unknown + err.problems) from None
    if unknown:
        raise ParameterError(unknown)
    return built
