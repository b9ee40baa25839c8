"""Figures and report sections of the paper's future work (section 6): the `traffic`
experiment (cars on the city's streets) and the `fitness` experiment (OPI-GA with a
collective fitness). Each effect is a difference of means with its 95 % Welch interval
(`opiga_ti.analysis.stats.diff_ci`); cells of one experiment share trial seeds."""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..analysis.report import md_table, ordered
from ..analysis.stats import diff_ci
from ..core.labels import colour, title
from ..results.folder import RunData
from ..world import environments
from ..world.environments import title as env_title
from .plots import Skip, bars, new_figure, objects_line
from .registry import figure, report_section

CARS = "layout_cars"
FITNESS = "opiga_fitness"
MODES = ("individual", "collective")
MODE_COLOURS = {"individual": "#d62728", "collective": "#1f77b4"}


def _effect_text(a, b) -> str:
    diff, lo, hi = diff_ci(a, b)
    return f"{diff:+.2f} [{lo:+.2f}, {hi:+.2f}]"


def _table(trials: pd.DataFrame, exp: str, column: str) -> pd.DataFrame:
    if column not in trials:
        raise Skip(f"{exp} trials have no {column} column")
    return trials


def traffic_effects(trials: pd.DataFrame) -> pd.DataFrame:
    """Per algorithm and car count: mean objects collected and collisions per trial, car
    stop time, and the change in collected against the same algorithm without cars."""
    t = _table(trials, "traffic", CARS)
    rows = []
    for alg in ordered(t["algorithm"]):
        d = t[t["algorithm"] == alg]
        none = d[d[CARS] == d[CARS].min()]["collected"].to_numpy(float)
        for cars, g in d.groupby(CARS):
            rows.append(
                {
                    "algorithm": title(alg),
                    "cars": int(cars),
                    "trials": len(g),
                    "collected": g["collected"].mean(),
                    "vs fewest cars": (
                        _effect_text(g["collected"].to_numpy(float), none)
                        if cars != d[CARS].min()
                        else "-"
                    ),
                    "collisions": g["collisions"].mean(),
                    "car stop s per car": (
                        g["car_stop_s"].mean() / cars if cars and "car_stop_s" in g else 0.0
                    ),
                }
            )
    return pd.DataFrame(rows)


@figure("traffic", "fig_traffic.png")
def fig_traffic(data: RunData):
    """Objects collected and collisions against the number of cars, per algorithm."""
    t = _table(data.trials["traffic"], "traffic", CARS)
    algs = ordered(t["algorithm"])
    cars = sorted(t[CARS].unique())
    fig = new_figure(12, 4.6)
    axes = fig.subplots(1, 2)
    for ax, metric in zip(axes, ("collected", "collisions"), strict=True):
        bars(ax, t, CARS, cars, "algorithm", algs, metric, colour, title)
        ax.set_xticklabels([f"{c} cars" for c in cars])
        ax.set_xlabel("cars per trial")
        ax.set_title(f"({'ab'[metric == 'collisions']}) {metric}")
    objects_line(axes[0], t)
    axes[0].legend(fontsize=7, ncol=3, loc="upper left")
    n = t.groupby(["algorithm", CARS]).size()
    fig.suptitle(
        f"Traffic (future work): Urban, {t['population'].iloc[0]} robots, "
        f"{n.min()} trials per bar, {t['duration_s'].max():g} s trials"
    )
    caption = (
        "Cars driving round the city blocks (beyond the paper, its section 6): (a) objects "
        "collected and (b) collisions per trial (a robot touching a car counts as a "
        "collision), per algorithm and number of cars; bars mean ± SD, dots single trials. "
        "Every car count runs the same trial seeds."
    )
    return fig, caption


@report_section("traffic")
def traffic_section(trials: pd.DataFrame) -> str:
    effects = traffic_effects(trials)
    return (
        "## Traffic: cars on the city's streets (future work)\n\n"
        "Mean objects collected and collisions per trial in Urban with cars driving round "
        "the blocks; `vs fewest cars` is the difference in collected from the same "
        "algorithm with the fewest cars, with its 95 % Welch interval; `car stop s per car` "
        "is how long each car stood still, yielding to robots or to the car ahead.\n\n"
        + md_table(effects.round(2))
        + "\n"
    )


def fitness_effects(trials: pd.DataFrame) -> pd.DataFrame:
    """Per environment and population: mean collected with individual and with collective
    fitness, and the collective minus individual difference."""
    t = _table(trials, "fitness", FITNESS)
    rows = []
    rank = {e: k for k, e in enumerate(environments.names())}
    t = t.assign(_rank=t["env"].map(rank).fillna(len(rank)))
    for (_, env, n), g in t.groupby(["_rank", "env", "population"]):
        a = g[g[FITNESS] == "collective"]["collected"].to_numpy(float)
        b = g[g[FITNESS] == "individual"]["collected"].to_numpy(float)
        if len(a) == 0 or len(b) == 0:
            continue
        rows.append(
            {
                "environment": env_title(env),
                "population": int(n),
                "trials": min(len(a), len(b)),
                "individual": b.mean(),
                "collective": a.mean(),
                "collective - individual": _effect_text(a, b),
            }
        )
    if not rows:
        raise Skip("fitness trials hold no environment with both fitness modes")
    return pd.DataFrame(rows)


@figure("fitness", "fig_fitness.png")
def fig_fitness(data: RunData):
    """Objects collected with individual and collective fitness, per environment and
    population."""
    t = _table(data.trials["fitness"], "fitness", FITNESS)
    envs = [e for e in environments.names() if e in set(t["env"])]
    envs += [e for e in dict.fromkeys(t["env"]) if e not in envs]
    fig = new_figure(4.2 * len(envs), 4.2)
    axes = np.atleast_1d(fig.subplots(1, len(envs)))
    modes = [m for m in MODES if m in set(t[FITNESS])]
    for ax, env in zip(axes, envs, strict=True):
        d = t[t["env"] == env]
        pops = sorted(d["population"].unique())
        bars(ax, d, "population", pops, FITNESS, modes, "collected", MODE_COLOURS.get,
             lambda m: f"{m} fitness")  # fmt: skip
        ax.set_xticklabels([f"{p} robots" for p in pops])
        ax.set_title(env_title(env))
        objects_line(ax, d)
    axes[0].legend(fontsize=7, loc="upper left")
    n = t.groupby(["env", "population", FITNESS]).size()
    fig.suptitle(
        f"OPI-GA fitness (future work): {n.min()} trials per bar, "
        f"{t['duration_s'].max():g} s trials"
    )
    caption = (
        "OPI-GA with the paper's individual fitness against a collective one (the team's "
        "mean deliveries in the generation in place of the robot's own; beyond the paper, "
        "its section 6): objects collected per trial; bars mean ± SD, dots single trials. "
        "Both modes run the same trial seeds."
    )
    return fig, caption


@report_section("fitness")
def fitness_section(trials: pd.DataFrame) -> str:
    effects = fitness_effects(trials)
    return (
        "## Fitness: individual against collective (future work)\n\n"
        "Mean objects collected per trial by OPI-GA with the paper's fitness (own "
        "deliveries) and with the collective one (the team's mean deliveries), and their "
        "difference with its 95 % Welch interval.\n\n" + md_table(effects.round(2)) + "\n"
    )
