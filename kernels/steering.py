"""Per-controller search logic that runs inside the step kernels.

Each controller's in-kernel part is here, selected at compile time by `ctrl`:
- CRW: every crw interval keep the heading (p_ahead) or turn left, right or
  back (equally likely).
- Levy: straight runs of truncated power-law length, a uniform new heading after each.
- OPI-GA behaviour component (paper Algorithm 2): energy, the strategy PMF and
  its updates, strategy resampling. It is per step and per event, so it runs
  here; the GA component (Algorithm 1) runs in numpy at generation boundaries
  (`opiga_ti.controllers.opiga`).
- LAS: target cell from a per-robot probability vector, travel, CRW dwell,
  linear reward-penalty update.
- SCAAM: shared visit marks per trial (each mark interval, and on entering a
  cell); turn towards the least-marked neighbour.

Robot headings are unit vectors `w.dirv`; search turns are multiples of 90 degrees. With
compass headings (IP_COMPASS) every heading is one of the four axis directions.
"""

import math

from .backend import ti
from .codes import (
    CIRCULAR,
    CORRELATED,
    CTRL_CRW,
    CTRL_LAS,
    CTRL_LEVY,
    CTRL_OPIGA,
    CTRL_SCAAM,
    EV_ARRIVED,
    EV_ENERGY_OUT,
    EV_RUN_DONE,
    EV_STRATEGY_END,
    FORWARD,
    FP_BOOST,
    FP_CRW_AHEAD,
    FP_DT,
    FP_LAS_A,
    FP_LAS_B,
    FP_LAS_CELL,
    FP_LEG_TOL,
    FP_LEVY_MAX,
    FP_LEVY_MIN,
    FP_LEVY_MU,
    FP_PMF_STEP,
    FP_RADIUS,
    FP_SCAAM_CELL,
    FP_SCAAM_DECAY,
    IP_COMPASS,
    IP_CRW_EVERY,
    IP_LAS_CELLS,
    IP_LAS_DWELL,
    IP_LAS_TIMEOUT,
    IP_SCAAM_CELLS,
    IP_SCAAM_EVERY,
    IP_SCAAM_ON_ENTRY,
    IP_SCAAM_PREFER_AHEAD,
    IP_WINDOW,
    LAS_DWELL,
    LAS_TRAVEL,
    N_STRATEGIES,
    S_CIRCLE_DIR,
    S_CRW,
    S_LAS_TARGET,
    S_LEVY_DIR,
    S_LEVY_LEN,
    S_RESAMPLE_ENERGY,
    S_RESAMPLE_FIND,
    S_RESAMPLE_WINDOW,
    S_SCAAM_TIE,
    SEARCHING,
)
from .geometry import (
    _func_axis_leg,
    _func_clearance,
    _func_compass_angle,
    _func_left,
    _func_right,
)
from .rng import _func_uniform


@ti.func
def _func_crw_turn(w: ti.template(), t, i, step):
    """One correlated-random-walk decision: ahead, left, right or back."""
    u = _func_uniform(w.tseed[t], w.rid[t, i], step, S_CRW)
    ahead = w.fp[FP_CRW_AHEAD]
    side = (1.0 - ahead) / 3.0
    d = w.dirv[t, i]
    if u >= ahead + 2.0 * side:
        d = -d
    elif u >= ahead + side:
        d = _func_right(d)
    elif u >= ahead:
        d = _func_left(d)
    w.dirv[t, i] = d


@ti.func
def _func_steer(w: ti.template(), t, i, offset):
    """Head towards `offset` (m, from the robot): straight at it, or with compass
    headings along axis-aligned legs (`_func_axis_leg`)."""
    if w.ip[IP_COMPASS] == 1:
        w.dirv[t, i] = _func_axis_leg(w.dirv[t, i], offset, w.fp[FP_LEG_TOL])
    else:
        w.dirv[t, i] = offset.normalized()


# ---------------------------------------------------------------- OPI-GA behaviour
@ti.func
def _func_pmf_normalise(w: ti.template(), t, i):
    """Clip at 0 and rescale the strategy PMF to sum 1 (uniform if it sums to 0)."""
    total = 0.0
    for k in ti.static(range(N_STRATEGIES)):
        w.pmf[t, i, k] = ti.max(w.pmf[t, i, k], 0.0)
        total += w.pmf[t, i, k]
    for k in ti.static(range(N_STRATEGIES)):
        if total > 0.0:
            w.pmf[t, i, k] = w.pmf[t, i, k] / total
        else:
            w.pmf[t, i, k] = 1.0 / N_STRATEGIES


@ti.func
def _func_pmf_resample(w: ti.template(), t, i, step, stream):
    """Draw the strategy from the PMF."""
    u = _func_uniform(w.tseed[t], w.rid[t, i], step, stream)
    chosen = N_STRATEGIES - 1
    found = 0
    acc = 0.0
    for k in ti.static(range(N_STRATEGIES - 1)):
        acc += w.pmf[t, i, k]
        if found == 0 and u < acc:
            chosen = k
            found = 1
    w.strategy[t, i] = chosen


