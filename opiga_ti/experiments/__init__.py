"""Experiments: the spec and registry (`spec`), the built-in grids (`builtin`, imported
here so that the registry is full), chunks, run folders, the model-family study, Dask."""

from . import builtin, model_family  # noqa: F401  (they fill the registry, in this order)
from .spec import (
    REGISTRY,
    Cell,
    Experiment,
    ExperimentSpec,
    Grid,
    SweepConfig,
    default_experiments,
    register_experiment,
)

__all__ = [
    "REGISTRY",
    "Cell",
    "Experiment",
    "ExperimentSpec",
    "Grid",
    "SweepConfig",
    "default_experiments",
    "register_experiment",
]
