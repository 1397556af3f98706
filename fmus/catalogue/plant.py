"""Catalogue entry of VerenikiPlant.fmu: from its interface and parameters."""

from __future__ import annotations

from ..interfaces import PLANT
from ..numerics.plant import PlantParams
from .common import FmuSpec, catalogue_entry

__all__ = ["plant"]


def plant() -> FmuSpec:
    """The plant: the platform, its jets and its sea."""
    return catalogue_entry("VerenikiPlant", "plant", "vereniki_plant", PLANT, PlantParams)
