"""Catalogue entry of ThrustAllocator.fmu: from its interface and parameters."""

from __future__ import annotations

from ..interfaces import ALLOCATOR
from ..numerics.allocation import AllocatorParams
from .common import FmuSpec, catalogue_entry

__all__ = ["allocator"]


def allocator() -> FmuSpec:
    """The thrust allocator: pseudo-inverse allocation, TUL, saturation options."""
    return catalogue_entry(
        "ThrustAllocator", "allocator", "thrust_allocator", ALLOCATOR, AllocatorParams
    )
