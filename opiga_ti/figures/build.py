"""Figures 1-13, Tables 2-4 and ``report.md`` of a sweep run (paper sections 3.3-5).

``python -m opiga_ti.figures RUN_DIR`` reads only files in ``RUN_DIR`` (docs/outputs.md) and
writes ``RUN_DIR/figures/*.png``, ``RUN_DIR/figures/tables/*.{csv,md}`` and
``RUN_DIR/report.md``. An experiment whose trials are missing or whose manifest is not
``complete`` is skipped with one line naming the figures lost. The paper's figures are in
opiga_ti.figures.paper; here are the beyond-the-paper ones and the build.
"""

from __future__ import annotations

import importlib
import sys

import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from tqdm import tqdm

from ..analysis.paper import MissingData, agreement, sensitivity_effects
from ..analysis.report import learning_markdown, render_report
from ..analysis.stats import learning_time_table
from ..core.cli import add_progress_option, make_parser, run_cli
from ..core.detection import KNOBS
from ..core.labels import title
from ..experiments import spec as experiments
from ..results.folder import RunData, load_run
from ..world import environments
from ..world.environments import title as env_title
from .paper import env_figure, fig_layouts, products
from .plots import Skip, new_figure, save_png


def _resolve(target: str):
    module, function = target.split(":")
    return getattr(importlib.import_module(module), function)


def _figure_list(data: RunData):
    """(file name, experiment, function, *args) of every figure the registered
    experiments declare, the per-environment ones expanded over the environments run."""
    for exp, spec in experiments.REGISTRY.items():
        for name, target in spec.figures:
            fn = _resolve(target)
            if name == "per env":
                ran = list(data.trials[exp]["env"].unique()) if exp in data.trials else []
                known = [e for e in environments.names() if e in ran]
                for env in known + [e for e in ran if e not in known]:
                    yield env_figure(exp, env)[0], exp, fn, env
            else:
                yield name, exp, fn


def fig_scaling(data: RunData):
    """Per-robot outcomes and throughput against population (the `scaling` experiment)."""
    trials = data.trials["scaling"]
    timing = data.root / "scaling" / "timing.parquet"
    if timing.is_file():
        speed = (
            pd.read_parquet(timing)
            .groupby(["algorithm", "population"])["throughput_robot_steps_per_s"]
            .mean()
        )
        trials = trials.join(speed, on=["algorithm", "population"])
    fig = new_figure(11.0, 7.5)
    axes = fig.subplots(2, 2)
    t = trials.assign(
        collected_per_robot=trials["collected"] / trials["population"],
        encounters_per_robot=trials["encounters"] / trials["population"],
        collisions_per_robot=trials["collisions"] / trials["population"],
    )
    panels = [
        ("collected_per_robot", "collections per robot"),
        ("encounters_per_robot", "encounters per robot"),
        ("collisions_per_robot", "collisions per robot"),
        ("throughput_robot_steps_per_s", "throughput (robot-steps / s)"),
    ]
    if "throughput_robot_steps_per_s" not in t:
        t = t.assign(throughput_robot_steps_per_s=np.nan)
    nests = "layout_nests_per_side"
    if nests not in t:  # runs from before nests: one nest
        t = t.assign(**{nests: 1})
    t = t.assign(many=t[nests] > 1)
    # Where the density rule gives one nest, the one-nest rows belong to both lines.
    several = t.groupby(["algorithm", "env", "population"])["many"].transform("any")
    t = pd.concat([t, t[~several].assign(many=True)], ignore_index=True)
    colours = {}
    for ax, (col, label) in zip(axes.ravel(), panels, strict=True):
        for (alg, env, many), d in t.groupby(["algorithm", "env", "many"]):
            m = d.groupby("population")[col].mean()
            c = colours.setdefault((alg, env), f"C{len(colours)}")
            where = "a nest per 4 m^2" if many else "one nest"
            ax.plot(m.index, m.values, marker="o", color=c, ls="-" if many else "--",
                    label=f"{title(alg)}, {env_title(env)}, {where}")  # fmt: skip
        ax.set_xscale("log")
        if col.startswith("throughput"):
            ax.set_yscale("log")
        ax.set_xlabel("population (robots, one trial)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    duration = trials["duration_s"].iloc[0]
    fig.suptitle(f"Scaling at the paper's robot and object densities ({duration:g} s trials)")
    caption = (
        "Arena side 2 m x sqrt(N / 15), 20 objects per 15 robots; solid: a nest per 4 m^2 "
        "(m x m nests, m = round(side / 2 m), those on buildings left out), dashed: one "
        "central nest; robots start round the nests; means over "
        f"{t.groupby(['algorithm', 'env', 'population', 'many']).size().min()} trials. Throughput "
        "counts the whole run of each batch, compilation included (small populations)."
    )
    return fig, caption


KNOB_LABELS = {
    "recognition_per_s": "recognition rate (1/s)",
    "recognition_per_sighting": "recognition probability per sighting",
    "recognition_dwell_s": "dwell before recognition (s)",
}


def fig_sensitivity(data: RunData):
    """Each comparison claim's effect (95 % interval) against the detection knob."""
    try:
        trials = data.trials["sensitivity"]
        effects = sensitivity_effects(trials)
    except (MissingData, KeyError) as e:
        raise Skip(str(e)) from None
    knob = KNOBS[trials["detection"].iloc[0]]
    claims = list(dict.fromkeys(effects["claim"]))
    fig = Figure(figsize=(3.0 * len(claims), 3.4), constrained_layout=True)
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(claims), squeeze=False)[0]
    colour = {"holds": "#2ca02c", "fails": "#d62728", "inconclusive": "#7f7f7f"}
    for ax, claim in zip(axes, claims, strict=True):
        d = effects[effects["claim"] == claim].sort_values("recognition")
        ax.axhline(0.0, color="black", lw=0.8)
        for r in d.itertuples(index=False):
            ax.errorbar(
                r.recognition,
                r.effect,
                yerr=[[r.effect - r.lo], [r.hi - r.effect]],
                fmt="o",
                color=colour[r.holds],
                capsize=3,
            )
        ax.plot(d["recognition"], d["effect"], color="0.6", lw=0.8, zorder=0)
        if knob != "recognition_dwell_s":
            ax.set_xscale("log")
        ax.set_title(claim.replace(": ", ":\n", 1), fontsize=8)
        ax.set_xlabel(KNOB_LABELS[knob])
    axes[0].set_ylabel("effect on objects collected")
    caption = (
        "Sensitivity (beyond the paper): each comparison claim's effect on objects collected "
        f"(difference of means, 95 % Welch interval) against the {KNOB_LABELS[knob]}, from "
        "always recognised to the calibrated value; green: the interval supports the claim, "
        "red: it contradicts it, grey: inconclusive."
    )
    return fig, caption


