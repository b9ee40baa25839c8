"""opiga-ti: a batched Taichi simulator of OPI-GA and bio-inspired baselines for
multi-robot foraging (Sylvester & Gini).

The public API: build a `SimConfig` (`SimConfig.paper(...)` or `in_regime` for the paper
regime), run it with `simulate`, read the tables of the `SimResult`; add a search
strategy by subclassing `Controller` and decorating it with `register_controller`. Bad
input raises `ConfigError`. Whole experiments run through `opiga_ti.sweep.run`.
"""

__version__ = "0.1.0"

from .config import SimConfig  # noqa: E402
from .controllers import Controller, register_controller  # noqa: E402
from .errors import ConfigError  # noqa: E402
from .regimes import in_regime  # noqa: E402
from .simulator import SimResult, simulate  # noqa: E402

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
