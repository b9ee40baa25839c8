"""Read a run folder with pandas and draw a figure of your own.

Deliveries over time per algorithm, from the comparison experiment's `collected_by_<T>s`
columns (docs/outputs.md), one panel per environment:

    python -m opiga_ti.sweep --preset quick --experiment comparison --out runs/quick
    python examples/analyse_run.py runs/quick deliveries.png
"""

import json
import sys
from pathlib import Path

import pandas as pd
from matplotlib.figure import Figure


def load_trials(run: Path, experiment: str = "comparison") -> pd.DataFrame:
    folder = run / experiment
    manifest = json.loads((folder / "manifest.json").read_text())
    if manifest.get("status") != "complete":
        raise SystemExit(f"{folder} is not complete: run the sweep again to finish it")
    return pd.read_parquet(folder / "trials.parquet")


def deliveries_over_time(trials: pd.DataFrame) -> Figure:
    """Mean objects delivered by each checkpoint, per algorithm, at the largest population."""
    prefix = "collected_by_"
    times = sorted(int(c[len(prefix) : -1]) for c in trials if c.startswith(prefix))
    biggest = trials[trials.population == trials.population.max()]
    envs = list(dict.fromkeys(biggest.env))
    fig = Figure(figsize=(4 * len(envs), 3.4), layout="constrained")
    axes = fig.subplots(1, len(envs), squeeze=False)[0]
    for ax, env in zip(axes, envs, strict=True):
        d = biggest[biggest.env == env]
        for algorithm, g in d.groupby("algorithm", sort=False):
            means = [g[f"collected_by_{t}s"].mean() for t in times] + [g.collected.mean()]
            ax.plot([*times, g.duration_s.max()], means, marker="o", label=algorithm)
        ax.set_title(f"{env}, {int(d.population.max())} robots")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("objects delivered (mean)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    return fig


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print("usage: python examples/analyse_run.py RUN_DIR OUT.png", file=sys.stderr)
        return 2
    fig = deliveries_over_time(load_trials(Path(argv[0])))
    fig.savefig(argv[1], dpi=110)
    print(f"wrote {argv[1]}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
