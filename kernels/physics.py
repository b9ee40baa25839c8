"""The per-robot physics of one time step, written once for both schedules.

A step has three phases; each reads only what earlier phases (or steps) wrote,
so the fused schedule (serial over robots) and the per-step schedule (parallel
over robots) give the same result:

1. `_func_sense`: proximity rays (walls, buildings, robots), the contact flag
   (body within the collision distance of an obstacle or robot, so any
   sensor reading under it is contact too, whatever the heading; released
   only past a larger distance), LED
   encounters (onset of a pair within range) with the fitness exchange, SCAAM marks.
2. `_func_act`: collision counting (rising edge), controller clocks, pickup
   candidate and claim (lowest robot id wins), camera detection, steering,
   obstacle avoidance, motion, drop in the nest.
3. `_func_resolve`: the robot that won its claim takes the object.

Fields are indexed [trial, robot]; positions are metres in the arena frame.
"""

import math

from .backend import ti
from .codes import (
    ABLATE_OBJECTS,
    ABLATE_PAIRS,
    ABLATE_RAYS,
    APPROACHING,
    CTRL_SCAAM,
    EV_COLLISION,
    EV_DROP,
    EV_ENCOUNTER,
    EV_PICKUP,
    FP_ALPHA_COLLECT,
    FP_ALPHA_COLLISION,
    FP_AVOID_DIST,
    FP_CAMERA_COS,
    FP_CAMERA_RANGE,
    FP_COLLISION_DIST,
    FP_CONTACT_RELEASE,
    FP_DT,
    FP_LED_RANGE,
    FP_NAV_CELL_INV,
    FP_NEST_R,
    FP_NEST_X,
    FP_NEST_Y,
    FP_OBJ_BIN_INV,
    FP_PICKUP_DIST,
    FP_RADIUS,
    FP_ROBOT_BIN_INV,
    FP_SENSOR_RANGE,
    HOMING,
    IP_AVOID_HOLD,
    IP_ENCOUNTERS_ON,
    IP_NAV_N,
    IP_OBJ_BINS,
    IP_ROBOT_BINS,
    S_AVOID,
    S_BLOCKED,
    SEARCHING,
)
from .geometry import (
    SQRT_HALF,
    _func_bin,
    _func_clearance,
    _func_left,
    _func_near_block,
    _func_ray_circle,
    _func_right,
    _func_rotate,
    _func_trace_static,
)
from .rng import _func_uniform
from .steering import (
    _func_clock,
    _func_moved,
    _func_on_drop,
    _func_on_pickup,
    _func_scaam_mark,
    _func_search,
)

NO_CLAIM = 2**30
STUCK_TURNS = 3


@ti.func
def _func_fitness(w: ti.template(), t, j):
    """F = a1 c_g + a2 / e_g (a1 c_g when e_g = 0): the paper's fitness, as printed."""
    f = w.fp[FP_ALPHA_COLLECT] * ti.cast(w.c_g[t, j], ti.f32)
    if w.e_g[t, j] > 0:
        f += w.fp[FP_ALPHA_COLLISION] / ti.cast(w.e_g[t, j], ti.f32)
    return f


@ti.func
def _func_encounter(w: ti.template(), t, i, j):
    """Robot i sees robot j's LED: count it and remember j if fitter than all met so far."""
    w.encounters[t, i] += 1
    w.enc_g[t, i] += 1
    w.events[t, i] |= EV_ENCOUNTER
    f_i = _func_fitness(w, t, i)
    f_j = _func_fitness(w, t, j)
    if f_j > f_i:
        w.enc_fit_g[t, i] += 1
        # Equal fitness: the lower id, so the result does not depend on meeting order.
        r_j = w.rid[t, j]
        if f_j > w.mate_f[t, i] or (f_j == w.mate_f[t, i] and r_j < w.mate[t, i]):
            w.mate[t, i] = r_j
            w.mate_f[t, i] = f_j


