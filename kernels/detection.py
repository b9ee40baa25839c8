"""What a robot sees of the objects, and when it recognises one (robot.detection).

An object is in view of a robot when it lies in the pickup disc, or in the camera's
sector with a clear line of sight. Whether a robot that has it in view recognises it is
one of four detection models (`_func_recognised`); the sightings counters
(`_func_count_sighting`) record what each robot sees while it searches. Fields are
indexed [trial, robot]; positions are metres in the arena frame.
"""

from .backend import ti
from .codes import (
    APPROACHING,
    DETECT_DWELL,
    DETECT_PER_SECOND,
    DETECT_PER_SIGHTING,
    DETECT_PER_VIEWPOINT,
    FP_CAMERA_COS,
    FP_CAMERA_RANGE,
    FP_PICKUP_DIST,
    FP_RECOGNISE,
    FP_RECOGNISE_SIGHTING,
    FP_RECOGNISE_VIEWPOINT,
    FP_VIEW_CELL_INV,
    IP_DETECTION,
    IP_DWELL_STEPS,
    IP_VIEW_SHARED,
    S_RECOGNISE,
    S_SIGHTING,
    S_VIEWPOINT,
    SEARCHING,
)
from .geometry import _func_trace_static
from .rng import _func_pcg, _func_uniform
from .work import WORK_DRAWS, WORK_LOS_STEPS, WORK_LOS_TRACES, _func_work


@ti.func
def _func_line_of_sight(w: ti.template(), t, i, lay, p, q):
    """True when no static obstacle (always, between two points of an arena without
    buildings: the walls bound a convex square) and no feature (a car) blocks the
    segment p -> q."""
    free = 1
    if w.has_buildings[lay] == 1:
        dv = q - p
        dist = dv.norm()
        if dist > 1e-6:
            reach, steps = _func_trace_static(w, lay, p, dv / dist, dist)
            free = 1 if reach >= dist - 1e-3 else 0
            _func_work(w, t, i, WORK_LOS_TRACES, 1)
            _func_work(w, t, i, WORK_LOS_STEPS, steps)
    for feature in ti.static(w.features):
        if free == 1:
            free = feature.line_clear(w, t, p, q)
    return free


@ti.func
def _func_look(state, d):
    """Where a robot in `state` heading d looks for objects: d while searching (camera
    and pickup disc), d / 2 while approaching (the pickup disc only), 0 while homing
    (nothing)."""
    look = ti.Vector([0.0, 0.0])
    if state == SEARCHING:
        look = d
    elif state == APPROACHING:
        look = 0.5 * d
    return look


@ti.func
def _func_in_region(w: ti.template(), p, look, q):
    """Where an object at q lies for a robot at p looking along `look` (`_func_look`):
    1 in the pickup disc, 2 in the camera's sector (range and field of view; the line
    of sight is not tested), 0 neither."""
    dv = q - p
    d2 = dv.dot(dv)
    n2 = look.dot(look)
    pick = w.fp[FP_PICKUP_DIST]
    cam = w.fp[FP_CAMERA_RANGE]
    region = 0
    if n2 > 0.0:
        if d2 < pick * pick:
            region = 1
        elif n2 > 0.5 and d2 < cam * cam:
            if dv.dot(look) >= w.fp[FP_CAMERA_COS] * ti.sqrt(d2):
                region = 2
    return region


@ti.func
def _func_in_view(w: ti.template(), t, i, lay, p, look, q):
    """1 if an object at q is in view of a robot at p looking along `look`: in its pickup
    disc, or in its camera's sector with a clear line of sight."""
    region = _func_in_region(w, p, look, q)
    seen = 1 if region == 1 else 0
    if region == 2:
        seen = _func_line_of_sight(w, t, i, lay, p, q)
    return seen


