"""The robot cell list of spatial worlds, rebuilt every step by a counting sort.

`_func_count` (or on CPU the serial `_func_count_trial`), `_func_column_total`,
`_func_column_starts`, then `_func_scatter`: each robot's position, previous
position, fitness and id are copied, sorted by cell, into a snapshot that sensing
reads, so no cell has a capacity to overflow and a robot may move while others
still sense it. The scatter can first resolve the previous step's claims, saving a
launch on CPU.
"""

from .backend import ti
from .codes import FP_ROBOT_BIN_INV, IP_ROBOT_BINS
from .geometry import _func_bin, _func_block_runs
from .physics import _func_resolve


@ti.func
def _func_count(w: ti.template(), t, i):
    """Cell list, pass 1: robot i's cell, its count, and i's rank among the robots
    counted in that cell so far (its place in the cell's range)."""
    c = _func_file_cell(w, t, i)
    w.robot_rank[t, i] = ti.atomic_add(w.cell_count[t, c], 1)


@ti.func
def _func_file_cell(w: ti.template(), t, i):
    """Robot i's cell c = bx * bins + by, stored in robot_cell and returned."""
    n_bins = w.ip[IP_ROBOT_BINS]
    bx, by = _func_bin(w.pos[t, i], w.fp[FP_ROBOT_BIN_INV], n_bins)
    c = bx * n_bins + by
    w.robot_cell[t, i] = c
    return c


@ti.func
def _func_count_trial(w: ti.template(), t, n):
    """Cell list, passes 1 to 3 for all n robots of trial t in one serial loop (CPU,
    where an atomic costs over ten times a plain increment): each robot's cell and
    rank, the cell counts, then where each cell starts in the snapshot (the counts
    return to zero for the next step)."""
    for i in range(n):
        c = _func_file_cell(w, t, i)
        rank = w.cell_count[t, c]
        w.robot_rank[t, i] = rank
        # Plain stores: `+=` on a field would compile to an atomic.
        w.cell_count[t, c] = rank + 1
    n_cells = w.ip[IP_ROBOT_BINS] * w.ip[IP_ROBOT_BINS]
    start = 0
    for c in range(n_cells):
        w.cell_start[t, c] = start
        start += w.cell_count[t, c]
        w.cell_count[t, c] = 0
    w.cell_start[t, n_cells] = start


@ti.func
def _func_column_total(w: ti.template(), t, x):
    """Cell list, pass 2: the robots in column x of cells."""
    n_bins = w.ip[IP_ROBOT_BINS]
    total = 0
    for y in range(n_bins):
        total += w.cell_count[t, x * n_bins + y]
    w.column_total[t, x] = total


@ti.func
def _func_column_starts(w: ti.template(), t, x):
    """Cell list, pass 3: where each cell of column x starts in the sorted snapshot;
    the column's counts return to zero for the next step."""
    n_bins = w.ip[IP_ROBOT_BINS]
    start = 0
    for k in range(x):
        start += w.column_total[t, k]
    for y in range(n_bins):
        c = x * n_bins + y
        w.cell_start[t, c] = start
        start += w.cell_count[t, c]
        w.cell_count[t, c] = 0
    if x == n_bins - 1:
        w.cell_start[t, n_bins * n_bins] = start


@ti.func
def _func_scatter(w: ti.template(), t, i, resolve_step, ctrl: ti.template()):
    """Cell list, pass 4: robot i's snapshot (position now and a step ago, fitness for
    OPI-GA, id) into its place s in its cell's range, and the block of 2 x 2 cells i
    senses (`_func_block_runs`) into robot_block: (first0, count0, first1 - count0,
    me, others), where me is s's place in the block (so that i's sensing can step
    over it) and others the block's robots but i. When resolve_step >= 0, robot i first
    finishes phase 3 of that step (CPU: one task boundary fewer per step); the
    snapshot reads nothing phase 3 writes."""
    if resolve_step >= 0:
        _func_resolve(w, t, i, resolve_step, ctrl)
    s = w.cell_start[t, w.robot_cell[t, i]] + w.robot_rank[t, i]
    f0, c0, f1, c1 = _func_block_runs(
        w.cell_start, t, w.pos[t, i], w.fp[FP_ROBOT_BIN_INV], w.ip[IP_ROBOT_BINS]
    )
    me = s - f0 if s < f0 + c0 else c0 + s - f1
    w.robot_block[t, i] = ti.Vector([f0, c0, f1 - c0, me, c0 + c1 - 1])
    w.snap_pos[t, s] = w.pos[t, i]
    w.snap_prev[t, s] = w.pos_prev[t, i]
    if ti.static(ctrl.shares_fitness):
        w.snap_fit[t, s] = ctrl.fitness(w, t, i)
    w.snap_rid[t, s] = w.rid[t, i]
