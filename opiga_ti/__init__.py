"""opiga-ti: a batched Taichi simulator of OPI-GA and bio-inspired baselines for
multi-robot foraging (Sylvester & Gini).

The public API: build a `SimConfig` (`SimConfig.paper(...)` or `in_regime` for the paper
regime), run it with `simulate`, read the tables of the `SimResult`; add a search
strategy by subclassing `Controller` and decorating it with `register_controller`, a
world feature by subclassing `Feature` and decorating it with `register_feature`. Bad
input raises `ConfigError`. Whole experiments run through `opiga_ti.sweep.run`.

The names are imported on first use, so that ``import opiga_ti.figures`` (drawing a run
folder) loads neither Taichi nor the simulator.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from .core.errors import ConfigError
from .core.version import __version__

if TYPE_CHECKING:  # what the lazy names are, for type checkers and the API docs
    from .config.regimes import in_regime
    from .config.sim import SimConfig
    from .controllers import Controller, register_controller
    from .sim.features import Feature, register_feature
    from .sim.simulator import SimResult, simulate

_LAZY = {
    "SimConfig": "opiga_ti.config.sim",
    "Controller": "opiga_ti.controllers",
    "register_controller": "opiga_ti.controllers",
    "Feature": "opiga_ti.sim.features",
    "register_feature": "opiga_ti.sim.features",
    "in_regime": "opiga_ti.config.regimes",
    "SimResult": "opiga_ti.sim.simulator",
    "simulate": "opiga_ti.sim.simulator",
}

__all__ = [
    "ConfigError",
    "Controller",
    "Feature",
    "SimConfig",
    "SimResult",
    "__version__",
    "in_regime",
    "register_controller",
    "register_feature",
    "simulate",
]


def __getattr__(name: str):
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value  # later lookups skip this function
        return value
    if name == "kernels":  # `opiga_ti.kernels` as an attribute, as before it was lazy
        return importlib.import_module("opiga_ti.kernels")
    raise AttributeError(f"module 'opiga_ti' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
