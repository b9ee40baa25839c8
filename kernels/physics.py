"""The per-robot physics of one time step, written once for both schedules.

A step has three phases; each reads only what earlier phases (or steps) wrote,
so the fused schedule (serial over robots) and the per-step schedule (parallel
over robots) give the same result:

1. sensing (kernels/sensing.py): proximity rays, the contact flag, LED encounters
   and the controller's `sensed` hook;
2. `_func_act`: collision counting (rising edge), controller clocks, pickup
   candidate and claim (lowest robot id wins), camera detection, steering,
   obstacle avoidance, motion, drop in the nest;
3. `_func_resolve`: the robot that won its claim takes the object.

Spatial worlds file robots into a cell list first (kernels/cells.py). Fields are
indexed [trial, robot]; positions are metres in the arena frame.
"""

import math

from .backend import ti
from .codes import (
    ABLATE_OBJECTS,
    APPROACHING,
    CAND_CELLS,
    DETECT_DWELL,
    DETECT_PER_SIGHTING,
    EV_COLLISION,
    EV_DROP,
    EV_PICKUP,
    FP_AVOID_DIST,
    FP_CAMERA_COS,
    FP_CAMERA_RANGE,
    FP_CAMERA_SIN,
    FP_CAND_INV,
    FP_DT,
    FP_NAV_CELL,
    FP_NAV_CELL_INV,
    FP_NEST_R,
    FP_OBJ_BIN_INV,
    FP_PICKUP_DIST,
    FP_RADIUS,
    FP_SIDE,
    HOMING,
    IP_AVOID_HOLD,
    IP_COLLISION_STOP,
    IP_COMPASS,
    IP_DETECTION,
    IP_NAV_N,
    IP_OBJ_BINS,
    S_AVOID,
    S_BLOCKED,
    SEARCHING,
)
from .detection import (
    VIEW_MEMO_OBJECTS,
    VIEW_MEMO_VALID,
    _func_count_search,
    _func_count_sighting,
    _func_in_region,
    _func_line_of_sight,
    _func_look,
    _func_recognised,
    _func_track,
)
from .geometry import (
    _func_axis_leg,
    _func_bin,
    _func_clearance,
    _func_compass_angle,
    _func_left,
    _func_right,
    _func_rotate,
)
from .rng import _func_uniform
from .steering import _func_steer
from .work import WORK_IN_REACH, WORK_OBJECT_VISITS, WORK_SCANS, _func_work

NO_CLAIM = 2**30
STUCK_TURNS = 3
# Compass homing: a leg ends when the homing direction keeps under 5 % of itself along
# the heading (the heading is within about 3 degrees of perpendicular to it).
HOME_LEG_TOL = 0.05


@ti.func
def _func_home_nest(w: ti.template(), lay, p):
    """(index, centre) of the nest a robot at p heads for: the only one, or the one its
    homing cell names (opiga_ti.world.grids.home_grids)."""
    k = 0
    if w.n_nests[lay] > 1:
        ix, iy = _func_bin(p, w.fp[FP_NAV_CELL_INV], w.ip[IP_NAV_N])
        k = w.nest_of[lay, ix, iy]
    return k, w.nest[lay, k]


@ti.func
def _func_home_direction(w: ti.template(), lay, p):
    """Unit vector a homing robot follows: straight at its nest without buildings,
    else the layout's homing grid (opiga_ti.world.grids.home_grids; spatial
    worlds: its byte codes, opiga_ti.world.grids.home_direction_codes)."""
    _, nest = _func_home_nest(w, lay, p)
    d = (nest - p).normalized()
    if w.has_buildings[lay] == 1:
        ix, iy = _func_bin(p, w.fp[FP_NAV_CELL_INV], w.ip[IP_NAV_N])
        if ti.static(w.spatial):
            code = ti.cast(w.nav_code[lay, ix, iy], ti.i32)
            if code < 8:
                d = w.home_steps[code]
            else:
                h = w.fp[FP_NAV_CELL]
                d = (nest - ti.Vector([(ix + 0.5) * h, (iy + 0.5) * h])).normalized()
        else:
            d = w.nav[lay, ix, iy]
    return d


