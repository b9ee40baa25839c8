"""The per-robot physics of one time step, written once for both schedules.

A step has three phases; each reads only what earlier phases (or steps) wrote,
so the fused schedule (serial over robots) and the per-step schedule (parallel
over robots) give the same result:

1. `_func_sense`: proximity rays (walls, buildings, robots), the contact flag
   (body within the collision distance of an obstacle or robot, so any
   sensor reading under it is contact too, whatever the heading; released
   only past a larger distance), LED
   encounters (onset of a pair within range) with the fitness exchange, the
   controller's `sensed` hook (SCAAM marks).
2. `_func_act`: collision counting (rising edge), controller clocks, pickup
   candidate and claim (lowest robot id wins), camera detection, steering,
   obstacle avoidance, motion, drop in the nest.
3. `_func_resolve`: the robot that won its claim takes the object.

Spatial worlds find neighbours through a cell list rebuilt every step by a
counting sort (`_func_count`, `_func_column_total`, `_func_column_starts`,
or on CPU the serial `_func_count_trial`; then `_func_scatter`): each
robot's position, previous position, fitness and id are copied, sorted by
cell, into a snapshot that phase 1 reads, so no cell has a capacity to
overflow and a robot may move while others still sense it.

Fields are indexed [trial, robot]; positions are metres in the arena frame.
"""

import math

from .backend import ti
from .codes import (
    ABLATE_OBJECTS,
    ABLATE_PAIRS,
    ABLATE_RAYS,
    APPROACHING,
    EV_COLLISION,
    EV_DROP,
    EV_ENCOUNTER,
    EV_PICKUP,
    FP_AVOID_DIST,
    FP_CAMERA_COS,
    FP_CAMERA_RANGE,
    FP_CAMERA_SIN,
    FP_COLLISION_DIST,
    FP_CONTACT_RELEASE,
    FP_DT,
    FP_LED_RANGE,
    FP_NAV_CELL,
    FP_NAV_CELL_INV,
    FP_NEST_R,
    FP_NEST_X,
    FP_NEST_Y,
    FP_OBJ_BIN_INV,
    FP_PAIR_REACH,
    FP_PICKUP_DIST,
    FP_RADIUS,
    FP_RECOGNISE,
    FP_ROBOT_BIN_INV,
    FP_SENSOR_RANGE,
    HOMING,
    IP_AVOID_HOLD,
    IP_COMPASS,
    IP_ENCOUNTERS_ON,
    IP_NAV_N,
    IP_OBJ_BINS,
    IP_ROBOT_BINS,
    S_AVOID,
    S_BLOCKED,
    S_RECOGNISE,
    SEARCHING,
)
from .geometry import (
    SQRT_HALF,
    _func_axis_leg,
    _func_bin,
    _func_block_runs,
    _func_clearance,
    _func_compass_angle,
    _func_left,
    _func_ray_circle,
    _func_right,
    _func_rotate,
    _func_trace_static,
)
from .rng import _func_uniform
from .steering import _func_steer

NO_CLAIM = 2**30
STUCK_TURNS = 3
# Compass homing: a leg ends when the homing direction keeps under 5 % of itself along
# the heading (the heading is within about 3 degrees of perpendicular to it).
HOME_LEG_TOL = 0.05


@ti.func
def _func_encounter(w: ti.template(), t, i, f_j, r_j, ctrl: ti.template()):
    """Robot i sees the LED of robot r_j (fitness f_j): count it, tell the controller."""
    w.encounters[t, i] += 1
    w.events[t, i] |= EV_ENCOUNTER
    ctrl.met(w, t, i, f_j, r_j)


@ti.func
def _func_rays(w: ti.template(), p, d_f):
    """Origins (on the body surface) and unit directions of the left, front and right
    proximity rays of a robot at p heading d_f."""
    radius = w.fp[FP_RADIUS]
    d_l = _func_rotate(d_f, SQRT_HALF, SQRT_HALF)
    d_r = _func_rotate(d_f, SQRT_HALF, -SQRT_HALF)
    return p + radius * d_l, p + radius * d_f, p + radius * d_r, d_l, d_r