@ti.func
def _func_opiga_clock(w: ti.template(), t, i, step):
    """Strategy-duration boundary: the +-step PMF update, then a fresh strategy."""
    window = w.ip[IP_WINDOW]
    if step % window == 0:
        if step > 0:
            s = w.strategy[t, i]
            delta = w.fp[FP_PMF_STEP]
            if w.found_win[t, i] == 0:
                delta = -delta
            w.pmf[t, i, s] = w.pmf[t, i, s] + delta
            _func_pmf_normalise(w, t, i)
            w.events[t, i] |= EV_STRATEGY_END
        _func_pmf_resample(w, t, i, step, S_RESAMPLE_WINDOW)
        w.found_win[t, i] = 0
        w.turn_sign[t, i] = (
            1 if _func_uniform(w.tseed[t], w.rid[t, i], step, S_CIRCLE_DIR) < 0.5 else -1
        )


@ti.func
def _func_opiga_search(w: ti.template(), t, i, step):
    """Energy bookkeeping and the current strategy's heading, while searching."""
    w.energy[t, i] -= w.penalty[t, i] * w.fp[FP_DT]
    if w.energy[t, i] <= 0.0 and w.penalty[t, i] > 0.0:
        w.pmf[t, i, FORWARD] = w.pmf[t, i, FORWARD] * w.fp[FP_BOOST]
        _func_pmf_normalise(w, t, i)
        _func_pmf_resample(w, t, i, step, S_RESAMPLE_ENERGY)
        w.energy[t, i] = w.e0[t, i]
        w.events[t, i] |= EV_ENERGY_OUT
    s = w.strategy[t, i]
    window = w.ip[IP_WINDOW]
    quarter = ti.max(window // 4, 1)
    k = step % window
    if s == CIRCULAR:
        if k > 0 and k % quarter == 0:
            d = w.dirv[t, i]
            w.dirv[t, i] = _func_left(d) if w.turn_sign[t, i] > 0 else _func_right(d)
    elif s == CORRELATED:
        if step % w.ip[IP_CRW_EVERY] == 0:
            _func_crw_turn(w, t, i, step)


@ti.func
def _func_opiga_find(w: ti.template(), t, i, step):
    """Algorithm 2 lines 13-19: a picked-up object updates energy, counts and PMF."""
    s = w.strategy[t, i]
    w.energy[t, i] += w.e0[t, i]
    w.succ[t, i, s] += 1
    w.found[t, i] += 1
    w.found_win[t, i] = 1
    if w.found[t, i] < w.threshold[t, i]:
        w.pmf[t, i, s] = w.pmf[t, i, s] * w.fp[FP_BOOST]
        _func_pmf_normalise(w, t, i)
        w.energy[t, i] = w.e0[t, i]
    else:
        for k in ti.static(range(N_STRATEGIES)):
            w.pmf[t, i, k] = ti.cast(w.succ[t, i, k], ti.f32)
        _func_pmf_normalise(w, t, i)
    _func_pmf_resample(w, t, i, step, S_RESAMPLE_FIND)


# ---------------------------------------------------------------- Levy walk
@ti.func
def _func_levy_search(w: ti.template(), t, i, step):
    if w.run_left[t, i] <= 0.0:
        u = _func_uniform(w.tseed[t], w.rid[t, i], step, S_LEVY_LEN)
        lo = w.fp[FP_LEVY_MIN]
        hi = w.fp[FP_LEVY_MAX]
        a = w.fp[FP_LEVY_MU] - 1.0
        # Inverse CDF of the power law p(l) ~ l^-mu truncated to [lo, hi].
        tail = ti.pow(lo / hi, a)
        w.run_left[t, i] = lo * ti.pow(1.0 - u * (1.0 - tail), -1.0 / a)
        u = _func_uniform(w.tseed[t], w.rid[t, i], step, S_LEVY_DIR)
        if w.ip[IP_COMPASS] == 1:
            w.dirv[t, i] = _func_compass_angle(u)
        else:
            angle = 2.0 * math.pi * u
            w.dirv[t, i] = ti.Vector([ti.cos(angle), ti.sin(angle)])
        if step > 0:
            w.events[t, i] |= EV_RUN_DONE


# ---------------------------------------------------------------- LAS
@ti.func
def _func_las_cell(w: ti.template(), p):
    n = w.ip[IP_LAS_CELLS]
    inv = 1.0 / w.fp[FP_LAS_CELL]
    cx = ti.min(ti.max(ti.cast(ti.floor(p[0] * inv), ti.i32), 0), n - 1)
    cy = ti.min(ti.max(ti.cast(ti.floor(p[1] * inv), ti.i32), 0), n - 1)
    return cy * n + cx


@ti.func
def _func_las_choose(w: ti.template(), t, i, step):
    """Sample a target cell from the robot's probability vector and start travelling."""
    n_cells = w.ip[IP_LAS_CELLS] * w.ip[IP_LAS_CELLS]
    u = _func_uniform(w.tseed[t], w.rid[t, i], step, S_LAS_TARGET)
    chosen = n_cells - 1
    acc = 0.0
    for c in range(n_cells):
        acc += w.las_p[t, i, c]
        if u < acc:
            chosen = c
            break
    w.las_target[t, i] = chosen
    w.las_phase[t, i] = LAS_TRAVEL
    w.las_timer[t, i] = w.ip[IP_LAS_TIMEOUT]


@ti.func
def _func_las_reward(w: ti.template(), t, i, target):
    a = w.fp[FP_LAS_A]
    for c in range(w.ip[IP_LAS_CELLS] * w.ip[IP_LAS_CELLS]):
        p = w.las_p[t, i, c]
        w.las_p[t, i, c] = p + a * (1.0 - p) if c == target else p * (1.0 - a)


@ti.func
def _func_las_penalise(w: ti.template(), t, i, target):
    b = w.fp[FP_LAS_B]
    n_cells = w.ip[IP_LAS_CELLS] * w.ip[IP_LAS_CELLS]
    for c in range(n_cells):
        p = w.las_p[t, i, c]
        if c == target:
            w.las_p[t, i, c] = (1.0 - b) * p
        else:
            w.las_p[t, i, c] = b / (n_cells - 1) + (1.0 - b) * p


@ti.func
def _func_las_search(w: ti.template(), t, i, step):
    p = w.pos[t, i]
    if w.las_phase[t, i] == LAS_TRAVEL:
        target = w.las_target[t, i]
        if _func_las_cell(w, p) == target:
            w.las_phase[t, i] = LAS_DWELL
            w.las_timer[t, i] = w.ip[IP_LAS_DWELL]
            w.events[t, i] |= EV_ARRIVED
        else:
            w.las_timer[t, i] -= 1
            if w.las_timer[t, i] <= 0:
                _func_las_choose(w, t, i, step)
            elif w.avoid_timer[t, i] == 0:
                n = w.ip[IP_LAS_CELLS]
                h = w.fp[FP_LAS_CELL]
                goal = ti.Vector([(target % n + 0.5) * h, (target // n + 0.5) * h])
                _func_steer(w, t, i, goal - p)
    if w.las_phase[t, i] == LAS_DWELL:
        target = w.las_target[t, i]
        if _func_las_cell(w, p) != target:
            if w.avoid_timer[t, i] == 0:  # the CRW left the cell: head back in
                n = w.ip[IP_LAS_CELLS]
                h = w.fp[FP_LAS_CELL]
                goal = ti.Vector([(target % n + 0.5) * h, (target // n + 0.5) * h])
                _func_steer(w, t, i, goal - p)
        elif step % w.ip[IP_CRW_EVERY] == 0:
            _func_crw_turn(w, t, i, step)
        w.las_timer[t, i] -= 1
        if w.las_timer[t, i] <= 0:
            _func_las_penalise(w, t, i, w.las_target[t, i])
            _func_las_choose(w, t, i, step)


@ti.func
def _func_las_find(w: ti.template(), t, i, obj_xy):
    """A find inside the target cell rewards that cell."""
    target = w.las_target[t, i]
    if _func_las_cell(w, obj_xy) == target:
        _func_las_reward(w, t, i, target)


# ---------------------------------------------------------------- SCAAM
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


# ---------------------------------------------------------------- dispatch
@ti.func
def _func_clock(w: ti.template(), t, i, step, ctrl: ti.template()):
    """Per-step controller work independent of the robot's state."""
    if ti.static(ctrl == CTRL_OPIGA):
        _func_opiga_clock(w, t, i, step)


@ti.func
def _func_search(w: ti.template(), t, i, step, ctrl: ti.template()):
    """The search heading for a robot in the SEARCHING state."""
    if ti.static(ctrl == CTRL_CRW):
        if step % w.ip[IP_CRW_EVERY] == 0:
            _func_crw_turn(w, t, i, step)
    elif ti.static(ctrl == CTRL_LEVY):
        _func_levy_search(w, t, i, step)
    elif ti.static(ctrl == CTRL_OPIGA):
        _func_opiga_search(w, t, i, step)
    elif ti.static(ctrl == CTRL_LAS):
        _func_las_search(w, t, i, step)
    elif ti.static(ctrl == CTRL_SCAAM):
        _func_scaam_search(w, t, i, step)


@ti.func
def _func_on_pickup(w: ti.template(), t, i, step, obj_xy, ctrl: ti.template()):
    if ti.static(ctrl == CTRL_OPIGA):
        _func_opiga_find(w, t, i, step)
    elif ti.static(ctrl == CTRL_LAS):
        _func_las_find(w, t, i, obj_xy)


@ti.func
def _func_on_drop(w: ti.template(), t, i, step, ctrl: ti.template()):
    if ti.static(ctrl == CTRL_LAS):
        _func_las_choose(w, t, i, step)


@ti.func
def _func_moved(w: ti.template(), t, i, dist, ctrl: ti.template()):
    """Distance (m) a searching robot just travelled (Levy run bookkeeping)."""
    if ti.static(ctrl == CTRL_LEVY):
        if w.state[t, i] == SEARCHING:
            w.run_left[t, i] -= dist