def build_all(run_dir, progress: bool = False) -> dict:
    """Write every figure, table and ``report.md`` that ``run_dir`` allows.

    Args:
        run_dir: a folder written by ``python -m opiga_ti.sweep``.
        progress: show a tqdm bar (on stderr) over the figures.

    Returns:
        ``{"written": [paths], "skipped": {experiment or figure: reason}, "report": path}``.

    Raises:
        ConfigError: ``run_dir`` does not exist or holds no experiment folder.
    """
    data = load_run(run_dir)
    out = data.root / "figures"
    (out / "tables").mkdir(parents=True, exist_ok=True)
    written, captions, skipped = [], [], {}
    for name, reason in data.missing.items():
        lost = ", ".join(products(name))
        skipped[name] = f"{reason}; skipped {lost}"
        print(f"skipped experiment {name} ({reason}): {lost}", file=sys.stderr)
    try:
        captions.append(("figures/fig01_layouts.png", fig_layouts(data, out / "fig01_layouts.png")))
        written.append(out / "fig01_layouts.png")
    except Skip as e:
        skipped["fig01_layouts.png"] = str(e)
    learning = {}
    if "learning-time" in data.trials:
        for env in environments.PAPER:
            table = learning_time_table(data.trials["learning-time"], env)
            if table.empty:
                continue
            learning[env] = table
            csv = out / "tables" / f"learning_time_{env}.csv"
            table.to_csv(csv, index=False)
            csv.with_suffix(".md").write_text(learning_markdown(table, env) + "\n")
            written += [csv, csv.with_suffix(".md")]
    figures = [f for f in _figure_list(data) if f[1] in data.trials]
    with tqdm(figures, desc="figures", unit="figure", disable=not progress) as bar:
        for name, _, fn, *args in bar:
            try:
                fig, caption = fn(data, *args)
            except Skip as e:
                skipped[name] = str(e)
                bar.write(f"skipped {name}: {e}", file=sys.stderr)
                continue
            save_png(fig, out / name)
            written.append(out / name)
            captions.append((f"figures/{name}", caption))
    sensitivity = None
    if "sensitivity" in data.trials:
        try:
            sensitivity = sensitivity_effects(data.trials["sensitivity"])
        except MissingData:
            pass  # the figure's skip says why
        else:
            sensitivity.to_csv(out / "tables" / "sensitivity.csv", index=False)
            written.append(out / "tables" / "sensitivity.csv")
    sections = []
    for exp, spec in experiments.REGISTRY.items():
        if spec.report and exp in data.trials:
            try:
                arg = data if spec.report_run else data.trials[exp]
                sections.append(_resolve(spec.report)(arg))
            except Skip as e:
                skipped[f"{exp} report section"] = str(e)
    agree = agreement(data.trials, experiments.all_claims(), data.generations)
    agree.to_csv(out / "tables" / "agreement.csv", index=False)
    written.append(out / "tables" / "agreement.csv")
    report = data.root / "report.md"
    paper = {k for k, spec in experiments.REGISTRY.items() if spec.default}
    manifests = {k: v for k, v in data.manifests.items() if k in paper}
    tables = {k: v for k, v in data.trials.items() if k in paper}
    text = render_report(
        data.root, manifests, tables, captions, learning, agree, skipped, sensitivity, sections
    )
    report.write_text(text)
    return {"written": [str(p) for p in written], "skipped": skipped, "report": str(report)}


def build_parser():
    """The argument parser of `python -m opiga_ti.figures` (docs/cli.md lists its flags)."""
    p = make_parser("python -m opiga_ti.figures", __doc__.split("\n")[0])
    p.add_argument(
        "run_dir", metavar="RUN_DIR", help="a folder written by python -m opiga_ti.sweep"
    )
    add_progress_option(p)
    return p


def main(argv=None) -> int:
    """``python -m opiga_ti.figures RUN_DIR``: build figures and report, print a summary."""
    args = build_parser().parse_args(argv)
    result = build_all(args.run_dir, progress=not args.no_progress)
    n_png = sum(w.endswith(".png") for w in result["written"])
    print(f"wrote {n_png} figures and {result['report']} ({len(result['skipped'])} skipped)")
    return 0


if __name__ == "__main__":
    sys.exit(run_cli(main))
