"""The environment registry: every arena the package can run, by name.

The paper's three (RN, PL, Urban; `opiga_ti.world.arenas`) are registered here. A layout file
(the JSON a sweep writes beside its tables, or one of your own, with the same checks as
a generated layout) becomes an environment with `environment_from_file(path)`, which
the commands offer as `--layout FILE.json`: it is named after the file, and every trial
in it runs on that one layout, whatever the layout seed.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

from ..core.errors import ConfigError
from . import arenas
from .layouts import Layout, LayoutSpec


@dataclass(frozen=True)
class Environment:
    """One environment.

    Attributes:
        name: its name in configs, tables and CLIs.
        title: its name in figures and the report.
        learning_time_s: OPI-GA's default learning time in it (s).
        generate: ``generate(env_seed, spec) -> Layout``.
        paper_figures: the paper's comparison and generalization figure numbers, or None.
        paper_table: the paper's learning-time table number, or None.
        from_file: the layout file it was read from, or None for a generated one.
    """

    name: str
    title: str
    learning_time_s: float
    generate: Callable[[int, LayoutSpec], Layout]
    paper_figures: tuple[int, int] | None = None
    paper_table: int | None = None
    from_file: str | None = None


REGISTRY: dict[str, Environment] = {}


def register_environment(env: Environment) -> Environment:
    """Add `env` under its name; ConfigError if another environment has that name."""
    if not (env.name.replace("-", "_").isidentifier()):
        raise ConfigError(f"environment name must be letters, digits, _ or -, got {env.name!r}")
    if REGISTRY.get(env.name, env) != env:
        raise ConfigError(f"an environment named {env.name!r} is already registered")
    REGISTRY[env.name] = env
    return env


def _paper(name: str, title: str, learning_time_s: float, figures, table) -> Environment:
    def generate(env_seed, spec):
        return arenas.generate(name, env_seed, spec)

    return Environment(name, title, learning_time_s, generate, figures, table)


for _env in (
    _paper("rn", "RN", 20.0, (3, 6), 2),
    _paper("pl", "PL", 30.0, (4, 7), 3),
    _paper("urban", "Urban", 50.0, (5, 8), 4),
):
    register_environment(_env)
PAPER = tuple(REGISTRY)


def names() -> tuple[str, ...]:
    return tuple(REGISTRY)


def get(name: str) -> Environment:
    """The environment `name`; ConfigError listing the choices if unknown."""
    if name not in REGISTRY:
        raise ConfigError(f"unknown environment {name!r}; choose one of {', '.join(REGISTRY)}")
    return REGISTRY[name]


def title(name: str) -> str:
    return REGISTRY[name].title if name in REGISTRY else name


def generate_layout(env: str, env_seed: int, spec: LayoutSpec | None = None) -> Layout:
    """The layout of environment `env` for layout seed `env_seed` and settings `spec`.

    Raises:
        ConfigError: unknown environment, bad seed, or constraints that cannot be met.
    """
    return get(env).generate(env_seed, LayoutSpec() if spec is None else spec)


def environment_from_file(path) -> Environment:
    """Register the layout in `path` (Layout JSON) as an environment named after the file.

    Its learning time is that of the environment the layout came from (its ``env``), or
    RN's. Loading the same file twice gives the same environment.
    """
    path = Path(path)
    layout = Layout.load(path)
    name = path.stem.replace(".", "-")
    source = REGISTRY.get(layout.env)
    layout = replace(layout, env=name)

    def generate(env_seed, spec):
        return layout

    learning = source.learning_time_s if source else REGISTRY["rn"].learning_time_s
    existing = REGISTRY.get(name)
    if existing is not None and existing.from_file == str(path.resolve()):
        return existing
    return register_environment(
        Environment(name, name, learning, generate, from_file=str(path.resolve()))
    )