@ti.func
def _func_sighting_draw(w: ti.template(), t, i, step, q):
    """The uniform draw of robot i's sighting, at `step`, of the object at q. Keyed on
    the object's position, not its index, so that grid and spatial worlds (which number
    objects differently) draw alike."""
    _func_work(w, t, i, WORK_DRAWS, 1)
    key = _func_pcg(ti.bit_cast(q[0], ti.u32) ^ _func_pcg(ti.bit_cast(q[1], ti.u32)))
    return _func_uniform(w.tseed[t], w.rid[t, i], step, _func_pcg(key ^ ti.u32(S_SIGHTING)))


@ti.func
def _func_view_cell(w: ti.template(), p):
    """The viewpoint a robot at p stands in: a hash (u32) of its square cell of side
    robot.view_cell_m in the arena frame."""
    c = ti.floor(p * w.fp[FP_VIEW_CELL_INV])
    cx = ti.bit_cast(ti.cast(c[0], ti.i32), ti.u32)
    cy = ti.bit_cast(ti.cast(c[1], ti.i32), ti.u32)
    return _func_pcg(cx ^ _func_pcg(cy ^ ti.u32(S_VIEWPOINT)))


@ti.func
def _func_other_view_cell(w: ti.template(), p, q):
    """1 if points p and q stand in viewpoints of different hashes (`_func_view_cell`),
    else 0. The same cell gives the same hash, so the hashes are computed only where
    the cells differ (a robot stays in its cell for most steps)."""
    inv = w.fp[FP_VIEW_CELL_INV]
    other = 0
    cp, cq = ti.floor(p * inv), ti.floor(q * inv)
    if cp[0] != cq[0] or cp[1] != cq[1]:
        other = 1 if _func_view_cell(w, p) != _func_view_cell(w, q) else 0
    return other


@ti.func
def _func_viewpoint_draw(w: ti.template(), t, i, cell, q):
    """The uniform draw that decides, once and for good, whether robot i recognises the
    object at q from the viewpoint `cell` (`_func_view_cell`): keyed on (trial seed,
    robot, object position, cell), not on the step or the heading. A shared outcome
    (IP_VIEW_SHARED) leaves the robot out of the key."""
    _func_work(w, t, i, WORK_DRAWS, 1)
    key = _func_pcg(ti.bit_cast(q[0], ti.u32) ^ _func_pcg(ti.bit_cast(q[1], ti.u32)))
    robot = w.rid[t, i] if w.ip[IP_VIEW_SHARED] == 0 else -1
    return _func_uniform(w.tseed[t], robot, cell, _func_pcg(key ^ ti.u32(S_VIEWPOINT)))