@ti.func
def _func_avoid_turn(w: ti.template(), t, i, step, rd):
    """Turn away from what the sensors see.

    Front blocked: 90 degrees towards the freer side (180 when all three are
    blocked). Front free, one side blocked: 90 degrees away from it. Both
    sides blocked, front free (a corridor): keep going. After
    `STUCK_TURNS` turns in a row without moving, a uniformly random heading,
    so that a robot boxed in by 90-degree turns escapes.
    """
    d = w.dirv[t, i]
    limit = w.fp[FP_AVOID_DIST]
    left_blocked = rd[0] < limit
    front_blocked = rd[1] < limit
    right_blocked = rd[2] < limit
    turned = 1
    if w.stuck[t, i] >= STUCK_TURNS:
        u = _func_uniform(w.tseed[t], w.rid[t, i], step, S_AVOID)
        if w.ip[IP_COMPASS] == 1:
            d = _func_compass_angle(u)
        else:
            angle = 2.0 * math.pi * u
            d = ti.Vector([ti.cos(angle), ti.sin(angle)])
        w.stuck[t, i] = 0
    elif front_blocked:
        if left_blocked and right_blocked:
            d = -d
        elif rd[0] > rd[2]:
            d = _func_left(d)
        elif rd[2] > rd[0]:
            d = _func_right(d)
        elif _func_uniform(w.tseed[t], w.rid[t, i], step, S_AVOID) < 0.5:
            d = _func_left(d)
        else:
            d = _func_right(d)
    elif left_blocked and not right_blocked:
        d = _func_right(d)
    elif right_blocked and not left_blocked:
        d = _func_left(d)
    else:
        turned = 0
    w.dirv[t, i] = d
    return turned


@ti.func
def _func_consider_object(
    w: ti.template(), t, i, step, lay, o, p, d_old, look, state, target, limits, best, ids, memo
):
    """Object o as a pickup candidate (nearest within reach) or a camera sighting
    (nearest in the field of view); ties go to the lower index, whatever the scan order.
    target: the approach target or -1; limits: (cos of the camera's half angle, the
    larger of the squared pickup and camera ranges in m^2). best (m^2) and ids, each
    (pick, seen, look): the nearest so far and its object (-1: none). Only a recognised
    object counts (`_func_recognised`). Dwell detection also keeps the nearest untaken
    object where the robot looks (`look`). memo: (the robot's `view_memo` at the step's
    start, the one this scan writes); returns (best, ids, memo)."""
    q = w.obj[lay, o]
    dv = q - p
    d2 = dv.dot(dv)
    _func_work(w, t, i, WORK_OBJECT_VISITS, 1)
    if d2 < limits[1]:
        _func_work(w, t, i, WORK_IN_REACH, 1)
        vis_now, vis_prev = -1, -1
        if state == SEARCHING and w.taken_by[t, o] < 0:
            vis_now, vis_prev = _func_count_sighting(w, t, i, step, lay, o, q, p, look, memo[0])
            if vis_now == 1 and o < VIEW_MEMO_OBJECTS:
                memo[1] = memo[1] | (1 << o)
        pick = (d2 < best[0]) | ((d2 == best[0]) & (o < ids[0]))
        view = (state == SEARCHING) & ((d2 < best[1]) | ((d2 == best[1]) & (o < ids[1])))
        if (pick | view) & (w.taken_by[t, o] < 0):
            if _func_recognised(w, t, i, step, lay, o, q, target, p, look, vis_now, vis_prev) == 1:
                if pick:
                    best[0] = d2
                    ids[0] = o
                elif dv.dot(d_old) >= limits[0] * ti.sqrt(d2):
                    best[1] = d2
                    ids[1] = o
        if w.ip[IP_DETECTION] == DETECT_DWELL:
            nearer = (d2 < best[2]) | ((d2 == best[2]) & (o < ids[2]))
            if nearer & (w.taken_by[t, o] < 0):
                if _func_in_region(w, p, look, q) > 0:
                    best[2] = d2
                    ids[2] = o
    return best, ids, memo


@ti.func
def _func_candidates(w: ti.template(), lay, cx, cy, inside, k):
    """Word k (u32) of the bit set of the objects a robot in candidate cell (cx, cy) of a
    grid world may reach (`obj_cand`, opiga_ti.sim.scene.object_candidates): every
    object of the layout within reach of some point of the cell. A robot outside the
    arena (inside == 0) gets every object of the layout."""
    bits = w.obj_cand[lay, cx, cy, k]
    if inside == 0:
        n = w.n_obj[lay] - 32 * k
        bits = ti.u32(0xFFFFFFFF) if n >= 32 else (ti.u32(1) << ti.cast(n, ti.u32)) - ti.u32(1)
    return bits


@ti.func
def _func_scan_box(w: ti.template(), p, d, state):
    """Corners (lo, hi) of a box holding every object a robot at p heading d may pick up
    (the pickup disc) or, when searching, see (the camera's sector: its apex, both
    ends of its arc, and the arc's extreme points along the axes it spans), padded by a
    millimetre against rounding."""
    pick = w.fp[FP_PICKUP_DIST]
    lo = p - pick
    hi = p + pick
    if state == SEARCHING:
        r = w.fp[FP_CAMERA_RANGE]
        c = w.fp[FP_CAMERA_COS]
        s = w.fp[FP_CAMERA_SIN]
        for e in ti.static(range(2)):
            end = p + r * _func_rotate(d, c, s if e == 0 else -s)
            lo = ti.min(lo, end)
            hi = ti.max(hi, end)
        for a in ti.static(range(2)):
            if d[a] >= c:
                hi[a] = ti.max(hi[a], p[a] + r)
            if -d[a] >= c:
                lo[a] = ti.min(lo[a], p[a] - r)
    return lo - 1e-3, hi + 1e-3


