"""Static-obstacle queries and ray tests.

Two representations, chosen per world at compile time (`w.spatial`):
- grid (paper-sized arenas): `w.clr[lay, ix, iy]` holds, for every cell of
  side h, the exact distance (m) from the cell centre to the nearest wall or
  building minus h * sqrt(2) / 2, so a lookup never overstates the free
  distance from any point of the cell (the distance field is 1-Lipschitz).
  Negative inside obstacles. One load per query.
- spatial (any arena size): walls analytically, buildings as rectangles
  binned in a coarse index; each bin lists the rectangles within
  FP_CLEAR_CAP of it, so a query is exact up to that cap. Memory grows with
  the number of buildings, not with the arena's area.
"""

from .backend import ti
from .codes import (
    FP_CLEAR_CAP,
    FP_INV_CELL,
    FP_RADIUS,
    FP_RECT_BIN_INV,
    FP_SIDE,
    IP_GRID_N,
    IP_RECT_BINS,
)

SQRT_HALF = 0.70710678


@ti.func
def _func_clearance(w: ti.template(), lay, p):
    """Free distance (m) from point p (vec2, m) to the nearest static obstacle: never
    overstated; negative inside one."""
    result = 0.0
    if ti.static(w.spatial):
        result = _func_clearance_rects(w, lay, p)
    else:
        ix, iy = _func_cell(w, p)
        result = w.clr[lay, ix, iy]
    return result


@ti.func
def _func_clearance_rects(w: ti.template(), lay, p):
    side = w.fp[FP_SIDE]
    d = ti.min(ti.min(p[0], p[1]), ti.min(side - p[0], side - p[1]))
    bx, by, count = _func_rect_bin(w, lay, p)
    for k in range(count):
        r = w.rect[lay, w.rect_bin[lay, bx, by, k]]
        dx = ti.max(ti.max(r[0] - p[0], p[0] - r[2]), 0.0)
        dy = ti.max(ti.max(r[1] - p[1], p[1] - r[3]), 0.0)
        if dx == 0.0 and dy == 0.0:
            d = -1.0
        else:
            d = ti.min(d, ti.sqrt(dx * dx + dy * dy))
    return ti.min(d, w.fp[FP_CLEAR_CAP])


@ti.func
def _func_rect_bin(w: ti.template(), lay, p):
    """The rect bin (bx, by) of point p and how many buildings it lists (none, and no
    load of the bin, in a layout without buildings)."""
    bx, by = _func_bin(p, w.fp[FP_RECT_BIN_INV], w.ip[IP_RECT_BINS])
    count = 0
    if w.has_buildings[lay] == 1:
        count = w.rect_bin_n[lay, bx, by]
    return bx, by, count


@ti.func
def _func_cell(w: ti.template(), p):
    """Obstacle-grid cell (ix, iy) of a point, clamped to the grid."""
    return _func_bin(p, w.fp[FP_INV_CELL], w.ip[IP_GRID_N])


@ti.func
def _func_trace_static(w: ti.template(), lay, origin, direction, max_dist):
    """Distance (m) along a unit ray to the first static obstacle, capped at max_dist.

    Grid worlds: sphere tracing on the clearance grid (stops early by at most the
    grid's conservative margin). Spatial worlds: exact, against the walls and the
    rectangles of the origin's bin, which lists every building within FP_CLEAR_CAP
    of it (so max_dist must not exceed that cap). Returns (distance, steps: the sphere
    trace's clearance loads, 1 in spatial worlds) for the work counters.
    """
    result = 0.0
    steps = 1
    if ti.static(w.spatial):
        result = _func_trace_rects(w, lay, origin, direction, max_dist)
    else:
        t = 0.0
        steps = 0
        for _ in range(32):
            t, live = _func_sphere_step(w, lay, origin, direction, t, max_dist)
            steps += 1
            if live == 0:
                break
        result = ti.min(t, max_dist)
    return result, steps


@ti.func
def _func_sphere_step(w: ti.template(), lay, origin, direction, t, max_dist):
    """One step of a sphere trace on the clearance grid from distance t (m) along the
    ray: (the next distance, 1 while the ray goes on, 0 once it meets an obstacle, a
    clearance under 1 mm, or reaches max_dist)."""
    c = _func_clearance(w, lay, origin + t * direction)
    live = 1
    t_next = t
    if c < 1e-3:
        live = 0
    else:
        t_next = t + c
        if t_next >= max_dist:
            live = 0
    return t_next, live


@ti.func
def _func_trace_three(w: ti.template(), lay, o_l, o_f, o_r, d_l, d_f, d_r, max_dist):
    """`_func_trace_static` of three rays at once (a robot's left, front and right
    proximity rays): a vector of their distances (m). Grid worlds march the three in one
    loop, each ray with the very steps it takes alone, so the independent chains of
    loads overlap. Returns (distances, steps of all three) as `_func_trace_static`."""
    out = ti.Vector([max_dist, max_dist, max_dist])
    steps = 3
    if ti.static(w.spatial):
        out[0] = _func_trace_rects(w, lay, o_l, d_l, max_dist)
        out[1] = _func_trace_rects(w, lay, o_f, d_f, max_dist)
        out[2] = _func_trace_rects(w, lay, o_r, d_r, max_dist)
    else:
        t = ti.Vector([0.0, 0.0, 0.0])
        live = ti.Vector([1, 1, 1])
        steps = 0
        for _ in range(32):
            for r in ti.static(range(3)):
                origin = o_l if r == 0 else (o_f if r == 1 else o_r)
                direction = d_l if r == 0 else (d_f if r == 1 else d_r)
                if live[r] == 1:
                    t_r, live_r = _func_sphere_step(w, lay, origin, direction, t[r], max_dist)
                    t[r] = t_r
                    live[r] = live_r
                    steps += 1
            if live[0] + live[1] + live[2] == 0:
                break
        out = ti.min(t, max_dist)
    return out, steps


