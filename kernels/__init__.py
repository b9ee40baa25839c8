"""Taichi code only: fields, device functions and kernels of the foraging world."""

from . import codes, nests, traffic
from .backend import ARCHES, ArchUnavailable, current_arch, init
from .feature import KernelFeature
from .nests import NESTS
from .traffic import TRAFFIC, TrafficCapacity
from .work import WORK_NAMES
from .world import DETECTION_STATE, SpatialCapacity, World

__all__ = [
    "ARCHES",
    "ArchUnavailable",
    "DETECTION_STATE",
    "KernelFeature",
    "NESTS",
    "SpatialCapacity",
    "TRAFFIC",
    "TrafficCapacity",
    "WORK_NAMES",
    "World",
    "codes",
    "current_arch",
    "init",
    "nests",
    "traffic",
]
