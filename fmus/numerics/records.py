"""A fast :func:`dataclasses.replace` for the frozen records the numerics carry between steps."""

from __future__ import annotations

from typing import Any, TypeVar

__all__ = ["evolve"]

RecordT = TypeVar("RecordT")


def evolve(record: RecordT, **changes: Any) -> RecordT:
    """A copy of the frozen dataclass ``record`` with the fields ``changes`` replaced.

    :func:`dataclasses.replace` without re-running ``__init__`` (≈ 1 µs instead of ≈ 6: the
    plant and the controllers renew their state several times a step). Only for records whose
    ``__init__`` just stores its fields (no ``__post_init__``, no ``init=False`` field); the
    record is never changed. An unknown field name is a :class:`TypeError`, as for ``replace``.
    """
    fields = record.__dict__
    if not changes.keys() <= fields.keys():
        unknown = sorted(set(changes) - set(fields))
        raise TypeError(f"{type(record).__name__} has no field(s) {', '.join(unknown)}")
    new = object.__new__(type(record))
    new.__dict__.update(fields)
    new.__dict__.update(changes)
    return new