@ti.func
def _func_trace_rects(w: ti.template(), lay, origin, direction, max_dist):
    # Slab tests; a zero direction component becomes a tiny one (same side, same result).
    inv = ti.Vector([0.0, 0.0])
    for a in ti.static(range(2)):
        d = direction[a]
        if ti.abs(d) < 1e-9:
            d = 1e-9 if d >= 0.0 else -1e-9
        inv[a] = 1.0 / d
    side = w.fp[FP_SIDE]
    # Walls: where the ray leaves the square [0, side]^2.
    t_out = ti.min(
        ti.max(-origin[0] * inv[0], (side - origin[0]) * inv[0]),
        ti.max(-origin[1] * inv[1], (side - origin[1]) * inv[1]),
    )
    best = ti.min(ti.max(t_out, 0.0), max_dist)
    bx, by, count = _func_rect_bin(w, lay, origin)
    for k in range(count):
        r = w.rect[lay, w.rect_bin[lay, bx, by, k]]
        tx0 = (r[0] - origin[0]) * inv[0]
        tx1 = (r[2] - origin[0]) * inv[0]
        ty0 = (r[1] - origin[1]) * inv[1]
        ty1 = (r[3] - origin[1]) * inv[1]
        t_in = ti.max(ti.max(ti.min(tx0, tx1), ti.min(ty0, ty1)), 0.0)
        t_exit = ti.min(ti.max(tx0, tx1), ti.max(ty0, ty1))
        if t_in <= t_exit:
            best = ti.min(best, t_in)
    return best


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
def _func_axis(v):
    """The compass heading (+-x or +-y unit vector) nearest v; x wins a tie."""
    a = ti.Vector([1.0 if v[0] >= 0.0 else -1.0, 0.0])
    if ti.abs(v[1]) > ti.abs(v[0]):
        a = ti.Vector([0.0, 1.0 if v[1] >= 0.0 else -1.0])
    return a


@ti.func
def _func_axis_leg(h, g, tol):
    """Compass steering towards offset g: keep the heading h while more than tol is
    left along it, else turn to the axis of g's larger component (axis-aligned legs)."""
    d = h
    if h.dot(g) <= tol:
        d = _func_axis(g)
    return d


@ti.func
def _func_compass_angle(u):
    """One of the four compass headings from a uniform u in [0, 1)."""
    k = ti.min(ti.cast(u * 4.0, ti.i32), 3)
    d = ti.Vector([1.0, 0.0])
    if k == 1:
        d = ti.Vector([0.0, 1.0])
    elif k == 2:
        d = ti.Vector([-1.0, 0.0])
    elif k == 3:
        d = ti.Vector([0.0, -1.0])
    return d


@ti.func
def func_left(v):
    """Direction v (vec2) turned 90 degrees to the left (counterclockwise); public, for
    controllers written outside the package."""
    return ti.Vector([-v[1], v[0]])


@ti.func
def func_right(v):
    """Direction v (vec2) turned 90 degrees to the right (clockwise); public."""
    return ti.Vector([v[1], -v[0]])


_func_left = func_left  # the names the package's own kernels use
_func_right = func_right


@ti.func
def _func_bin(p, inv, n):
    """Bin (bx, by) of point p in a square index of n bins per side, 1 / bin side = inv,
    clamped to the index (truncation is floor for x >= 0; below 0 clamps to 0 either way)."""
    bx = ti.min(ti.max(ti.cast(p[0] * inv, ti.i32), 0), n - 1)
    by = ti.min(ti.max(ti.cast(p[1] * inv, ti.i32), 0), n - 1)
    return bx, by


@ti.func
def _func_near_block(p, inv, n):
    """Lower corner (x0, y0) of the 2 x 2 bins nearest to p: with bins at least twice a
    radius wide, they hold every point within that radius of p."""
    bx, by = _func_bin(p, inv, n)
    x0 = bx - 1 if p[0] * inv - bx < 0.5 else bx
    y0 = by - 1 if p[1] * inv - by < 0.5 else by
    return x0, y0


@ti.func
def _func_block_runs(start: ti.template(), row, p, inv, n):
    """The items of the 2 x 2 bins nearest to p in a bin-sorted array, as two runs
    (first0, count0, first1, count1). Bins are numbered x * n + y, so the block's
    two bins of one column are adjacent; start[row, b] is where bin b begins."""
    x0, y0 = _func_near_block(p, inv, n)
    y_lo = ti.max(y0, 0)
    y_hi = ti.min(y0 + 1, n - 1)
    first0, count0, first1, count1 = 0, 0, 0, 0
    if x0 >= 0:
        first0 = start[row, x0 * n + y_lo]
        count0 = start[row, x0 * n + y_hi + 1] - first0
    if x0 + 1 < n:
        first1 = start[row, (x0 + 1) * n + y_lo]
        count1 = start[row, (x0 + 1) * n + y_hi + 1] - first1
    return first0, count0, first1, count1


@ti.func
def _func_rays(w: ti.template(), p, d_f):
    """Origins (on the body surface) and unit directions of the left, front and right
    proximity rays of a robot at p heading d_f (kernels/sensing.py)."""
    radius = w.fp[FP_RADIUS]
    d_l = _func_rotate(d_f, SQRT_HALF, SQRT_HALF)
    d_r = _func_rotate(d_f, SQRT_HALF, -SQRT_HALF)
    return p + radius * d_l, p + radius * d_f, p + radius * d_r, d_l, d_r
