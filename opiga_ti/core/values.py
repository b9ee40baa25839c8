"""One strict conversion for every config value, whether it comes from TOML, a CLI flag or Python.

Every config dataclass (`SimConfig` and its sections, `LayoutSpec`, `SweepConfig`) derives
from `Strict`, whose `__post_init__` converts each field to its annotated type:

| annotation    | accepted                                   | refused                          |
| ------------- | ------------------------------------------ | -------------------------------- |
| `int`         | int, numpy integer, in -2**31 .. 2**32 - 1  | bool, float (even 10.0), text    |
| `Seed`        | int, numpy integer, in 0 .. 2**32 - 1      | the same, and negatives          |
| `float`       | int, float, numpy integer or float         | bool, NaN, +-inf, text           |
| `bool`        | bool, numpy bool                           | 0, 1, "true"                     |
| `str`         | str                                        | anything else                    |
| `tuple[T, ...]` | a non-empty list, tuple or 1-D array of T | an empty one, a scalar           |
| a section     | an instance, or a dict of its keys         | unknown keys, anything else      |
| `Sections`    | plugin sections by name (see `merge`)      | a name no plugin registered      |

Values are stored as plain Python types, so `n_robots=np.int64(10)` and `n_robots=10` give
equal configs. A refusal is a `ConfigError` naming the field (`levy.mu must be a finite
number, got nan`).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import numbers
import typing
from pathlib import Path

import numpy as np

from .errors import ConfigError

try:  # Python 3.11+
    import tomllib
except ModuleNotFoundError:  # pragma: no cover
    import tomli as tomllib

SEED_LIMIT = 2**32
Seed = typing.NewType("Seed", int)  # annotation of a seed field: an integer in 0 .. 2**32 - 1

ARCHES = ("cpu", "cuda", "vulkan")  # the Taichi backends a run may name


class Sections:
    """Settings sections of controllers registered from outside the package: an immutable
    mapping of section name -> settings dataclass instance (hashable, like the config)."""

    def __init__(self, items=()):
        self._items = tuple(sorted(dict(items).items()))

    def __contains__(self, name) -> bool:
        return any(k == name for k, _ in self._items)

    def __getitem__(self, name):
        for k, v in self._items:
            if k == name:
                return v
        raise KeyError(name)

    def items(self):
        return self._items

    def __eq__(self, other) -> bool:
        return isinstance(other, Sections) and self._items == other._items

    def __hash__(self) -> int:
        return hash(self._items)

    def __repr__(self) -> str:
        return f"Sections({dict(self._items)!r})"

    def __deepcopy__(self, _memo):
        return self


def convert(name: str, kind, value):
    """`value` as the type `kind` (a field annotation), or ConfigError naming `name`."""
    origin = typing.get_origin(kind)
    if origin is tuple:
        item = typing.get_args(kind)[0]
        if isinstance(value, np.ndarray):
            value = value.tolist() if value.ndim == 1 else value
        if not isinstance(value, (list, tuple)) or not value:
            raise ConfigError(f"{name} must be a non-empty list, got {value!r}")
        return tuple(convert(f"{name}[{k}]", item, v) for k, v in enumerate(value))
    if dataclasses.is_dataclass(kind):
        if isinstance(value, kind):
            return value
        if isinstance(value, dict):
            return merge(kind(), value, prefix=f"{name}.")
        raise ConfigError(f"{name} must be a table of its settings, got {value!r}")
    if kind is Sections:
        if not isinstance(value, Sections):
            raise ConfigError(f"{name} cannot be set: give each plugin's settings as its [section]")
        return value
    if kind is Seed:
        return seed_value(name, value)
    if kind is bool:
        if not isinstance(value, (bool, np.bool_)):
            raise ConfigError(f"{name} must be true or false, got {value!r}")
        return bool(value)
    if kind is int:
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
            raise ConfigError(f"{name} must be an integer, got {value!r}")
        value = int(value)
        if not -(2**31) <= value < SEED_LIMIT:
            raise ConfigError(f"{name} must fit in 32 bits, got {value}")
        return value
    if kind is float:
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
            raise ConfigError(f"{name} must be a number, got {value!r}")
        try:
            value = float(value)
        except OverflowError:
            value = math.inf
        if not math.isfinite(value):
            raise ConfigError(f"{name} must be a finite number, got {value!r}")
        return value
    if kind is str:
        if not isinstance(value, str):
            raise ConfigError(f"{name} must be a string, got {value!r}")
        return str(value)
    raise ConfigError(f"{name} cannot be set from a config")  # pragma: no cover


def seed_value(name: str, value) -> int:
    """A seed: an integer in 0 .. 2**32 - 1."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise ConfigError(f"{name} must be an integer, got {value!r}")
    if not 0 <= int(value) < SEED_LIMIT:
        raise ConfigError(f"{name} must lie in 0 .. 2**32 - 1, got {value}")
    return int(value)


