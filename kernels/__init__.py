"""Taichi code only: fields, device functions and kernels of the foraging world."""

from . import codes, traffic
from .backend import ARCHES, ArchUnavailable, current_arch, init
from .world import SpatialCapacity, TrafficCapacity, World

__all__ = [
    "ARCHES",
    "ArchUnavailable",
    "SpatialCapacity",
    "TrafficCapacity",
    "World",
    "codes",
    "current_arch",
    "init",
    "traffic",
]