@ti.func
def _func_pair_reach2(w: ti.template()):
    """Squared centre distance (m^2) under which two robots interact (the config's
    `RobotConfig.interaction_reach_m`, which also sizes the robot cells)."""
    reach = w.fp[FP_PAIR_REACH]
    return reach * reach


@ti.func
def _func_sense_near(w: ti.template(), t, i, step, p, d_f, q, q_prev, d2, rd):
    """Another robot (centre q, a step ago q_prev; squared distance d2 under
    `_func_pair_reach2`) against robot i (at p, heading d_f): i's rays and body gap,
    and whether i sees its LED come into range (the caller then calls
    `_func_encounter`). rd: i's (left, front, right) readings so far."""
    radius = w.fp[FP_RADIUS]
    srange = w.fp[FP_SENSOR_RANGE]
    led = w.fp[FP_LED_RANGE]
    o_l, o_f, o_r, d_l, d_r = _func_rays(w, p, d_f)
    gap = ti.sqrt(d2) - 2.0 * radius
    # The rays fan out within 45 degrees of the heading: a disc wholly behind the
    # body's front half cannot be hit.
    if (q - o_f).dot(d_f) > -2.0 * radius:
        rd[0] = ti.min(rd[0], _func_ray_circle(o_l, d_l, q, radius, srange))
        rd[1] = ti.min(rd[1], _func_ray_circle(o_f, d_f, q, radius, srange))
        rd[2] = ti.min(rd[2], _func_ray_circle(o_r, d_r, q, radius, srange))
    onset = 0
    if w.ip[IP_ENCOUNTERS_ON] == 1 and d2 < led * led:
        dp = q_prev - w.pos_prev[t, i]
        if step == 0 or dp.dot(dp) >= led * led:
            onset = 1
    return rd, gap, onset


@ti.func
def _func_sense_begin(w: ti.template(), t, i, ablate: ti.template()):
    """Robot i's position and heading, and its readings of static obstacles: rays and the
    body's clearance."""
    lay = w.layout_of[t]
    radius = w.fp[FP_RADIUS]
    srange = w.fp[FP_SENSOR_RANGE]
    p = w.pos[t, i]
    d_f = w.dirv[t, i]
    rd = ti.Vector([srange, srange, srange])
    static_gap = _func_clearance(w, lay, p) - radius
    if not ti.static(ablate & ABLATE_RAYS) and static_gap < srange:
        o_l, o_f, o_r, d_l, d_r = _func_rays(w, p, d_f)
        rd[0] = _func_trace_static(w, lay, o_l, d_l, srange)
        rd[1] = _func_trace_static(w, lay, o_f, d_f, srange)
        rd[2] = _func_trace_static(w, lay, o_r, d_r, srange)
    return p, d_f, rd, static_gap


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
    ctrl.sensed(w, t, i, step)


@ti.func
def _func_sense(w: ti.template(), t, i, step, n, ctrl: ti.template(), ablate: ti.template()):
    """Phase 1 for one robot, with an all-pairs loop over the trial's n robots."""
    p, d_f, rd, static_gap = _func_sense_begin(w, t, i, ablate)
    gap = static_gap
    reach2 = _func_pair_reach2(w)
    for j in range(0 if ti.static(ablate & ABLATE_PAIRS) else n):
        q = w.pos[t, j]
        dv = q - p
        d2 = dv.dot(dv)
        if d2 < reach2 and j != i:
            rd, g, onset = _func_sense_near(w, t, i, step, p, d_f, q, w.pos_prev[t, j], d2, rd)
            gap = ti.min(gap, g)
            if onset == 1:
                _func_encounter(w, t, i, ctrl.fitness(w, t, j), w.rid[t, j], ctrl)
    _func_sense_end(w, t, i, step, rd, gap, ctrl)


