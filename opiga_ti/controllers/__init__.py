"""The controller registry: every search algorithm the package can run, by name.

The five of the paper are registered here; one from outside the package is added by
`register_controller(cls)` (in a module given to `--plugin path/to/module.py`, or in an
installed package that names its class in the entry-point group `opiga_ti.controllers`).
Every list of algorithms, title and colour in the package comes from here.
"""

from __future__ import annotations

import importlib
import importlib.metadata
from pathlib import Path

from ..core import labels
from ..core.errors import ConfigError
from ..core.plugins import load_plugin
from ..core.registry import check_free, check_name
from ..kernels.controller import KernelController
from .base import Controller
from .las import LearningAutomataSearch
from .opiga import OpiGA
from .scaam import Scaam
from .walks import CorrelatedRandomWalk, LevyWalk

ENTRY_POINTS = "opiga_ti.controllers"
REGISTRY: dict[str, type[Controller]] = {}
_installed_loaded = False


def register_controller(cls: type[Controller]) -> type[Controller]:
    """Add a Controller subclass under `cls.name` (usable as a class decorator).

    Once registered, the name works wherever an algorithm is named: `SimConfig(algorithm=...)`,
    the sweep's `[sweep] algorithms`, the bench and render commands, figures and report
    (with `cls.title` and `cls.colour`); `cls.settings` becomes the config section
    `[cls.name]`.

    Args:
        cls: the `Controller` subclass; its `name` a lowercase identifier, its `kernel` a
            `KernelController`.
    Returns:
        `cls` itself, so the function can decorate the class.
    Raises:
        ConfigError: not a Controller, a name that is not a lowercase identifier, a
            name already registered to another class (the same class defined again,
            as by a notebook cell run twice, replaces it), or a kernel that is not a
            `KernelController`.
    """
    if not (isinstance(cls, type) and issubclass(cls, Controller)):
        raise ConfigError(f"register_controller takes a Controller subclass, got {cls!r}")
    name = cls.name
    check_name(name, "controller")
    check_free(REGISTRY, name, cls, f"a controller named {name!r} is already registered")
    if not isinstance(cls.kernel, KernelController):
        raise ConfigError(f"controller {name!r}: kernel must be a KernelController")
    REGISTRY[name] = cls
    labels.add(name, cls.title, cls.colour)
    return cls


for _cls in (OpiGA, CorrelatedRandomWalk, LevyWalk, LearningAutomataSearch, Scaam):
    register_controller(_cls)
BUILT_IN = tuple(REGISTRY)


def _load_installed() -> None:
    """Register the controllers of installed packages (entry-point group), once."""
    global _installed_loaded
    if _installed_loaded:
        return
    _installed_loaded = True
    for ep in importlib.metadata.entry_points(group=ENTRY_POINTS):
        register_controller(ep.load())


def names() -> tuple[str, ...]:
    """Every registered algorithm: the paper's five first, then plugins in order."""
    _load_installed()
    return tuple(REGISTRY)


def get(name: str) -> type[Controller]:
    """The controller class of `name`; ConfigError listing the choices if unknown."""
    if name not in names():
        raise ConfigError(f"unknown algorithm {name!r}; choose one of {', '.join(names())}")
    return REGISTRY[name]


title = labels.title  # the algorithm's name in figures and the report
colour = labels.colour  # its colour in figures


def load_plugins(specs) -> list[str]:
    """Import each plugin (a .py path or a module name); returns them as recorded in a
    run's manifest (paths made absolute)."""
    recorded = []
    for spec in specs:
        load_plugin(spec)
        recorded.append(str(Path(spec).resolve()) if spec.endswith(".py") else spec)
    return recorded


__all__ = [
    "BUILT_IN",
    "REGISTRY",
    "Controller",
    "colour",
    "get",
    "load_plugin",
    "load_plugins",
    "names",
    "register_controller",
    "title",
]