@ti.func
def _func_recognised(w: ti.template(), t, i, step, lay, o, q, target, p, look, vis_now, vis_prev):
    """1 if robot i (at p, looking along `look`) recognises object o (at q) this step.
    vis_now, vis_prev: whether the object is in view now and was a step earlier, as the
    sightings counters found them (`_func_count_sighting`), or -1 where they did not
    look (then they are computed here, only where the answer needs them).
    Its approach target always (recognised when first seen). Otherwise by
    IP_DETECTION:

    - per second: with probability FP_RECOGNISE, one draw per robot, step and object
      (1: always);
    - per sighting: with probability FP_RECOGNISE_SIGHTING, drawn on the step the
      object comes into view (it was not in view of the robot's pose and look a step
      earlier, `pos_prev` and `sight`), and only then (1: always);
    - dwell: the object the robot tracks (`_func_track`) once it has been in view for
      IP_DWELL_STEPS steps, and then with probability FP_RECOGNISE_SIGHTING drawn once
      per tracking (probability 1 and no dwell: always);
    - per viewpoint: while in view, with probability FP_RECOGNISE_VIEWPOINT decided once
      per viewpoint (`_func_viewpoint_draw`): the same place gives the same outcome,
      whatever the heading, and the pickup disc shares the camera's (1: always)."""
    known = 1
    mode = w.ip[IP_DETECTION]
    if mode == DETECT_PER_VIEWPOINT:
        chance = w.fp[FP_RECOGNISE_VIEWPOINT]
        if chance < 1.0 and o != target:
            known = 0
            # Every term is pure: the cheap region test, then the draw (which rejects
            # almost every candidate), then the line of sight.
            if vis_now < 0:
                region = _func_in_region(w, p, look, q)
                if region > 0:
                    if _func_viewpoint_draw(w, t, i, _func_view_cell(w, p), q) < chance:
                        if region == 1 or _func_line_of_sight(w, t, i, lay, p, q) == 1:
                            known = 1
            elif vis_now == 1:
                if _func_viewpoint_draw(w, t, i, _func_view_cell(w, p), q) < chance:
                    known = 1
    elif mode == DETECT_PER_SECOND:
        chance = w.fp[FP_RECOGNISE]
        if chance < 1.0 and o != target:
            _func_work(w, t, i, WORK_DRAWS, 1)
            if _func_uniform(w.tseed[t], w.rid[t, i], step, S_RECOGNISE + o) >= chance:
                known = 0
    elif o != target:
        chance = w.fp[FP_RECOGNISE_SIGHTING]
        if mode == DETECT_PER_SIGHTING:
            if chance < 1.0:
                # Pure terms again, the draw before the line-of-sight traces. Per sighting
                # `sight` is `look_prev`, so the counters' vis_prev answers the same test.
                known = 0
                region = 0 if vis_now == 0 else _func_in_region(w, p, look, q)
                if region > 0 and _func_sighting_draw(w, t, i, step, q) < chance:
                    now = vis_now
                    if now < 0:
                        now = 1 if region == 1 else _func_line_of_sight(w, t, i, lay, p, q)
                    if now == 1:
                        before = vis_prev
                        if before < 0:
                            before = _func_in_view(w, t, i, lay, w.pos_prev[t, i], w.sight[t, i], q)
                        if before == 0:
                            known = 1
        elif chance < 1.0 or w.ip[IP_DWELL_STEPS] > 0:
            known = 0
            tracked = ti.cast(w.sight[t, i][0], ti.i32) - 1
            since = ti.cast(w.sight[t, i][1], ti.i32)
            if o == tracked and step - since >= w.ip[IP_DWELL_STEPS]:
                if chance >= 1.0 or _func_sighting_draw(w, t, i, since, q) < chance:
                    known = 1
    return known


@ti.func
def _func_track(w: ti.template(), t, i, step, lay, p, look, nearest):
    """Dwell detection, after the object scan: robot i keeps tracking its object while
    that stays in view and untaken; else it tracks `nearest` (the nearest untaken object
    where it looks, -1: none) from this step, if that one is in view, or nothing."""
    tracked = ti.cast(w.sight[t, i][0], ti.i32) - 1
    keep = 0
    if tracked >= 0:
        if w.taken_by[t, tracked] < 0:
            keep = _func_in_view(w, t, i, lay, p, look, w.obj[lay, tracked])
    if keep == 0:
        new = -1
        if nearest >= 0:
            if _func_in_view(w, t, i, lay, p, look, w.obj[lay, nearest]) == 1:
                new = nearest
        w.sight[t, i] = ti.Vector([ti.cast(new + 1, ti.f32), ti.cast(step, ti.f32)])


VIEW_KEYS = 4  # viewpoint outcomes a robot remembers for the sightings counters
VIEW_MEMO_OBJECTS = 31  # objects whose in-view bit `view_memo` keeps (bits 0-30)
VIEW_MEMO_VALID = -(1 << 31)  # `view_memo` bit 31 (as i32): the set is complete for its step


@ti.func
def _func_in_view_before(w: ti.template(), t, i, lay, o, q, memo):
    """1 if object o (at q) was in view of robot i from its pose and look of a step
    earlier (`pos_prev`, `look_prev`), else 0. Recalled from `memo` (the robot's
    `view_memo` at the step's start) where that holds the answer: the scan of that step
    tested every untaken object in reach, objects do not move, and an object untaken now
    was untaken then; where the line of sight depends on static obstacles only."""
    known = 0
    if ti.static(w.static_sight):
        known = 1 if (memo & VIEW_MEMO_VALID) != 0 and o < VIEW_MEMO_OBJECTS else 0
    seen = 0
    if known == 1:
        seen = (memo >> o) & 1
    else:
        seen = _func_in_view(w, t, i, lay, w.pos_prev[t, i], w.look_prev[t, i], q)
    return seen


