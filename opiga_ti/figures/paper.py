"""The paper's figures (Figs. 1-13 and Tables 2-4 as a figure) from a run's tables.

Every comparison shows ``collected`` (the paper's metric) and ``time_to_half_s`` (lower is
better). Generation records hold the genes and PMF in effect during a generation and are
plotted at the generation's end time.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pandas as pd

from ..analysis.report import ordered
from ..analysis.stats import METRIC_TITLES, METRICS, learning_time_table, metric_values
from ..core.labels import colour, title
from ..results.folder import RunData
from ..world import environments
from ..world.environments import title as env_title
from ..world.layouts import Layout
from .arena import draw_layout, save_layouts_png
from .plots import Skip, bars, n_text, new_figure, objects_line, robot_colour
from .registry import env_figure, figure

GENES = ("speed", "reward", "penalty", "threshold")


STRATEGIES = (("pmf_forward", "forward"), ("pmf_circular", "circular"), ("pmf_correlated", "CRW"))


TRIAL_KEYS = ["phase", "env", "env_seed", "algorithm", "population", "learning_time_s", "trial"]


def _pick_trials(trials: pd.DataFrame) -> pd.DataFrame:
    """Trials sorted by collected then time_to_half (both as 'worse first'), then trial index."""
    d = trials.assign(_t=metric_values(trials, "time_to_half_s"))
    return d.sort_values(["collected", "_t", "trial"], ascending=[True, False, True])


def _trace(data: RunData, exp: str, row) -> pd.DataFrame:
    g = data.generations.get(exp)
    if g is None or g.empty:
        raise Skip(f"{exp} has no generations.parquet")
    sel = np.logical_and.reduce([g[k] == row[k] for k in TRIAL_KEYS])
    tr = g[sel].sort_values(["generation", "robot"])
    if tr.empty:
        raise Skip(f"{exp}: no generation records for trial {row['trial']}")
    return tr


def _median_trial(data: RunData, population: int):
    t = data.trials["behaviour"]
    t = t[(t["population"] == population) & (t["algorithm"] == "opiga")]
    if t.empty:
        raise Skip(f"behaviour has no OPI-GA trials at population {population}")
    order = _pick_trials(t)
    row = order.iloc[(len(order) - 1) // 2]
    note = (
        f"{env_title(row['env'])} env seed {row['env_seed']}, population {population}, trial "
        f"{row['trial']} (collected {row['collected']} of {row['objects']}, {_half_text(row)}): "
        "the median by collected (then time to half) of "
        f"{len(order)} trials"
    )
    tr = _trace(data, "behaviour", row)
    times = np.sort(tr["time_s"].unique())
    stub = len(times) > 1 and times[-1] - times[-2] < 0.25 * float(row["learning_time_s"])
    if stub and not tr.loc[tr["time_s"] == times[-1], "complete"].any():
        tr = tr[tr["time_s"] < times[-1]]  # a last generation of a few steps only adds a jump
        note += f"; the last {times[-1] - times[-2]:.2f}-s generation stub is not drawn"
    return row, tr, note


def _per_generation(tr: pd.DataFrame, col: str) -> pd.Series:
    return tr.groupby("time_s")[col].sum()


def _stairs(ax, s: pd.Series, **kw):
    """A per-generation sum drawn over its generation, from the previous end (or 0) to its end."""
    ax.stairs(s.to_numpy(dtype=float), np.r_[0.0, s.index.to_numpy(dtype=float)], **kw)


def _encounter_panel(ax, tr: pd.DataFrame, title: str):
    _stairs(ax, _per_generation(tr, "encounters_fitter"), fill=True, color="C3", alpha=0.7,
            label="with a fitter robot")  # fmt: skip
    _stairs(ax, _per_generation(tr, "encounters"), color="0.25", lw=1.5, label="all encounters")
    ax.set(title=title, xlabel="time (s)", ylabel="encounters per generation (sum over robots)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)


def _half_text(row) -> str:
    t = row["time_to_half_s"]
    return "never half delivered" if pd.isna(t) else f"time to half {t:.1f} s"


def _gene_max(data: RunData) -> dict[str, float]:
    m = data.manifests.get("behaviour", {})
    cfg = m.get("resolved_config", {}).get("sim", {}).get("opiga", {})
    default = {"speed": 10.0, "reward": 30.0, "penalty": 5.0, "threshold": 5.0}
    return {g: float(cfg.get(f"{g}_max", default[g])) for g in GENES}


@figure("learning-time", "fig_t2-4_learning_time.png")
def fig_learning(data: RunData):
    """Tables 2-4 as a figure: mean ± SD per learning time, and time to half."""
    t = data.trials["learning-time"]
    fig = new_figure(12, 6.5)
    axes = fig.subplots(2, 3, squeeze=False)
    for k, env in enumerate(environments.PAPER):
        d = t[t["env"] == env]
        table = learning_time_table(t, env)
        for r, metric in enumerate(METRICS):
            ax = axes[r, k]
            if table.empty:
                ax.set_axis_off()
                continue
            stat = d.groupby("learning_time_s").apply(lambda g, m=metric: metric_values(g, m))
            lt = stat.index.to_numpy(dtype=float)
            mean = np.array([v.mean() for v in stat])
            sd = np.array([v.std(ddof=1) if v.size > 1 else 0.0 for v in stat])
            ax.errorbar(lt, mean, sd, marker="o", capsize=3, label="mean ± SD")
            best = lt[np.argmax(mean)] if r == 0 else lt[np.argmin(mean)]
            ax.plot(best, mean[lt == best][0], "*", ms=14, c="gold", mec="k", label="best mean")
            if metric == "collected":
                objects_line(ax, d)
            ax.set_title(f"{env_title(env)}: {METRIC_TITLES[metric]}")
            ax.set_xlabel("learning time (s)")
            ax.set_ylabel(METRIC_TITLES[metric])
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
    n = t.groupby(["env", "learning_time_s"]).size()
    fig.suptitle(f"Tables 2-4: OPI-GA learning time ({n_text(n)} trials per point)")
    caption = (
        "Tables 2-4: OPI-GA objects collected (top) and time until half of the objects were "
        "delivered (bottom) per learning time, mean ± SD; the star marks the best mean."
    )
    return fig, caption


@figure("comparison")
def fig_comparison(data: RunData, env: str):
    """Figs. 3-5: collections per algorithm and population, and time to half."""
    t = data.trials["comparison"]
    d = t[t["env"] == env]
    if d.empty:
        raise Skip(f"comparison has no {env} trials")
    pops = sorted(d["population"].unique())
    algs = ordered(d["algorithm"])
    fig = new_figure(12, 4.6)
    axes = fig.subplots(1, 2)
    for ax, metric in zip(axes, METRICS, strict=True):
        bars(ax, d, "population", pops, "algorithm", algs, metric, colour, title)
        ax.set_xticklabels([f"{p} robots" for p in pops])
        ax.set_xlabel("population")
        ax.set_title(f"({'ab'[list(METRICS).index(metric)]}) {METRIC_TITLES[metric]}")
    objects_line(axes[0], d)
    axes[0].legend(fontsize=7, ncol=3, loc="upper left")
    n = d.groupby(["algorithm", "population"]).size()
    fig.suptitle(
        f"{env_figure('comparison', env)[1]}: {env_title(env)} collection statistics "
        f"({n_text(n)} trials per bar, {d['duration_s'].max():g} s trials)"
    )
    caption = (
        f"{env_title(env)}: (a) objects collected and (b) time until half of the objects were "
        "delivered, per algorithm and population; bars mean ± SD, dots single trials (a trial "
        "that never delivered half is counted at its duration)."
    )
    return fig, caption


@figure("generalization")
def fig_generalization(data: RunData, env: str):
    """Figs. 6-8: per algorithm, seed 11 vs seed 15 side by side."""
    t = data.trials["generalization"]
    d = t[t["env"] == env]
    if d.empty:
        raise Skip(f"generalization has no {env} trials")
    algs = ordered(d["algorithm"])
    seeds = sorted(d["env_seed"].unique())
    shade = dict(zip(seeds, ("#7f9fbf", "#e0803c", "#6aa36a"), strict=False))
    fig = new_figure(12, 4.6)
    axes = fig.subplots(1, 2)
    for ax, metric in zip(axes, METRICS, strict=True):
        bars(ax, d, "algorithm", algs, "env_seed", seeds, metric, shade.get,
              lambda s: f"seed {s}")  # fmt: skip
        ax.set_xticklabels([title(a) for a in algs])
        ax.set_xlabel("algorithm")
        ax.set_title(f"({'ab'[list(METRICS).index(metric)]}) {METRIC_TITLES[metric]}")
    objects_line(axes[0], d, "env_seed", shade.get)
    axes[0].legend(fontsize=7, ncol=2, loc="lower right")
    pop = ", ".join(str(p) for p in sorted(d["population"].unique()))
    fig.suptitle(
        f"{env_figure('generalization', env)[1]}: {env_title(env)} generalization, "
        f"population {pop}: "
        f"seed {seeds[0]} vs {seeds[-1]}"
    )
    caption = (
        f"{env_title(env)} generalization: each algorithm on the seed-{seeds[0]} layout, then "
        f"carrying its state to seed {seeds[-1]}; bars mean ± SD, dots single trials."
    )
    counts = d.groupby("env_seed")["objects"].max()
    if counts.nunique() > 1:
        caption += (
            f" The seeds' layouts hold {' and '.join(map(str, counts))} objects, so neither "
            "metric compares directly across seeds."
        )
    return fig, caption


@figure("behaviour", "fig02_genes.png")
def fig_genes(data: RunData):
    """Fig. 2: per-robot gene trajectories of the median population-15 behaviour trial."""
    _row, tr, note = _median_trial(data, 15)
    fig = new_figure(11, 6.5)
    axes = fig.subplots(2, 2, sharex=True).ravel()
    robots = sorted(tr["robot"].unique())
    for ax, gene, top in zip(axes, GENES, _gene_max(data).values(), strict=True):
        for i, (r, g) in enumerate(tr.groupby("robot")):
            c = robot_colour(i, len(robots))
            ax.plot(g["time_s"], g[f"gene_{gene}"], marker=".", lw=1, c=c, label=f"robot {r}")
        ax.set_ylim(-0.03 * top, 1.03 * top)
        ax.set_title(f"{gene} gene (range 0-{top:g})")
        ax.set_ylabel(f"{gene} gene value")
        ax.set_xlabel("time (s)" if ax in axes[2:] else "")
        ax.grid(alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=min(8, len(robots)), fontsize=7)
    fig.suptitle("Fig. 2: genes per robot over time (value in effect during each generation)")
    return fig, f"Fig. 2: gene trajectories per robot; {note}."


@figure("behaviour", "fig09_behaviour.png")
def fig_behaviour(data: RunData):
    """Fig. 9: (a) strategy PMF per robot over time, (b) gene means ± SD over robots."""
    _row, tr, note = _median_trial(data, 10)
    fig = new_figure(12, 4.8)
    ax_a, ax_b = fig.subplots(1, 2)
    for k, (col, name) in enumerate(STRATEGIES):
        for _, g in tr.groupby("robot"):
            ax_a.plot(g["time_s"], g[col], c=f"C{k}", lw=0.6, alpha=0.3)
        mean = tr.groupby("time_s")[col].mean()
        ax_a.plot(mean.index, mean.values, c=f"C{k}", lw=2.5, marker="o", label=f"{name} (mean)")
    ax_a.plot([], [], c="0.4", lw=0.6, label="single robots")
    ax_a.set(title="(a) strategy probabilities", xlabel="time (s)", ylabel="probability")
    ax_a.set_ylim(-0.02, 1.02)
    for k, (gene, top) in enumerate(_gene_max(data).items()):
        v = tr.assign(v=tr[f"gene_{gene}"] / top).groupby("time_s")["v"]
        m, s = v.mean(), v.std(ddof=1).fillna(0.0)
        ax_b.plot(m.index, m.values, marker="o", c=f"C{k + 3}", label=f"{gene} / {top:g}")
        ax_b.fill_between(m.index, m - s, m + s, color=f"C{k + 3}", alpha=0.2, lw=0)
    ax_b.set(title="(b) parameter progression: mean ± SD over robots", xlabel="time (s)")
    ax_b.set_ylabel("gene value / gene maximum")
    for ax in (ax_a, ax_b):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("Fig. 9: behaviour and parameter changes (population 10)")
    return fig, f"Fig. 9: strategy PMF and gene progression; {note}."


@figure("behaviour", "fig10_encounters_paths.png")
def fig_paths(data: RunData):
    """Fig. 10: (a) fitter encounters per generation, (b) generation-end positions per robot."""
    row, tr, note = _median_trial(data, 10)
    fig = new_figure(12, 5.2)
    ax_a, ax_b = fig.subplots(1, 2, width_ratios=[1, 1.1])
    _encounter_panel(ax_a, tr, "(a) encounters per generation")
    layout = data.layout(row["env"], row["env_seed"])
    if layout is not None:
        draw_layout(layout, ax_b)
    else:
        side = float(row["arena_side_m"])
        ax_b.set(xlim=(0, side), ylim=(0, side), aspect="equal", xlabel="x (m)", ylabel="y (m)")
    n = tr["robot"].nunique()
    for i, (r, g) in enumerate(tr.groupby("robot")):
        c = robot_colour(i, n)
        ax_b.plot(g["x"], g["y"], "-o", ms=2.5, lw=0.8, c=c, label=f"robot {r}")
    ax_b.legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.01, 1))
    ax_b.set_title("(b) position at each generation end, per robot")
    fig.suptitle(f"Fig. 10: navigational and social information ({env_title(row['env'])})")
    caption = f"Fig. 10: (a) encounters per generation, (b) robot paths; {note}. Objects are "
    return fig, caption + "drawn at their initial positions."


def _good_bad(data: RunData):
    t = data.trials["encounters"]
    if t.empty:
        raise Skip("encounters has no trials")
    order = _pick_trials(t)
    picks = []
    for label, row in (("good", order.iloc[-1]), ("bad", order.iloc[0])):
        desc = (
            f"{label} trial {row['trial']} (collected {row['collected']} of {row['objects']}, "
            f"{_half_text(row)})"
        )
        picks.append((row, _trace(data, "encounters", row), desc))
    return picks, len(order)


def _collected_curve(ax, row, tr, colour, label) -> float:
    """Cumulative deliveries at generation ends and the trial's checkpoints; returns the time
    (s) of the first generation end with every object delivered (the duration if never)."""
    total = _per_generation(tr, "collected")
    cps = sorted(int(c[13:-1]) for c in row.index if c.startswith("collected_by_"))
    cps = pd.Series({c: row[f"collected_by_{c}s"] for c in cps}, dtype=float).dropna()
    both = pd.concat([pd.Series({0.0: 0.0}), total, cps]).groupby(level=0).max()
    ax.plot(both.index, both.values, "-", c=colour, lw=1.2)
    ax.plot(total.index, total.values, "o", c=colour, ms=4, label=label)
    ax.plot(cps.index, cps.values, "s", c=colour, mfc="none", ms=7)
    full = total.index[total.to_numpy() >= row["objects"]]
    return float(full[0]) if len(full) else float(row["duration_s"])


def _zoom(axes, t_full: float, duration: float) -> str:
    """Limit the time axes to twice the time all objects were in; returns a title suffix."""
    right = min(duration, 2 * t_full)
    if right >= duration:
        return ""
    for ax in axes:
        ax.set_xlim(-0.02 * right, right)
    return f" (first {right:g} s of {duration:g} s shown)"


@figure("encounters", "fig11_encounters_good.png")
def fig_encounter_stats(data: RunData):
    """Fig. 11: encounters and fitter encounters per generation of the good trial."""
    ((row, tr, desc), _), n = _good_bad(data)
    fig = new_figure(12, 4.6)
    ax_a, ax_b = fig.subplots(1, 2)
    _encounter_panel(ax_a, tr, "(a) encounters per generation")
    grid = tr.pivot(index="robot", columns="time_s", values="encounters_fitter")
    edges = np.r_[0, grid.columns.to_numpy(dtype=float)]
    mesh = ax_b.pcolormesh(edges, np.arange(len(grid) + 1) - 0.5, grid.to_numpy(), cmap="viridis")
    fig.colorbar(mesh, ax=ax_b, label="fitter encounters in the generation")
    ax_b.set(title="(b) fitter encounters per robot", xlabel="time (s)", ylabel="robot")
    fig.suptitle(f"Fig. 11: encounter statistics, RN {row['arena_side_m']:g} m arena - good trial")
    return fig, f"Fig. 11: encounters of the {desc}, best by collected (then time to half) of {n}."


@figure("encounters", "fig12_collections_good.png")
def fig_collections(data: RunData):
    """Fig. 12: cumulative deliveries over time (sum over robots) of the good trial."""
    ((row, tr, desc), _), n = _good_bad(data)
    fig = new_figure(12, 4.6)
    ax_a, ax_b = fig.subplots(1, 2)
    t_full = _collected_curve(ax_a, row, tr, "C0", "sum over robots at generation ends")
    ax_a.plot([], [], "s", c="C0", mfc="none", label="trial checkpoints (collected_by_*)")
    if pd.notna(row["time_to_half_s"]):
        ax_a.plot(row["time_to_half_s"], row["objects"] / 2, "*", ms=12, c="gold", mec="k",
                  label="half of the objects")  # fmt: skip
    ax_a.axhline(row["objects"], ls="--", c="0.3", lw=0.8, label=f"all {row['objects']}")
    ax_a.set(title="(a) whole swarm", xlabel="time (s)", ylabel="objects delivered (cumulative)")
    ax_a.legend(fontsize=7, loc="lower right")
    n_robots = tr["robot"].nunique()
    for i, (r, g) in enumerate(tr.groupby("robot")):
        c = robot_colour(i, n_robots)
        ax_b.plot(np.r_[0, g["time_s"]], np.r_[0, g["collected"]], lw=1, c=c, label=r)
    ax_b.set(title="(b) per robot", xlabel="time (s)", ylabel="objects delivered (cumulative)")
    ax_b.legend(fontsize=6, ncol=2, title="robot", title_fontsize=7, loc="upper left")
    for ax in (ax_a, ax_b):
        ax.grid(alpha=0.3)
    zoom = _zoom((ax_a, ax_b), t_full, float(row["duration_s"]))
    fig.suptitle(f"Fig. 12: collections, RN {row['arena_side_m']:g} m arena, good trial{zoom}")
    return fig, f"Fig. 12: deliveries over time of the {desc}, best of {n}."


@figure("encounters", "fig13_good_bad.png")
def fig_good_bad(data: RunData):
    """Fig. 13: fitter encounters per generation and deliveries, good vs bad trial."""
    picks, n = _good_bad(data)
    fig = new_figure(12, 4.6)
    ax_a, ax_b = fig.subplots(1, 2)
    t_full = []
    for (row, tr, desc), c in zip(picks, ("C2", "C3"), strict=True):
        fit = _per_generation(tr, "encounters_fitter")
        _stairs(ax_a, fit, color=c, lw=2, label=desc.split(" (")[0])
        t_full.append(_collected_curve(ax_b, row, tr, c, desc))
    ax_a.set(title="(a) encounters with fitter robots", xlabel="time (s)")
    ax_a.set_ylabel("fitter encounters per generation (sum over robots)")
    ax_b.plot([], [], "s", c="0.4", mfc="none", label="trial checkpoints (collected_by_*)")
    ax_b.set(title="(b) deliveries", xlabel="time (s)", ylabel="objects delivered (cumulative)")
    ax_b.set_title("(b) deliveries" + _zoom([ax_b], max(t_full), float(picks[0][0]["duration_s"])))
    for ax in (ax_a, ax_b):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("Fig. 13: trials with high and low performance compared")
    g = data.generations["encounters"]
    per = g.groupby(TRIAL_KEYS)["encounters_fitter"].sum().rename("fit").reset_index()
    per = per.merge(data.trials["encounters"], on=TRIAL_KEYS)
    rho = ""
    if len(per) > 2 and per["fit"].nunique() > 1:
        from scipy.stats import spearmanr

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            r_c = spearmanr(per["fit"], per["collected"]).statistic
            r_t = spearmanr(per["fit"], metric_values(per, "time_to_half_s")).statistic
        rho = f" Over all {len(per)} trials, Spearman rho of total fitter encounters with "
        rho += f"collected = {r_c:.2f}, with time to half = {r_t:.2f} (nan: constant)."
    return fig, f"Fig. 13: {picks[0][2]} vs {picks[1][2]}, of {n}.{rho}"


def fig_layouts(data: RunData, path: Path) -> str:
    layouts = []
    for env in environments.names():
        files = sorted(data.root.glob(f"*/layouts/{env}-*.json"))
        prefer = [f for f in files if f.stem == f"{env}-11"] or files
        if prefer:
            layouts.append(Layout.load(prefer[0]))
    if not layouts:
        raise Skip("no layouts/*.json in any experiment")
    save_layouts_png(layouts, path)
    seeds = ", ".join(f"{env_title(lay.env)} seed {lay.env_seed}" for lay in layouts)
    return f"Fig. 1: the layouts used ({seeds})."
