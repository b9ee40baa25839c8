"""Phase 1 of a step: what each robot senses.

Proximity rays (walls, buildings, robots), the contact flag (body within the
collision distance of an obstacle or robot, so any sensor reading under it is
contact too, whatever the heading; or, with robot.collision_sensing "sensors", a
proximity reading under it; released only past a larger distance), LED
encounters (onset of a pair within range) with the fitness exchange, and the
controller's `sensed` hook (SCAAM marks). Cars (kernels/traffic.py) are sensed with the
static obstacles: rays and contact. All pairs of a trial in grid worlds
(`_func_sense`, or `_func_sense_trial` for the fused schedule), the robot cell list's
snapshot in spatial worlds (`_func_sense_cells`).
"""

from .backend import ti
from .codes import (
    ABLATE_PAIRS,
    ABLATE_RAYS,
    COLLIDE_SENSORS,
    EV_ENCOUNTER,
    FP_COLLISION_DIST,
    FP_CONTACT_RELEASE,
    FP_LED_RANGE,
    FP_PAIR_REACH,
    FP_RADIUS,
    FP_SENSOR_RANGE,
    IP_COLLISION_SENSE,
    IP_ENCOUNTERS_ON,
)
from .geometry import _func_clearance, _func_ray_circle, _func_rays, _func_trace_three
from .work import WORK_NEAR_PAIRS, WORK_PAIR_TESTS, WORK_RAY_STEPS, WORK_RAY_TRACES, _func_work


@ti.func
def _func_encounter(w: ti.template(), t, i, f_j, r_j, ctrl: ti.template()):
    """Robot i sees the LED of robot r_j (fitness f_j): count it, tell the controller.

    Called inside the loop over neighbours, so robot i's own counters are updated
    with a plain load and store, not `+=` (an atomic in Taichi): on Mesa's lavapipe
    Vulkan device an atomic inside an inner loop ended that loop early, and skipped
    the rest of the robot's phase, in every workgroup with idle lanes (the last one
    of a launch). Each robot writes only its own slots, so the result is the same."""
    w.encounters[t, i] = w.encounters[t, i] + 1
    w.events[t, i] = w.events[t, i] | EV_ENCOUNTER
    ctrl.met(w, t, i, f_j, r_j)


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
        rd, steps = _func_trace_three(w, lay, o_l, o_f, o_r, d_l, d_f, d_r, srange)
        _func_work(w, t, i, WORK_RAY_TRACES, 3)
        _func_work(w, t, i, WORK_RAY_STEPS, steps)
    for feature in ti.static(w.features):
        rd, feature_gap = feature.sense(w, t, i, p, d_f, rd)
        static_gap = ti.min(static_gap, feature_gap)
    return p, d_f, rd, static_gap


@ti.func
def _func_sense_end(w: ti.template(), t, i, step, rd, gap, ctrl: ti.template()):
    """Store readings; contact starts under the collision distance and ends only past
    the release distance, so a robot sliding along a wall makes one contact. The
    distance is the body's gap to anything (IP_COLLISION_SENSE COLLIDE_BODY), or the
    nearest proximity reading (COLLIDE_SENSORS: what the robot itself measures, and
    what its avoidance reacts to)."""
    near = gap
    if w.ip[IP_COLLISION_SENSE] == COLLIDE_SENSORS:
        near = ti.min(rd[0], rd[1], rd[2])
    contact = 0
    if near < w.fp[FP_COLLISION_DIST]:
        contact = 1
    elif w.contact_prev[t, i] == 1 and near < w.fp[FP_CONTACT_RELEASE]:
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
        _func_work(w, t, i, WORK_PAIR_TESTS, 1)
        if d2 < reach2 and j != i:
            _func_work(w, t, i, WORK_NEAR_PAIRS, 1)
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
    _func_work(w, t, i, WORK_PAIR_TESTS, others)
    for k in range(others):
        u = k + 1 if k >= me else k
        s = f0 + u if u < c0 else f1_c0 + u
        q = w.snap_pos[t, s]
        dv = q - p
        d2 = dv.dot(dv)
        if d2 < reach2:
            _func_work(w, t, i, WORK_NEAR_PAIRS, 1)
            rd, g, onset = _func_sense_near(w, t, i, step, p, d_f, q, w.snap_prev[t, s], d2, rd)
            gap = ti.min(gap, g)
            if onset == 1:
                _func_encounter(w, t, i, w.snap_fit[t, s], w.snap_rid[t, s], ctrl)
    _func_sense_end(w, t, i, step, rd, gap, ctrl)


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
        _func_work(w, t, a, WORK_PAIR_TESTS, n - 1 - a)
        for b in range(a + 1, n):
            q = w.pos[t, b]
            dv = q - p
            d2 = dv.dot(dv)
            if d2 < reach2:
                _func_work(w, t, a, WORK_NEAR_PAIRS, 1)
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
