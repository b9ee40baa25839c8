"""Obstacle grids for the kernels: conservative clearance and a homing direction field.

Grids are (G, G) over the square arena [0, side]^2, cell (ix, iy) covering
[ix h, (ix + 1) h) x [iy h, (iy + 1) h); h = `cell_m`.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from .layouts import Layout

SQRT_HALF = np.sqrt(0.5)


def cell_centres(side_m: float, cell_m: float) -> tuple[np.ndarray, np.ndarray, int]:
    """Centre coordinates (G, G) x and y, metres, and G."""
    n = int(np.ceil(side_m / cell_m - 1e-9))
    c = (np.arange(n) + 0.5) * cell_m
    x, y = np.meshgrid(c, c, indexing="ij")
    return x, y, n


def distance_to_obstacles(layout: Layout, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Exact distance (m) from points to the nearest wall or building; 0 inside a building."""
    side = layout.side_m
    d = np.minimum.reduce([x, y, side - x, side - y])
    for x0, y0, x1, y1 in layout.buildings:
        dx = np.maximum.reduce([x0 - x, np.zeros_like(x), x - x1])
        dy = np.maximum.reduce([y0 - y, np.zeros_like(y), y - y1])
        d = np.minimum(d, np.hypot(dx, dy))
    return d


def clearance_grid(layout: Layout, cell_m: float) -> np.ndarray:
    """(G, G) float32: distance at the cell centre minus h sqrt(2)/2, never above the true
    free distance from any point of the cell."""
    x, y, _ = cell_centres(layout.side_m, cell_m)
    d = distance_to_obstacles(layout, x, y)
    d = np.where(d <= 0.0, -1.0, d - SQRT_HALF * cell_m)
    return d.astype(np.float32)


def home_direction_grid(
    layout: Layout, clearance: np.ndarray, cell_m: float, radius_m: float, margin_m: float = 0.05
) -> np.ndarray:
    """(G, G, 2) float32 unit vectors a homing robot follows to reach the nest.

    Straight at the nest centre where that segment keeps `radius_m + margin_m`
    from every obstacle; elsewhere the first step of the shortest 8-connected
    grid path (Dijkstra) through cells with that clearance. Cells the path
    search cannot reach also point straight at the nest.
    """
    x, y, n = cell_centres(layout.side_m, cell_m)
    nest = np.asarray(layout.nest_xy, dtype=np.float64)
    to_nest = np.stack([nest[0] - x, nest[1] - y], axis=-1)
    dist = np.linalg.norm(to_nest, axis=-1, keepdims=True)
    direct = to_nest / np.maximum(dist, 1e-9)
    if len(layout.buildings) == 0:
        return direct.astype(np.float32)

    need = radius_m + margin_m
    free = clearance >= need
    # Segment test: sample the clearance along each cell's straight line to the nest.
    clear_line = np.ones((n, n), dtype=bool)
    for f in np.linspace(0.0, 1.0, 64):
        px = x + f * to_nest[..., 0]
        py = y + f * to_nest[..., 1]
        ix = np.clip((px / cell_m).astype(int), 0, n - 1)
        iy = np.clip((py / cell_m).astype(int), 0, n - 1)
        clear_line &= clearance[ix, iy] >= need
    # Cost to reach the nest over free cells.
    idx = np.arange(n * n).reshape(n, n)
    rows, cols, weights = [], [], []
    for dx, dy in ((1, 0), (0, 1), (1, 1), (1, -1)):
        sa = (slice(max(0, -dx), n - max(0, dx)), slice(max(0, -dy), n - max(0, dy)))
        sb = (slice(max(0, dx), n - max(0, -dx)), slice(max(0, dy), n - max(0, -dy)))
        ok = free[sa] & free[sb]
        ia = idx[sa][ok]
        ib = idx[sb][ok]
        w = np.hypot(dx, dy) * cell_m
        rows += [ia, ib]
        cols += [ib, ia]
        weights += [np.full(ia.size, w), np.full(ia.size, w)]
    graph = coo_matrix(
        (np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))),
        shape=(n * n, n * n),
    ).tocsr()
    in_nest = (dist[..., 0] < layout.nest_radius_m) & free
    cost = dijkstra(graph, directed=False, indices=idx[in_nest], min_only=True).reshape(n, n)
    # Steepest descent to the cheapest neighbour.
    best = np.full((n, n), np.inf)
    step = np.zeros((n, n, 2))
    padded = np.pad(cost, 1, constant_values=np.inf)
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            if dx == 0 and dy == 0:
                continue
            nb = padded[1 + dx : 1 + dx + n, 1 + dy : 1 + dy + n]
            better = nb < best
            best = np.where(better, nb, best)
            step[better] = np.array([dx, dy]) / np.hypot(dx, dy)
    use_path = ~clear_line & np.isfinite(cost) & np.isfinite(best)
    out = np.where(use_path[..., None], step, direct)
    return out.astype(np.float32)


# The eight grid steps a homing path can take, as `home_direction_grid` writes them.
HOME_STEPS = np.array(
    [[dx, dy] for dx in (-1, 0, 1) for dy in (-1, 0, 1) if dx or dy], dtype=np.float64
)
HOME_STEPS = (HOME_STEPS / np.hypot(HOME_STEPS[:, 0], HOME_STEPS[:, 1])[:, None]).astype(np.float32)
HOME_DIRECT = len(HOME_STEPS)  # code of a cell that points straight at the nest


def home_direction_codes(grid: np.ndarray) -> np.ndarray:
    """(G, G) uint8 codes of a `home_direction_grid`: k < 8 for `HOME_STEPS[k]`,
    `HOME_DIRECT` where the cell points from its centre straight at the nest (the
    kernels recompute that vector). One byte a cell instead of eight, so the grid of a
    500 m arena stays in cache."""
    codes = np.full(grid.shape[:2], HOME_DIRECT, dtype=np.uint8)
    for k, step in enumerate(HOME_STEPS):
        codes[np.all(grid == step, axis=-1)] = k
    return codes