@ti.func
def _func_sense_near(w: ti.template(), t, i, j, step, q, d2, o_l, o_f, o_r, d_l, d_f, d_r, rd):
    """Robot j (centre q, squared distance d2 < (2 r + range)^2) against robot i:
    its rays, contact and LED encounter. rd: i's (left, front, right) readings so far."""
    radius = w.fp[FP_RADIUS]
    srange = w.fp[FP_SENSOR_RANGE]
    led = w.fp[FP_LED_RANGE]
    gap = ti.sqrt(d2) - 2.0 * radius
    # The rays fan out within 45 degrees of the heading: a disc wholly behind the
    # body's front half cannot be hit.
    if (q - o_f).dot(d_f) > -2.0 * radius:
        rd[0] = ti.min(rd[0], _func_ray_circle(o_l, d_l, q, radius, srange))
        rd[1] = ti.min(rd[1], _func_ray_circle(o_f, d_f, q, radius, srange))
        rd[2] = ti.min(rd[2], _func_ray_circle(o_r, d_r, q, radius, srange))
    if w.ip[IP_ENCOUNTERS_ON] == 1 and d2 < led * led:
        dp = w.pos_prev[t, j] - w.pos_prev[t, i]
        if step == 0 or dp.dot(dp) >= led * led:
            _func_encounter(w, t, i, j)
    return rd, gap


@ti.func
def _func_sense_begin(w: ti.template(), t, i, ablate: ti.template()):
    """Ray origins (on the body surface), directions and the static-obstacle readings."""
    lay = w.layout_of[t]
    radius = w.fp[FP_RADIUS]
    srange = w.fp[FP_SENSOR_RANGE]
    p = w.pos[t, i]
    d_f = w.dirv[t, i]
    d_l = _func_rotate(d_f, SQRT_HALF, SQRT_HALF)
    d_r = _func_rotate(d_f, SQRT_HALF, -SQRT_HALF)
    o_l = p + radius * d_l
    o_f = p + radius * d_f
    o_r = p + radius * d_r
    rd = ti.Vector([srange, srange, srange])
    static_gap = _func_clearance(w, lay, p) - radius
    if not ti.static(ablate & ABLATE_RAYS) and static_gap < srange:
        rd[0] = _func_trace_static(w, lay, o_l, d_l, srange)
        rd[1] = _func_trace_static(w, lay, o_f, d_f, srange)
        rd[2] = _func_trace_static(w, lay, o_r, d_r, srange)
    return p, o_l, o_f, o_r, d_l, d_f, d_r, rd, static_gap


@ti.func
def _func_sense_end(w: ti.template(), t, i, step, rd, gap, ctrl: ti.template()):
    """Store readings; contact starts under the collision distance and ends only past
    the release distance, so a robot sliding along a wall makes one contact."""
    contact = 0
    if gap < w.fp[FP_COLLISION_DIST]:
        contact = 1
    elif w.contact_prev[t, i] == 1 and gap < w.fp[FP_CONTACT_RELEASE]:
        contact = 1
    w.reading[t, i, 0] = rd[0]
    w.reading[t, i, 1] = rd[1]
    w.reading[t, i, 2] = rd[2]
    w.contact[t, i] = contact
    if ti.static(ctrl == CTRL_SCAAM):
        _func_scaam_mark(w, t, i, step)


@ti.func
def _func_sense(w: ti.template(), t, i, step, n, ctrl: ti.template(), ablate: ti.template()):
    """Phase 1 for one robot, with an all-pairs loop over the trial's n robots."""
    p, o_l, o_f, o_r, d_l, d_f, d_r, rd, static_gap = _func_sense_begin(w, t, i, ablate)
    gap = static_gap
    reach = 2.0 * w.fp[FP_RADIUS] + w.fp[FP_SENSOR_RANGE]
    reach2 = reach * reach
    for j in range(0 if ti.static(ablate & ABLATE_PAIRS) else n):
        q = w.pos[t, j]
        dv = q - p
        d2 = dv.dot(dv)
        if d2 < reach2 and j != i:
            rd, g = _func_sense_near(w, t, i, j, step, q, d2, o_l, o_f, o_r, d_l, d_f, d_r, rd)
            gap = ti.min(gap, g)
    _func_sense_end(w, t, i, step, rd, gap, ctrl)


