"""Taichi code only: fields, device functions and kernels of the foraging world."""

from . import codes
from .backend import ARCHES, ArchUnavailable, current_arch, init
from .world import SpatialCapacity, World

__all__ = [
    "ARCHES",
    "ArchUnavailable",
    "SpatialCapacity",
    "World",
    "codes",
    "current_arch",
    "init",
]
