"""Layouts drawn with matplotlib (no pyplot state): one arena, or several side by side."""

from __future__ import annotations

from ..core.errors import ConfigError
from ..world.environments import title
from ..world.layouts import Layout


def draw_layout(layout: Layout, ax=None, title: str | None = None, lanes: bool = False):
    """Draw walls, buildings (grey), nests (discs), car lanes (dashed, if `lanes`) and
    objects (dots; PL coloured by cluster).

    Args:
        layout: the layout to draw.
        ax: matplotlib Axes to draw into; a new ``Figure`` (no pyplot state) if None.
        title: Axes title; none if None.
        lanes: draw the car lanes (every Urban layout has them; they matter with cars).

    Returns:
        The matplotlib Axes, equal aspect, axes in metres, with a legend.
    """
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle, Rectangle

    if ax is None:
        ax = Figure(figsize=(4.5, 4.5)).add_subplot()
    s = layout.side_m
    ax.add_patch(Rectangle((0, 0), s, s, fill=False, lw=2, ec="black", label="wall"))
    for i, (x0, y0, x1, y1) in enumerate(layout.buildings):
        label = "building" if i == 0 else None
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fc="0.6", ec="0.3", label=label))
    for i, xy in enumerate(layout.nests):
        label = "nest" if i == 0 else None
        ax.add_patch(Circle(xy, layout.nest_radius_m, fc="#b7dfb0", ec="#3d8b37", label=label))
    for i, (x0, y0, x1, y1) in enumerate(layout.lanes if lanes else ()):
        label = "car lane" if i == 0 else None
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ec="#7d3c98", lw=0.8,
                               ls="--", label=label))  # fmt: skip
    x, y = layout.objects.T
    if layout.env == "pl":
        colour = {"c": layout.cluster_of % 20, "cmap": "tab20", "vmin": 0, "vmax": 19}
    else:
        colour = {"c": "#c0392b"}
    ax.scatter(x, y, s=14, zorder=3, label="object", **colour)
    pad = 0.04 * s
    ax.set_xlim(-pad, s + pad)
    ax.set_ylim(-pad, s + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=4, fontsize=8, frameon=False)
    if title is not None:
        ax.set_title(title)
    return ax


def save_layout_png(layout: Layout, path, title: str | None = None) -> None:
    """Write one layout as a PNG at ``path`` (Agg canvas, no pyplot)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(4.5, 4.5), layout="constrained")
    FigureCanvasAgg(fig)
    draw_layout(layout, fig.add_subplot(), title)
    fig.savefig(path, dpi=150)


def save_layouts_png(layouts: list[Layout], path) -> None:
    """Write layouts side by side as one PNG (paper Fig. 1 style), panels titled by environment."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if not layouts:
        raise ConfigError("save_layouts_png needs at least one layout")
    fig = Figure(figsize=(4.2 * len(layouts), 4.5), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(layouts), squeeze=False)[0]
    for ax, layout in zip(axes, layouts, strict=True):
        draw_layout(layout, ax, title(layout.env))
    fig.savefig(path, dpi=150)
