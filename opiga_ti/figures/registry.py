"""Which figures and report section each experiment has, by experiment name.

A figure function takes the run's `RunData` (and, for a figure drawn per environment,
the environment's name) and returns ``(Figure, caption)``; it raises `plots.Skip` when
the run lacks what it needs. A report section takes the experiment's trials table (or,
with ``run=True``, the `RunData`) and returns markdown. The package's figure modules
register theirs with the decorators below; an experiment from outside the package does
the same in its own module, imported before the figures are drawn.
"""

from __future__ import annotations

from collections.abc import Callable

from ..results.folder import PAPER_EXPERIMENTS
from ..world import environments

PER_ENV = "per env"  # a figure drawn once per environment the experiment ran
FIGURES: dict[str, list[tuple[str, Callable]]] = {}  # experiment -> [(file or PER_ENV, fn)]
SECTIONS: dict[str, tuple[Callable, bool]] = {}  # experiment -> (fn, it takes the RunData)


def figure(experiment: str, file: str = PER_ENV):
    """Decorator: `fn` draws `file` (a PNG name, or `PER_ENV`) of `experiment`."""

    def register(fn: Callable) -> Callable:
        entries = FIGURES.setdefault(experiment, [])
        entries[:] = [(f, g) for f, g in entries if f != file] + [(file, fn)]
        return fn

    return register


def report_section(experiment: str, run: bool = False):
    """Decorator: `fn` writes `experiment`'s section of ``report.md`` (from its trials
    table, or from the `RunData` with `run`)."""

    def register(fn: Callable) -> Callable:
        SECTIONS[experiment] = (fn, run)
        return fn

    return register


def in_order(experiments) -> list[str]:
    """`experiments` with the paper's five first (in the paper's order), then the others in
    the order they registered: the order of the figures and sections of a report."""
    experiments = list(experiments)
    paper = [e for e in PAPER_EXPERIMENTS if e in experiments]
    return paper + [e for e in experiments if e not in paper]


def env_figure(kind: str, env: str) -> tuple[str, str]:
    """(file name, figure label) of the `kind` ("comparison" or "generalization") figure
    of an environment: the paper's number for its three, else a name of its own."""
    nums = environments.get(env).paper_figures if env in environments.names() else None
    if nums is None:
        return f"fig_{kind}_{env}.png", kind.capitalize()
    n = nums[kind == "generalization"]
    return (
        f"fig0{n}_{env}.png" if kind == "comparison" else f"fig0{n}_{kind}_{env}.png"
    ), f"Fig. {n}"


def figure_list(data):
    """(file name, experiment, function, *args) of every registered figure of the
    experiments `data` holds, the per-environment ones expanded over the environments
    run (the known ones in registry order, then the others), experiments `in_order`."""
    for exp in in_order(FIGURES):
        if exp not in data.trials:
            continue
        for name, fn in FIGURES[exp]:
            if name == PER_ENV:
                ran = list(data.trials[exp]["env"].unique())
                known = [e for e in environments.names() if e in ran]
                for env in known + [e for e in ran if e not in known]:
                    yield env_figure(exp, env)[0], exp, fn, env
            else:
                yield name, exp, fn


def products(name: str, envs=environments.PAPER) -> list[str]:
    """The files experiment `name`'s figures write (per-environment ones for `envs`)."""
    out = []
    for file, _ in FIGURES.get(name, ()):
        out += [env_figure(name, e)[0] for e in envs] if file == PER_ENV else [file]
    return out + (["tables/learning_time_*.csv"] if name == "learning-time" else [])
