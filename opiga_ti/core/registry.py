"""The checks every registry of classes makes (controllers, world features, config
sections): a lowercase identifier for a name, and a name taken only by its own class."""

from __future__ import annotations

from .errors import ConfigError


def check_name(name, what: str) -> None:
    """ConfigError unless `name` is a lowercase identifier ("<what> name must be ...")."""
    if not (isinstance(name, str) and name.isidentifier() and name == name.lower()):
        raise ConfigError(f"{what} name must be a lowercase identifier, got {name!r}")


def check_free(registry: dict, name: str, cls: type, taken: str) -> None:
    """ConfigError(`taken`) if `registry` holds another class under `name`. The same class
    defined again (a notebook cell run twice, a plugin reloaded) may replace it."""
    known = registry.get(name, cls)
    if (known.__module__, known.__qualname__) != (cls.__module__, cls.__qualname__):
        raise ConfigError(taken)
