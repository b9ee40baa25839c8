"""The controller registry: algorithm name -> class."""

from .base import Controller
from .cells import LearningAutomataSearch, Scaam
from .opiga import OpiGA
from .walks import CorrelatedRandomWalk, LevyWalk

REGISTRY: dict[str, type[Controller]] = {
    cls.name: cls for cls in (OpiGA, CorrelatedRandomWalk, LevyWalk, LearningAutomataSearch, Scaam)
}

__all__ = ["REGISTRY", "Controller"]