@ti.func
def _func_viewpoint_key(w: ti.template(), p, q):
    """An i32 naming the (viewpoint of a robot at p, object at q) pair, never 0 (the
    empty slot of `view_keys`)."""
    key = _func_pcg(ti.bit_cast(q[0], ti.u32) ^ _func_pcg(ti.bit_cast(q[1], ti.u32)))
    return ti.bit_cast(_func_pcg(key ^ _func_view_cell(w, p)) | ti.u32(1), ti.i32)


@ti.func
def _func_new_viewpoint(w: ti.template(), t, i, p, q):
    """1 if robot i has not consulted the outcome of the viewpoint at p for the object at
    q among its last VIEW_KEYS new ones (`view_keys`), and then it remembers it; else 0.
    Bounded memory: a pair consulted before those is counted again."""
    key = _func_viewpoint_key(w, p, q)
    known = 0
    for k in ti.static(range(VIEW_KEYS)):
        if w.view_keys[t, i, k] == key:
            known = 1
    if known == 0:
        w.view_keys[t, i, w.draws[t, i] % VIEW_KEYS] = key
    return 1 - known


@ti.func
def _func_count_sighting(w: ti.template(), t, i, step, lay, o, q, p, look, memo):
    """The sightings counters of searching robot i (at p, looking along `look`) for the
    untaken object o (at q) in reach. `views` +1 when the object comes into view (in view
    now, not from the pose and look of a step earlier: `pos_prev`, `look_prev`);
    `draws` +1 when the detection model draws on it: per sighting at each view, per
    second at every step in view, dwell when its dwell time is up, per viewpoint when it
    comes into view or the robot into a new cell, from a viewpoint whose outcome is new
    (`_func_new_viewpoint`); `turn_draws` +1 for a draw on
    a step whose look differs from the step before's (a turn). One thread owns a robot:
    plain increments. Returns (in view now, in view from a step earlier; -1 where not
    looked at: not in view now), for `_func_recognised`. memo: the robot's `view_memo`
    at the step's start (`_func_in_view_before`)."""
    vis_now = _func_in_view(w, t, i, lay, p, look, q)
    vis_prev = -1
    if vis_now == 1:
        prev = w.look_prev[t, i]
        vis_prev = _func_in_view_before(w, t, i, lay, o, q, memo)
        entered = 1 - vis_prev
        w.views[t, i] = w.views[t, i] + entered
        mode = w.ip[IP_DETECTION]
        draw = entered
        if mode == DETECT_PER_SECOND:
            draw = 1
        elif mode == DETECT_DWELL:
            draw = 0
            if o == ti.cast(w.sight[t, i][0], ti.i32) - 1:
                if step - ti.cast(w.sight[t, i][1], ti.i32) == w.ip[IP_DWELL_STEPS]:
                    draw = 1
        elif mode == DETECT_PER_VIEWPOINT:
            draw = 0  # only a pair new since the step before can be new at all
            if entered == 1 or _func_other_view_cell(w, p, w.pos_prev[t, i]) == 1:
                draw = _func_new_viewpoint(w, t, i, p, q)
        if draw == 1:
            w.draws[t, i] = w.draws[t, i] + 1
            if prev.dot(prev) > 0.0 and look.dot(prev) < 0.9999 * ti.sqrt(prev.dot(prev)):
                w.turn_draws[t, i] = w.turn_draws[t, i] + 1
    return vis_now, vis_prev


@ti.func
def _func_count_search(w: ti.template(), t, i, d_old, moved):
    """After a searching robot's move: its search path (m) and heading changes."""
    w.search_path[t, i] = w.search_path[t, i] + moved
    if w.dirv[t, i].dot(d_old) < 0.9999:
        w.heading_changes[t, i] = w.heading_changes[t, i] + 1
