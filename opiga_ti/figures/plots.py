"""Drawing helpers shared by the figures: matplotlib `Figure`s on an Agg canvas, never
pyplot, saved as 256-colour PNGs; grouped bars with every trial as a dot."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..analysis.stats import METRIC_TITLES, metric_values

DPI = 110


class Skip(Exception):
    """A figure that cannot be drawn from this run; the message says why."""


def save_png(fig: Figure, path: Path) -> None:
    """Write ``fig`` as a 256-colour PNG (a third of the size of matplotlib's RGBA output)."""
    from PIL import Image

    buf = io.BytesIO()
    fig.savefig(buf, dpi=DPI, format="png")
    Image.open(buf).convert("RGB").quantize(256).save(path, optimize=True)


def new_figure(w: float, h: float) -> Figure:
    fig = Figure(figsize=(w, h), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def bars(ax, d, group_col, groups, hue_col, hues, metric, colour, label, seed=0):
    """Grouped bars: mean ± SD of ``metric`` per (group, hue), with every trial as a dot."""
    rng = np.random.default_rng(seed)  # jitter only
    width = 0.8 / len(hues)
    for j, h in enumerate(hues):
        for i, g in enumerate(groups):
            v = metric_values(d[(d[group_col] == g) & (d[hue_col] == h)], metric)
            if v.size == 0:
                continue
            x = i + (j - (len(hues) - 1) / 2) * width
            sd = v.std(ddof=1) if v.size > 1 else 0.0
            ax.bar(x, v.mean(), width * 0.9, yerr=sd, capsize=2, color=colour(h), alpha=0.75,
                   label=label(h) if i == 0 else None, error_kw={"lw": 0.8})  # fmt: skip
            xs = x + rng.uniform(-0.3, 0.3, v.size) * width
            ax.scatter(xs, v, s=4, c="black", alpha=0.35, lw=0, zorder=3)
    ax.set_xticks(range(len(groups)))
    ax.set_ylabel(f"{METRIC_TITLES[metric]}, mean ± SD")
    ax.grid(axis="y", alpha=0.3)


def objects_line(ax, d, by=None, colour=None):
    """Dashed line(s) at the number of objects, the ceiling of ``collected``; left out where
    no trial came within half of it (the paper regime), so the axis fits the data."""
    if d["collected"].max() < 0.5 * d["objects"].min():
        return
    counts = d.groupby(by)["objects"].max() if by else pd.Series({None: d["objects"].max()})
    if counts.nunique() == 1:
        counts = counts.iloc[:1].rename({counts.index[0]: None})
    for key, n in counts.items():
        suffix = "" if key is None else f", {by} {key}"
        c = "0.3" if key is None else colour(key)
        ax.axhline(n, ls="--", lw=0.8, c=c, label=f"all objects ({n}{suffix})")


def robot_colour(i: int, n: int):
    """Colour of the i-th of n robots: tab10 up to ten robots, tab20 beyond."""
    from matplotlib import colormaps

    return f"C{i}" if n <= 10 else colormaps["tab20"](i % 20)


def n_text(sizes: pd.Series) -> str:
    lo, hi = int(sizes.min()), int(sizes.max())
    return f"{lo}" if lo == hi else f"{lo}-{hi}"
