"""Static-obstacle queries on a layout's clearance grid, and ray tests.

The clearance grid `w.clr[lay, ix, iy]` holds, for every cell of side `h`, the
exact distance (m) from the cell centre to the nearest wall or building minus
h * sqrt(2) / 2, so a lookup never overstates the free distance from any point
of the cell (the distance field is 1-Lipschitz). Negative inside obstacles.
"""

from .backend import ti
from .codes import FP_INV_CELL, IP_GRID_N

SQRT_HALF = 0.70710678


@ti.func
def _func_clearance(w: ti.template(), lay, p):
    """Conservative free distance (m) from point p (vec2, m) to any static obstacle."""
    ix, iy = _func_cell(w, p)
    return w.clr[lay, ix, iy]


@ti.func
def _func_cell(w: ti.template(), p):
    """Obstacle-grid cell (ix, iy) of a point, clamped to the grid."""
    n = w.ip[IP_GRID_N] - 1
    inv_h = w.fp[FP_INV_CELL]
    # Truncation is floor for x >= 0; anything below 0 clamps to cell 0 either way.
    ix = ti.min(ti.max(ti.cast(p[0] * inv_h, ti.i32), 0), n)
    iy = ti.min(ti.max(ti.cast(p[1] * inv_h, ti.i32), 0), n)
    return ix, iy


@ti.func
def _func_trace_static(w: ti.template(), lay, origin, direction, max_dist):
    """Distance (m) along a unit ray to the first static obstacle, capped at max_dist.

    Sphere tracing on the clearance grid: stops early by at most the grid's
    conservative margin.
    """
    t = 0.0
    for _ in range(32):
        c = _func_clearance(w, lay, origin + t * direction)
        if c < 1e-3:
            break
        t += c
        if t >= max_dist:
            break
    return ti.min(t, max_dist)


@ti.func
def _func_ray_circle(origin, direction, centre, radius, max_dist):
    """Distance (m) along a unit ray to a disc, or max_dist when it misses or is farther."""
    m = origin - centre
    b = m.dot(direction)
    c = m.dot(m) - radius * radius
    dist = max_dist
    if c <= 0.0:
        dist = 0.0
    elif b < 0.0:
        disc = b * b - c
        if disc >= 0.0:
            dist = ti.min(-b - ti.sqrt(disc), max_dist)
    return dist


@ti.func
def _func_rotate(v, c, s):
    """v rotated by the angle whose cosine and sine are c and s."""
    return ti.Vector([c * v[0] - s * v[1], s * v[0] + c * v[1]])


@ti.func
def _func_left(v):
    return ti.Vector([-v[1], v[0]])


@ti.func
def _func_right(v):
    return ti.Vector([v[1], -v[0]])
