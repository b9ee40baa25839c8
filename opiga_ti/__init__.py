"""opiga-ti: a batched Taichi simulator of OPI-GA and bio-inspired baselines for
multi-robot foraging (Sylvester & Gini).

The public API: build a `SimConfig` (`SimConfig.paper(...)` or `in_regime` for the paper
regime), run it with `simulate`, read the tables of the `SimResult`; add a search
strategy by subclassing `Controller` and decorating it with `register_controller`. Bad
input raises `ConfigError`. Whole experiments run through `opiga_ti.sweep.run`.
"""

from .config.regimes import in_regime
from .config.sim import SimConfig
from .controllers import Controller, register_controller
from .core.errors import ConfigError
from .core.version import __version__
from .sim.simulator import SimResult, simulate

__all__ = [
    "ConfigError",
    "Controller",
    "SimConfig",
    "SimResult",
    "__version__",
    "in_regime",
    "register_controller",
    "simulate",
]
