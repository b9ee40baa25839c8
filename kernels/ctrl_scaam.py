"""SCAAM, inverted pheromone (after Kuyucu et al.; README, Model section), in the
kernels: one shared grid of visit marks per trial (a mark per robot every mark interval
and, optionally, on entering a cell), evaporation with a half-life, and a turn towards
the 4-neighbour cell with the fewest marks."""

from .backend import ti
from .codes import (
    FP_RADIUS,
    FP_SCAAM_CELL,
    FP_SCAAM_DECAY,
    IP_SCAAM_CELLS,
    IP_SCAAM_EVERY,
    IP_SCAAM_ON_ENTRY,
    IP_SCAAM_PREFER_AHEAD,
    S_SCAAM_TIE,
)
from .controller import FieldSpec, KernelController
from .geometry import _func_clearance
from .rng import _func_uniform


def fields(cells_per_side: int) -> tuple[FieldSpec, ...]:
    """The trial's mark grid, `cells_per_side` squared."""
    return (FieldSpec("marks", extra=(cells_per_side, cells_per_side), kind="trial"),)


@ti.func
def _func_scaam_cell(w: ti.template(), p):
    n = w.ip[IP_SCAAM_CELLS]
    inv = 1.0 / w.fp[FP_SCAAM_CELL]
    cx = ti.min(ti.max(ti.cast(ti.floor(p[0] * inv), ti.i32), 0), n - 1)
    cy = ti.min(ti.max(ti.cast(ti.floor(p[1] * inv), ti.i32), 0), n - 1)
    return cx, cy


@ti.func
def _func_scaam_evaporate(w: ti.template(), t, cx, cy):
    w.marks[t, cx, cy] = w.marks[t, cx, cy] * w.fp[FP_SCAAM_DECAY]


@ti.func
def _func_scaam_mark(w: ti.template(), t, i, step):
    """One mark in the robot's cell every mark interval and, with IP_SCAAM_ON_ENTRY, on
    entering a new cell. Marks are whole units added atomically: order-independent."""
    cx, cy = _func_scaam_cell(w, w.pos[t, i])
    mark = step % w.ip[IP_SCAAM_EVERY] == 0
    if w.ip[IP_SCAAM_ON_ENTRY] == 1 and not mark:
        px, py = _func_scaam_cell(w, w.pos_prev[t, i])
        mark = px != cx or py != cy
    if mark:
        ti.atomic_add(w.marks[t, cx, cy], 1.0)


@ti.func
def _func_scaam_search(w: ti.template(), t, i, step):
    """Turn towards the 4-neighbour cell with the fewest marks, every mark interval
    and (with IP_SCAAM_ON_ENTRY) on entering a cell.

    Ties at random, except that an axis-aligned robot keeps going when the cell
    ahead is among the least marked (when IP_SCAAM_PREFER_AHEAD is on).
    """
    decide = step % w.ip[IP_SCAAM_EVERY] == 0
    if w.ip[IP_SCAAM_ON_ENTRY] == 1 and not decide:
        cx0, cy0 = _func_scaam_cell(w, w.pos[t, i])
        px, py = _func_scaam_cell(w, w.pos_prev[t, i])
        decide = px != cx0 or py != cy0
    if decide:
        n = w.ip[IP_SCAAM_CELLS]
        h = w.fp[FP_SCAAM_CELL]
        cx, cy = _func_scaam_cell(w, w.pos[t, i])
        lay = w.layout_of[t]
        best = 1e30
        ties = 0
        for k in ti.static(range(4)):
            nx = cx + ti.static((1, 0, -1, 0)[k])
            ny = cy + ti.static((0, 1, 0, -1)[k])
            if 0 <= nx < n and 0 <= ny < n:
                centre = ti.Vector([(nx + 0.5) * h, (ny + 0.5) * h])
                if _func_clearance(w, lay, centre) >= w.fp[FP_RADIUS]:
                    m = w.marks[t, nx, ny]
                    if m < best:
                        best = m
                        ties = 1
                    elif m == best:
                        ties += 1
        # The cell straight ahead wins a tie (IP_SCAAM_PREFER_AHEAD), else ties at random.
        d = w.dirv[t, i]
        ax = cx + ti.cast(ti.round(d[0]), ti.i32)
        ay = cy + ti.cast(ti.round(d[1]), ti.i32)
        ahead_best = 0
        if w.ip[IP_SCAAM_PREFER_AHEAD] == 1 and ti.abs(d[0]) + ti.abs(d[1]) < 1.0 + 1e-3:
            if 0 <= ax < n and 0 <= ay < n:
                centre = ti.Vector([(ax + 0.5) * h, (ay + 0.5) * h])
                if _func_clearance(w, lay, centre) >= w.fp[FP_RADIUS]:
                    if w.marks[t, ax, ay] == best:
                        ahead_best = 1
        if ties > 0 and ahead_best == 0:
            u = _func_uniform(w.tseed[t], w.rid[t, i], step, S_SCAAM_TIE)
            pick = ti.min(ti.cast(u * ties, ti.i32), ties - 1)
            seen = 0
            for k in ti.static(range(4)):
                nx = cx + ti.static((1, 0, -1, 0)[k])
                ny = cy + ti.static((0, 1, 0, -1)[k])
                if 0 <= nx < n and 0 <= ny < n:
                    centre = ti.Vector([(nx + 0.5) * h, (ny + 0.5) * h])
                    if _func_clearance(w, lay, centre) >= w.fp[FP_RADIUS]:
                        if w.marks[t, nx, ny] == best:
                            if seen == pick:
                                w.dirv[t, i] = ti.Vector(
                                    [
                                        ti.static((1.0, 0.0, -1.0, 0.0)[k]),
                                        ti.static((0.0, 1.0, 0.0, -1.0)[k]),
                                    ]
                                )
                            seen += 1


@ti.func
def _func_scaam_trial_step(w: ti.template(), t, step):
    """Evaporation of trial t's marks, every mark interval."""
    if step > 0 and step % w.ip[IP_SCAAM_EVERY] == 0:
        side = w.marks.shape[1]
        for cx, cy in ti.ndrange(side, side):
            _func_scaam_evaporate(w, t, cx, cy)


SCAAM = KernelController(
    "scaam",
    search=_func_scaam_search,
    sensed=_func_scaam_mark,
    trial_step=_func_scaam_trial_step,
    writes_trial_fields=True,
)