@ti.func
def _func_sense_cells(w: ti.template(), t, i, step, ctrl: ti.template()):
    """Phase 1 for one robot, neighbours from the trial's sorted cell list (2 x 2 cells).

    Same result as `_func_sense`: cells are at least twice the interaction
    reach wide, and every accumulation is order-independent. Neighbours are
    read from the snapshot the cell list took at the step's start, so robots
    may move (phase 2) while others still sense.
    """
    p, d_f, rd, static_gap = _func_sense_begin(w, t, i, 0)
    gap = static_gap
    reach2 = _func_pair_reach2(w)
    # The block holds robot i itself, at place `me` of its slots: the loop steps over
    # it without a test, and has one branch per robot (mispredicted branches, not
    # arithmetic, are this loop's cost). Its bounds come from the scatter, so they
    # load early, where computing them here would leave the branch waiting.
    block = w.robot_block[t, i]
    f0, c0, f1_c0, me, others = block[0], block[1], block[2], block[3], block[4]
    for k in range(others):
        u = k + 1 if k >= me else k
        s = f0 + u if u < c0 else f1_c0 + u
        q = w.snap_pos[t, s]
        dv = q - p
        d2 = dv.dot(dv)
        if d2 < reach2:
            rd, g, onset = _func_sense_near(w, t, i, step, p, d_f, q, w.snap_prev[t, s], d2, rd)
            gap = ti.min(gap, g)
            if onset == 1:
                _func_encounter(w, t, i, w.snap_fit[t, s], w.snap_rid[t, s], ctrl)
    _func_sense_end(w, t, i, step, rd, gap, ctrl)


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


@ti.func
def _func_sense_trial(w: ti.template(), t, step, n, ctrl: ti.template(), ablate: ti.template()):
    """Phase 1 for all n robots of trial t, each pair visited once (fused schedule).

    Gives exactly `_func_sense` for every robot: readings and gaps are
    min / max accumulations, and each robot still meets its partners in
    ascending id order (pairs (a, i) with a < i come first, then (i, b)).
    """
    for i in range(n):
        p, d_f, rd, static_gap = _func_sense_begin(w, t, i, ablate)
        w.reading[t, i, 0] = rd[0]
        w.reading[t, i, 1] = rd[1]
        w.reading[t, i, 2] = rd[2]
        w.gap[t, i] = static_gap
    reach2 = _func_pair_reach2(w)
    for a in range(0 if ti.static(ablate & ABLATE_PAIRS) else n):
        p = w.pos[t, a]
        for b in range(a + 1, n):
            q = w.pos[t, b]
            dv = q - p
            d2 = dv.dot(dv)
            if d2 < reach2:
                _func_sense_pair_into(w, t, a, b, step, p, q, d2, ctrl)
                _func_sense_pair_into(w, t, b, a, step, q, p, d2, ctrl)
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
def _func_sense_pair_into(w: ti.template(), t, i, j, step, p, q, d2, ctrl: ti.template()):
    """`_func_sense_near` for robot i at p against j at q, accumulated into i's fields."""
    d_f = w.dirv[t, i]
    rd = ti.Vector([w.reading[t, i, 0], w.reading[t, i, 1], w.reading[t, i, 2]])
    rd, g, onset = _func_sense_near(w, t, i, step, p, d_f, q, w.pos_prev[t, j], d2, rd)
    w.reading[t, i, 0] = rd[0]
    w.reading[t, i, 1] = rd[1]
    w.reading[t, i, 2] = rd[2]
    w.gap[t, i] = ti.min(w.gap[t, i], g)
    if onset == 1:
        _func_encounter(w, t, i, ctrl.fitness(w, t, j), w.rid[t, j], ctrl)


@ti.func
def _func_line_of_sight(w: ti.template(), lay, p, q):
    """True when no static obstacle lies on the segment p -> q (always, between two
    points of an arena without buildings: the walls bound a convex square)."""
    free = 1
    if w.has_buildings[lay] == 1:
        dv = q - p
        dist = dv.norm()
        if dist > 1e-6:
            free = 1 if _func_trace_static(w, lay, p, dv / dist, dist) >= dist - 1e-3 else 0
    return free