def seed_array(values, n: int) -> np.ndarray:
    """(n,) uint32 trial seeds from a list or array of integers in 0 .. 2**32 - 1."""
    if isinstance(values, np.ndarray) and values.dtype.kind in "iu":
        items = values.tolist()
    elif isinstance(values, (list, tuple, np.ndarray)):
        items = list(values)
    else:
        raise ConfigError(f"seeds must be a list of {n} integers, got {values!r}")
    if len(items) != n or (isinstance(values, np.ndarray) and values.ndim != 1):
        raise ConfigError(f"expected {n} trial seeds, got {np.shape(values)}")
    return np.array([seed_value(f"seeds[{k}]", v) for k, v in enumerate(items)], dtype=np.uint32)


class Strict:
    """Mixin for frozen config dataclasses: converts every field on creation.

    `SECTION` prefixes field names in errors ("robot" gives "robot.radius_m").
    """

    SECTION: typing.ClassVar[str] = ""

    def __post_init__(self):
        prefix = f"{self.SECTION}." if self.SECTION else ""
        for name, hint in _field_hints(type(self)):
            value = convert(f"{prefix}{name}", hint, getattr(self, name))
            object.__setattr__(self, name, value)


@functools.cache
def _field_hints(cls) -> tuple:
    """((field name, resolved type hint), ...) of a `Strict` dataclass, resolved once per
    class: `typing.get_type_hints` evaluates every annotation string on each call, which
    made building a config cost about 0.7 ms."""
    hints = typing.get_type_hints(cls)
    return tuple((f.name, hints[f.name]) for f in dataclasses.fields(cls))


def merge(base, overrides: dict, prefix: str = ""):
    """A copy of dataclass `base` with `overrides` (nested dicts for sections) applied.

    Raises:
        ConfigError: an unknown key, a section given a scalar, or a value the strict
            conversion refuses.
    """
    if not isinstance(overrides, dict):
        raise ConfigError(f"{prefix.rstrip('.') or 'config'} must be a table")
    names = {f.name for f in dataclasses.fields(base)}
    changes, plugins = {}, {}
    for key, value in overrides.items():
        full = f"{prefix}{key}"
        extra = getattr(base, "extra_section", None)
        if key not in names and extra is not None and extra(key) is not None:
            # A plugin controller's section: kept in `plugins`, checked by its class.
            current = base.plugins[key] if key in base.plugins else extra(key)()
            plugins[key] = merge(current, value, prefix=f"{full}.")
            continue
        if key not in names:
            raise ConfigError(f"unknown config key {full!r}")
        current = getattr(base, key)
        if dataclasses.is_dataclass(current):
            changes[key] = merge(current, value, prefix=f"{full}.")
        else:
            changes[key] = value
    if plugins:
        changes["plugins"] = Sections({**dict(base.plugins.items()), **plugins})
    return dataclasses.replace(base, **changes)


def read_toml(path, what: str, missing_hint: str = "") -> dict:
    """The tables of a TOML file; ConfigError naming it as `what` ("config file", ...)
    if it is missing (with `missing_hint` appended), unreadable or not valid TOML."""
    try:
        return tomllib.loads(Path(path).read_text())
    except FileNotFoundError:
        raise ConfigError(f"{what} {path} not found{missing_hint}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{what} {path} cannot be read: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{what} {path} is not valid TOML: {exc}") from None


def steps(seconds: float, dt_s: float) -> int:
    """Whole time steps in a duration (at least one)."""
    return max(1, int(round(seconds / dt_s)))