@ti.func
def _func_act(w: ti.template(), t, i, step, ctrl: ti.template(), ablate: ti.template()):
    """Phase 2: counters, object scan and claim, steering, avoidance, motion, drop."""
    lay = w.layout_of[t]
    radius = w.fp[FP_RADIUS]
    state = w.state[t, i]

    contact = w.contact[t, i]
    if contact == 1 and w.contact_prev[t, i] == 0:
        w.collisions[t, i] = w.collisions[t, i] + 1
        w.e_g[t, i] = w.e_g[t, i] + 1
        w.events[t, i] = w.events[t, i] | EV_COLLISION
        w.stop_timer[t, i] = w.ip[IP_COLLISION_STOP]
    w.contact_prev[t, i] = contact
    # After a collision onset the robot stands still (robot.collision_stop_s): it neither
    # turns nor moves, nor is its controller asked to search; its clock runs, and it
    # still sees and picks up objects.
    stopped = 0
    if w.stop_timer[t, i] > 0:
        w.stop_timer[t, i] = w.stop_timer[t, i] - 1
        stopped = 1

    ctrl.clock(w, t, i, step)

    p = w.pos[t, i]
    d_old = w.dirv[t, i]
    look = _func_look(state, d_old)
    looked = -1
    candidate = -1
    memo_out = 0  # `view_memo` for the next step: none unless a searching robot scans
    if state != HOMING:
        pick2 = w.fp[FP_PICKUP_DIST] * w.fp[FP_PICKUP_DIST]
        cam_range = w.fp[FP_CAMERA_RANGE]
        cam2 = cam_range * cam_range
        target = w.target[t, i] if state == APPROACHING else -1
        reach2 = ti.max(pick2, cam2)
        limits = ti.Vector([w.fp[FP_CAMERA_COS], reach2])
        best = ti.Vector([pick2, cam2, reach2])  # m^2: pickup, camera, dwell look
        ids = ti.Vector([-1, -1, -1])
        if ti.static(not ablate & ABLATE_OBJECTS):
            if w.n_left[t] > 0:
                _func_work(w, t, i, WORK_SCANS, 1)
                # What is in view this step, for the next (`_func_in_view_before`): a
                # complete set where the robot searches (its look is its heading).
                memo = ti.Vector([w.view_memo[t, i], VIEW_MEMO_VALID if state == SEARCHING else 0])
                if ti.static(w.spatial):
                    # Objects are numbered in bin order: one run of memory per column of
                    # bins under the box that holds the pickup disc and the view.
                    lo, hi = _func_scan_box(w, p, d_old, state)
                    inv = w.fp[FP_OBJ_BIN_INV]
                    n_bins = w.ip[IP_OBJ_BINS]
                    x0, y0 = _func_bin(lo, inv, n_bins)
                    x1, y1 = _func_bin(hi, inv, n_bins)
                    for x in range(x0, x1 + 1):
                        first = w.obj_start[lay, x * n_bins + y0]
                        for o in range(first, w.obj_start[lay, x * n_bins + y1 + 1]):
                            best, ids, memo = _func_consider_object(
                                w, t, i, step, lay, o, p, d_old, look, state, target, limits,
                                best, ids, memo,
                            )  # fmt: skip
                else:
                    # The objects of the robot's candidate cell, in ascending order.
                    cx, cy = _func_bin(p, w.fp[FP_CAND_INV], CAND_CELLS)
                    side = w.fp[FP_SIDE]
                    inside = (p[0] >= 0.0) & (p[0] <= side) & (p[1] >= 0.0) & (p[1] <= side)
                    for k in range((w.n_obj[lay] + 31) // 32):
                        bits = _func_candidates(w, lay, cx, cy, inside, k)
                        while bits != 0:
                            low = bits & (~bits + ti.u32(1))
                            # popcnt, not clz: Taichi's SPIR-V (Vulkan) code for clz fails
                            o = 32 * k + ti.cast(ti.math.popcnt(low - ti.u32(1)), ti.i32)
                            bits = bits ^ low
                            best, ids, memo = _func_consider_object(
                                w, t, i, step, lay, o, p, d_old, look, state, target, limits,
                                best, ids, memo,
                            )  # fmt: skip
                memo_out = memo[1]
        candidate, seen, looked = ids[0], ids[1], ids[2]
        if candidate >= 0:
            ti.atomic_min(w.claim[t, candidate], w.rid[t, i])
        elif seen >= 0:
            if _func_line_of_sight(w, t, i, lay, p, w.obj[lay, seen]) == 1:
                state = APPROACHING
                w.target[t, i] = seen
                w.recognitions[t, i] = w.recognitions[t, i] + 1
        if state == APPROACHING and w.taken_by[t, w.target[t, i]] >= 0:
            state = SEARCHING
    w.candidate[t, i] = candidate
    w.state[t, i] = state
    w.look_prev[t, i] = look
    w.view_memo[t, i] = memo_out
    if w.ip[IP_DETECTION] == DETECT_PER_SIGHTING:
        w.sight[t, i] = look
    elif w.ip[IP_DETECTION] == DETECT_DWELL:
        _func_track(w, t, i, step, lay, p, look, looked)

    if stopped == 0:
        if state == SEARCHING:
            ctrl.search(w, t, i, step)
        elif w.avoid_timer[t, i] == 0:
            if state == APPROACHING:
                _func_steer(w, t, i, w.obj[lay, w.target[t, i]] - p)
            else:
                home = _func_home_direction(w, lay, p)
                if w.ip[IP_COMPASS] == 1:
                    home = _func_axis_leg(w.dirv[t, i], home, HOME_LEG_TOL)
                w.dirv[t, i] = home

    moved = 0.0
    if stopped == 0 and w.dirv[t, i].dot(d_old) > 0.9:
        rd = ti.Vector([w.reading[t, i, 0], w.reading[t, i, 1], w.reading[t, i, 2]])
        turned = 0
        if ti.min(rd[0], rd[1], rd[2]) < w.fp[FP_AVOID_DIST]:
            turned = _func_avoid_turn(w, t, i, step, rd)
        if turned == 1:
            w.avoid_timer[t, i] = w.ip[IP_AVOID_HOLD]
            w.stuck[t, i] = w.stuck[t, i] + 1
        else:
            step_len = w.speed[t, i] * w.fp[FP_DT]
            new_p = p + step_len * w.dirv[t, i]
            free = 1 if _func_clearance(w, lay, new_p) >= radius else 0
            for feature in ti.static(w.features):
                if free == 1:
                    free = feature.move_free(w, t, i, new_p, step_len)
            if free == 1:
                w.pos[t, i] = new_p
                moved = step_len
                w.stuck[t, i] = 0
            else:
                d = w.dirv[t, i]
                if _func_uniform(w.tseed[t], w.rid[t, i], step, S_BLOCKED) < 0.5:
                    w.dirv[t, i] = _func_left(d)
                else:
                    w.dirv[t, i] = _func_right(d)
                w.avoid_timer[t, i] = w.ip[IP_AVOID_HOLD]
                w.stuck[t, i] = w.stuck[t, i] + 1
    if state == SEARCHING:
        _func_count_search(w, t, i, d_old, moved)
    if w.avoid_timer[t, i] > 0:
        w.avoid_timer[t, i] = w.avoid_timer[t, i] - 1
    for feature in ti.static(w.features):
        feature.moved(w, t, i, step, lay)
    w.pos_prev[t, i] = p
    ctrl.moved(w, t, i, moved)

    if state == HOMING:
        k, nest = _func_home_nest(w, lay, w.pos[t, i])
        dn = w.pos[t, i] - nest
        if dn.dot(dn) < w.fp[FP_NEST_R] * w.fp[FP_NEST_R]:
            w.collected[t, i] = w.collected[t, i] + 1
            w.c_g[t, i] = w.c_g[t, i] + 1
            w.drop_step[t, w.carried[t, i]] = step
            w.drop_nest[t, w.carried[t, i]] = k
            w.carried[t, i] = -1
            w.state[t, i] = SEARCHING
            w.dirv[t, i] = -w.dirv[t, i]
            w.events[t, i] = w.events[t, i] | EV_DROP
            ctrl.on_drop(w, t, i, step)


@ti.func
def _func_resolve(w: ti.template(), t, i, step, ctrl: ti.template()):
    """Phase 3: the lowest-id claimant takes its object and heads home."""
    o = w.candidate[t, i]
    if o >= 0:
        if w.claim[t, o] == w.rid[t, i]:
            if w.state[t, i] != APPROACHING or w.target[t, i] != o:
                w.recognitions[t, i] = (
                    w.recognitions[t, i] + 1
                )  # taken without an approach: recognised now
            w.claim[t, o] = NO_CLAIM
            w.taken_by[t, o] = w.rid[t, i]
            w.pick_step[t, o] = step
            ti.atomic_sub(w.n_left[t], 1)
            w.pickups[t, i] = w.pickups[t, i] + 1
            w.carried[t, i] = o
            w.state[t, i] = HOMING
            w.avoid_timer[t, i] = 0
            w.events[t, i] = w.events[t, i] | EV_PICKUP
            ctrl.on_pickup(w, t, i, step, w.obj[w.layout_of[t], o])