@ti.func
def _func_home_direction(w: ti.template(), lay, p):
    """Unit vector a homing robot follows: straight at the nest without buildings,
    else the layout's homing grid (opiga_ti.geometry.home_direction_grid; spatial
    worlds: its byte codes, opiga_ti.geometry.home_direction_codes)."""
    nest = ti.Vector([w.fp[FP_NEST_X], w.fp[FP_NEST_Y]])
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
def _func_recognised(w: ti.template(), t, i, step, o, target):
    """1 if robot i recognises object o this step: always with FP_RECOGNISE = 1, and
    always its approach target (recognised when first seen); else with probability
    FP_RECOGNISE, one draw per robot, step and object."""
    known = 1
    chance = w.fp[FP_RECOGNISE]
    if chance < 1.0 and o != target:
        if _func_uniform(w.tseed[t], w.rid[t, i], step, S_RECOGNISE + o) >= chance:
            known = 0
    return known


@ti.func
def _func_consider_object(
    w: ti.template(),
    t,
    i,
    step,
    target,
    o,
    q,
    p,
    d_old,
    state,
    cam_cos,
    reach2,
    best_pick,
    candidate,
    best_seen,
    seen,
):
    """Object o (at q) as a pickup candidate (nearest within reach) or a camera sighting
    (nearest in the field of view); ties go to the lower index, whatever the scan order.
    reach2: the larger of the squared pickup and camera ranges (m^2); target: the
    robot's approach target or -1. Only a recognised object counts (`_func_recognised`)."""
    dv = q - p
    d2 = dv.dot(dv)
    if d2 < reach2:
        pick = (d2 < best_pick) | ((d2 == best_pick) & (o < candidate))
        view = (state == SEARCHING) & ((d2 < best_seen) | ((d2 == best_seen) & (o < seen)))
        if (pick | view) & (w.taken_by[t, o] < 0):
            if _func_recognised(w, t, i, step, o, target) == 1:
                if pick:
                    best_pick = d2
                    candidate = o
                elif dv.dot(d_old) >= cam_cos * ti.sqrt(d2):
                    best_seen = d2
                    seen = o
    return best_pick, candidate, best_seen, seen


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
        w.collisions[t, i] += 1
        w.e_g[t, i] += 1
        w.events[t, i] |= EV_COLLISION
    w.contact_prev[t, i] = contact

    ctrl.clock(w, t, i, step)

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
        target = w.target[t, i] if state == APPROACHING else -1
        best_seen = cam2
        reach2 = ti.max(pick2, cam2)
        if ti.static(not ablate & ABLATE_OBJECTS):
            if w.n_left[t] > 0:
                # Spatial worlds: objects are numbered in bin order, so one run of
                # memory per column of bins under the box that holds the pickup disc
                # and the view. Grid worlds: one run, every object.
                x0, x1, y0, y1, n_bins = 0, 0, 0, 0, 0
                if ti.static(w.spatial):
                    lo, hi = _func_scan_box(w, p, d_old, state)
                    inv = w.fp[FP_OBJ_BIN_INV]
                    n_bins = w.ip[IP_OBJ_BINS]
                    x0, y0 = _func_bin(lo, inv, n_bins)
                    x1, y1 = _func_bin(hi, inv, n_bins)
                for x in range(x0, x1 + 1):
                    first, last = 0, w.n_obj[lay]
                    if ti.static(w.spatial):
                        first = w.obj_start[lay, x * n_bins + y0]
                        last = w.obj_start[lay, x * n_bins + y1 + 1]
                    for o in range(first, last):
                        best_pick, candidate, best_seen, seen = _func_consider_object(
                            w,
                            t,
                            i,
                            step,
                            target,
                            o,
                            w.obj[lay, o],
                            p,
                            d_old,
                            state,
                            cam_cos,
                            reach2,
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
    ctrl.moved(w, t, i, moved)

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
            ctrl.on_drop(w, t, i, step)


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
            ctrl.on_pickup(w, t, i, step, w.obj[w.layout_of[t], o])
