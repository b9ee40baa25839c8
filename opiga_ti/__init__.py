"""opiga-ti: a batched Taichi simulator of OPI-GA and bio-inspired baselines for
multi-robot foraging (Sylvester & Gini)."""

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