@ti.func
def _func_sense_cells(w: ti.template(), t, i, step, ctrl: ti.template()):
    """Phase 1 for one robot, neighbours from the trial's robot cell list (2 x 2 cells).

    Same result as `_func_sense`: cells are at least twice the interaction
    reach wide, and every accumulation is order-independent.
    """
    p, o_l, o_f, o_r, d_l, d_f, d_r, rd, static_gap = _func_sense_begin(w, t, i, 0)
    gap = static_gap
    reach = 2.0 * w.fp[FP_RADIUS] + w.fp[FP_SENSOR_RANGE]
    reach2 = reach * reach
    n_bins = w.ip[IP_ROBOT_BINS]
    cap = w.robot_bin.shape[3]
    inv = w.fp[FP_ROBOT_BIN_INV]
    x0, y0 = _func_near_block(p, inv, n_bins)
    for a, b in ti.static(ti.ndrange(2, 2)):
        nx = x0 + a
        ny = y0 + b
        if 0 <= nx < n_bins and 0 <= ny < n_bins:
            for k in range(ti.min(w.robot_bin_n[t, nx, ny], cap)):
                j = w.robot_bin[t, nx, ny, k]
                q = w.pos[t, j]
                dv = q - p
                d2 = dv.dot(dv)
                if d2 < reach2 and j != i:
                    rd, g = _func_sense_near(
                        w, t, i, j, step, q, d2, o_l, o_f, o_r, d_l, d_f, d_r, rd
                    )
                    gap = ti.min(gap, g)
    _func_sense_end(w, t, i, step, rd, gap, ctrl)


@ti.func
def _func_bin_clear(w: ti.template(), t, i):
    """Empty the cell robot i was last filed in (every robot of a cell writes 0)."""
    c = w.robot_cell[t, i]
    if c >= 0:
        n_bins = w.ip[IP_ROBOT_BINS]
        w.robot_bin_n[t, c // n_bins, c % n_bins] = 0


@ti.func
def _func_bin_insert(w: ti.template(), t, i):
    """File robot i in its cell; a full cell raises the trial's overflow flag."""
    n_bins = w.ip[IP_ROBOT_BINS]
    inv = w.fp[FP_ROBOT_BIN_INV]
    bx, by = _func_bin(w.pos[t, i], inv, n_bins)
    k = ti.atomic_add(w.robot_bin_n[t, bx, by], 1)
    if k < w.robot_bin.shape[3]:
        w.robot_bin[t, bx, by, k] = i
    else:
        w.bin_overflow[t] = 1
    w.robot_cell[t, i] = bx * n_bins + by


@ti.func
def _func_sense_trial(w: ti.template(), t, step, n, ctrl: ti.template(), ablate: ti.template()):
    """Phase 1 for all n robots of trial t, each pair visited once (fused schedule).

    Gives exactly `_func_sense` for every robot: readings and gaps are
    min / max accumulations, and each robot still meets its partners in
    ascending id order (pairs (a, i) with a < i come first, then (i, b)).
    """
    for i in range(n):
        p, o_l, o_f, o_r, d_l, d_f, d_r, rd, static_gap = _func_sense_begin(w, t, i, ablate)
        w.reading[t, i, 0] = rd[0]
        w.reading[t, i, 1] = rd[1]
        w.reading[t, i, 2] = rd[2]
        w.gap[t, i] = static_gap
    radius = w.fp[FP_RADIUS]
    reach = 2.0 * radius + w.fp[FP_SENSOR_RANGE]
    reach2 = reach * reach
    for a in range(0 if ti.static(ablate & ABLATE_PAIRS) else n):
        p = w.pos[t, a]
        for b in range(a + 1, n):
            q = w.pos[t, b]
            dv = q - p
            d2 = dv.dot(dv)
            if d2 < reach2:
                _func_sense_pair_into(w, t, a, b, step, p, q, d2)
                _func_sense_pair_into(w, t, b, a, step, q, p, d2)
    for i in range(n):
        _func_sense_end(
            w,
            t,
            i,
            step,
            ti.Vector([w.reading[t, i, 0], w.reading[t, i, 1], w.reading[t, i, 2]]),
            w.gap[t, i],
            ctrl,
        )


@ti.func
def _func_sense_pair_into(w: ti.template(), t, i, j, step, p, q, d2):
    """`_func_sense_near` for robot i at p against j at q, accumulated into i's fields."""
    radius = w.fp[FP_RADIUS]
    d_f = w.dirv[t, i]
    d_l = _func_rotate(d_f, SQRT_HALF, SQRT_HALF)
    d_r = _func_rotate(d_f, SQRT_HALF, -SQRT_HALF)
    rd = ti.Vector([w.reading[t, i, 0], w.reading[t, i, 1], w.reading[t, i, 2]])
    rd, g = _func_sense_near(
        w,
        t,
        i,
        j,
        step,
        q,
        d2,
        p + radius * d_l,
        p + radius * d_f,
        p + radius * d_r,
        d_l,
        d_f,
        d_r,
        rd,
    )
    w.reading[t, i, 0] = rd[0]
    w.reading[t, i, 1] = rd[1]
    w.reading[t, i, 2] = rd[2]
    w.gap[t, i] = ti.min(w.gap[t, i], g)


@ti.func
def _func_line_of_sight(w: ti.template(), lay, p, q):
    """True when no static obstacle lies on the segment p -> q."""
    dv = q - p
    dist = dv.norm()
    free = 1
    if dist > 1e-6:
        free = 1 if _func_trace_static(w, lay, p, dv / dist, dist) >= dist - 1e-3 else 0
    return free


@ti.func
def _func_home_direction(w: ti.template(), lay, p):
    """Unit vector a homing robot follows: straight at the nest without buildings,
    else the layout's homing grid (opiga_ti.geometry.home_direction_grid)."""
    nest = ti.Vector([w.fp[FP_NEST_X], w.fp[FP_NEST_Y]])
    d = (nest - p).normalized()
    if w.has_buildings[lay] == 1:
        n = w.ip[IP_NAV_N] - 1
        inv = w.fp[FP_NAV_CELL_INV]
        ix = ti.min(ti.max(ti.cast(p[0] * inv, ti.i32), 0), n)
        iy = ti.min(ti.max(ti.cast(p[1] * inv, ti.i32), 0), n)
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
        angle = 2.0 * math.pi * _func_uniform(w.tseed[t], w.rid[t, i], step, S_AVOID)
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
    w: ti.template(), t, lay, o, p, d_old, state, cam_cos, best_pick, candidate, best_seen, seen
):
    """Object o as a pickup candidate (nearest within reach) or a camera sighting
    (nearest in the field of view); ties go to the lower index, whatever the scan order."""
    if w.taken_by[t, o] < 0:
        dv = w.obj[lay, o] - p
        d2 = dv.dot(dv)
        if d2 < best_pick or (d2 == best_pick and o < candidate):
            best_pick = d2
            candidate = o
        elif state == SEARCHING and (d2 < best_seen or (d2 == best_seen and o < seen)):
            if dv.dot(d_old) >= cam_cos * ti.sqrt(d2):
                best_seen = d2
                seen = o
    return best_pick, candidate, best_seen, seen


