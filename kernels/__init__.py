"""Taichi code only: fields, device functions and kernels of the foraging world."""

from . import codes, traffic
from .backend import ARCHES, ArchUnavailable, current_arch, init
from .world import DETECTION_STATE, SpatialCapacity, TrafficCapacity, World

__all__ = [
    "ARCHES",
    "ArchUnavailable",
    "DETECTION_STATE",
    "SpatialCapacity",
    "TrafficCapacity",
    "World",
    "codes",
    "current_arch",
    "init",
    "traffic",
]