@ti.func
def _func_act(w: ti.template(), t, i, step, ctrl: ti.template(), ablate: ti.template()):
    """Phase 2: counters, object scan and claim, steering, avoidance, motion, drop."""
    lay = w.layout_of[t]
    radius = w.fp[FP_RADIUS]
    state = w.state[t, i]

    contact = w.contact[t, i]
    if contact == 1 and w.contact_prev[t, i] == 0:
        w.collisions[t, i] += 1
        w.e_g[t, i] += 1
        w.events[t, i] |= EV_COLLISION
    w.contact_prev[t, i] = contact

    _func_clock(w, t, i, step, ctrl)

    p = w.pos[t, i]
    d_old = w.dirv[t, i]
    candidate = -1
    if state != HOMING:
        pick2 = w.fp[FP_PICKUP_DIST] * w.fp[FP_PICKUP_DIST]
        cam_range = w.fp[FP_CAMERA_RANGE]
        cam2 = cam_range * cam_range
        cam_cos = w.fp[FP_CAMERA_COS]
        best_pick = pick2
        seen = -1
        best_seen = cam2
        if ti.static(not ablate & ABLATE_OBJECTS):
            if w.n_left[t] > 0:
                if ti.static(w.spatial):
                    n_bins = w.ip[IP_OBJ_BINS]
                    inv = w.fp[FP_OBJ_BIN_INV]
                    # Bins are at least twice the camera range wide; positions are
                    # filed beside the ids, so far objects cost no random reads.
                    x0, y0 = _func_near_block(p, inv, n_bins)
                    reach2 = ti.max(cam2, pick2)
                    for nx, ny in ti.ndrange((x0, x0 + 2), (y0, y0 + 2)):
                        if 0 <= nx < n_bins and 0 <= ny < n_bins:
                            for k in range(w.obj_bin_n[lay, nx, ny]):
                                dv = w.obj_bin_pos[lay, nx, ny, k] - p
                                if dv.dot(dv) >= reach2:
                                    continue
                                o = w.obj_bin[lay, nx, ny, k]
                                best_pick, candidate, best_seen, seen = _func_consider_object(
                                    w,
                                    t,
                                    lay,
                                    o,
                                    p,
                                    d_old,
                                    state,
                                    cam_cos,
                                    best_pick,
                                    candidate,
                                    best_seen,
                                    seen,
                                )
                else:
                    for o in range(w.n_obj[lay]):
                        best_pick, candidate, best_seen, seen = _func_consider_object(
                            w,
                            t,
                            lay,
                            o,
                            p,
                            d_old,
                            state,
                            cam_cos,
                            best_pick,
                            candidate,
                            best_seen,
                            seen,
                        )
        if candidate >= 0:
            ti.atomic_min(w.claim[t, candidate], w.rid[t, i])
        elif seen >= 0:
            if _func_line_of_sight(w, lay, p, w.obj[lay, seen]) == 1:
                state = APPROACHING
                w.target[t, i] = seen
        if state == APPROACHING and w.taken_by[t, w.target[t, i]] >= 0:
            state = SEARCHING
    w.candidate[t, i] = candidate
    w.state[t, i] = state

    if state == SEARCHING:
        _func_search(w, t, i, step, ctrl)
    elif w.avoid_timer[t, i] == 0:
        goal = ti.Vector([0.0, 0.0])
        if state == APPROACHING:
            goal = (w.obj[lay, w.target[t, i]] - p).normalized()
        else:
            goal = _func_home_direction(w, lay, p)
        w.dirv[t, i] = goal

    moved = 0.0
    if w.dirv[t, i].dot(d_old) > 0.9:
        rd = ti.Vector([w.reading[t, i, 0], w.reading[t, i, 1], w.reading[t, i, 2]])
        turned = 0
        if ti.min(rd[0], rd[1], rd[2]) < w.fp[FP_AVOID_DIST]:
            turned = _func_avoid_turn(w, t, i, step, rd)
        if turned == 1:
            w.avoid_timer[t, i] = w.ip[IP_AVOID_HOLD]
            w.stuck[t, i] += 1
        else:
            step_len = w.speed[t, i] * w.fp[FP_DT]
            new_p = p + step_len * w.dirv[t, i]
            if _func_clearance(w, lay, new_p) >= radius:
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
                w.stuck[t, i] += 1
    if w.avoid_timer[t, i] > 0:
        w.avoid_timer[t, i] -= 1
    w.pos_prev[t, i] = p
    _func_moved(w, t, i, moved, ctrl)

    if state == HOMING:
        nest = ti.Vector([w.fp[FP_NEST_X], w.fp[FP_NEST_Y]])
        dn = w.pos[t, i] - nest
        if dn.dot(dn) < w.fp[FP_NEST_R] * w.fp[FP_NEST_R]:
            w.collected[t, i] += 1
            w.c_g[t, i] += 1
            w.drop_step[t, w.carried[t, i]] = step
            w.carried[t, i] = -1
            w.state[t, i] = SEARCHING
            w.dirv[t, i] = -w.dirv[t, i]
            w.events[t, i] |= EV_DROP
            _func_on_drop(w, t, i, step, ctrl)


@ti.func
def _func_resolve(w: ti.template(), t, i, step, ctrl: ti.template()):
    """Phase 3: the lowest-id claimant takes its object and heads home."""
    o = w.candidate[t, i]
    if o >= 0:
        if w.claim[t, o] == w.rid[t, i]:
            w.claim[t, o] = NO_CLAIM
            w.taken_by[t, o] = w.rid[t, i]
            w.pick_step[t, o] = step
            ti.atomic_sub(w.n_left[t], 1)
            w.pickups[t, i] += 1
            w.carried[t, i] = o
            w.state[t, i] = HOMING
            w.avoid_timer[t, i] = 0
            w.events[t, i] |= EV_PICKUP
            _func_on_pickup(w, t, i, step, w.obj[w.layout_of[t], o], ctrl)
