"""Cars (opiga_ti.world.lanes): their step, and what robots sense of them.

Once per trial at the start of every step, before any robot senses, `_func_cars_step`
moves each car `FP_CAR_STEP` along its lane unless that would bring it within
`FP_CAR_SPACING` (arc length) of the car ahead on its lane or within a body of a
robot; both tests read positions from before the step's moves (the car ahead only
ever moves forward), so the order of the cars does not matter and no car ever
overlaps a robot or another car. Robots then see the cars as discs: rays, contact
(a collision), the camera's line of sight, and the move test (`_func_car_free`).

Cars a robot may reach are listed in `car_snap`, sorted by car cell (a counting sort
after the move) and read through the 2 x 2 cells nearest the robot: cells at least
twice the rays' reach wide in grid worlds (the camera's line of sight there tests every
car), twice `car_reach` in spatial worlds.

Grid worlds skip tests that cannot change anything. A robot that found the nearest car
d metres off, farther than its test's reach (a body plus the sensor range beyond it;
the camera's line of sight tests the cars on its own), skips the test for the next
(d - reach) / closing - 1 steps (closing: how far the robot, at its own speed, and a car
close in per step; a sync, where speeds may change, restarts the countdowns). A car
tests the robots only when one sensed it the step before: a robot that did not was
farther than the reach, more than a step of each short of the car's bound (checked
when the run starts). So the results are those of testing everything every step.
"""

from dataclasses import dataclass

from .backend import ti
from .codes import (
    FP_CAR_BIN_INV,
    FP_CAR_RADIUS,
    FP_CAR_REACH,
    FP_CAR_SPACING,
    FP_CAR_STEP,
    FP_DT,
    FP_RADIUS,
    FP_ROBOT_BIN_INV,
    FP_SENSOR_RANGE,
    IP_CAR_BINS,
    IP_CARS,
    IP_ROBOT_BINS,
)
from .controller import FieldSpec
from .feature import KernelFeature
from .geometry import _func_bin, _func_block_runs, _func_ray_circle, _func_rays


@ti.func
def _func_lane_point(w: ti.template(), lay, lane, s):
    """Position (m) at arc length s (m, in [0, perimeter)) on a lane, counter-clockwise
    from its lower left corner (opiga_ti.world.lanes.lane_point)."""
    r = w.lane[lay, lane]
    wd = r[2] - r[0]
    ht = r[3] - r[1]
    p = ti.Vector([r[0], r[3] - (s - 2.0 * wd - ht)])
    if s < wd:
        p = ti.Vector([r[0] + s, r[1]])
    elif s < wd + ht:
        p = ti.Vector([r[2], r[1] + (s - wd)])
    elif s < 2.0 * wd + ht:
        p = ti.Vector([r[2] - (s - wd - ht), r[3]])
    return p


@ti.func
def _func_perimeter(w: ti.template(), lay, lane):
    r = w.lane[lay, lane]
    return 2.0 * ((r[2] - r[0]) + (r[3] - r[1]))


@ti.func
def _func_idle_steps(d, bound, closing):
    """Steps a test of bound `bound` (m) may be skipped after finding the nearest other
    body d (m) off, when bodies close in at most `closing` m per step."""
    k = 0
    if d > bound:
        k = ti.max(ti.cast((d - bound) / closing, ti.i32) - 1, 0)
    return ti.min(k, 1 << 20)


@ti.func
def _func_robot_near(w: ti.template(), t, c, n, q, bound, cells: ti.template()):
    """1 if a robot's centre lies within `bound` (m) of q (car c's next place): with
    `cells`, from the robot cell list's snapshot (filed this step, before any robot
    moved); else all n robots."""
    near = 0
    b2 = bound * bound
    if ti.static(cells):
        f0, c0, f1, c1 = _func_block_runs(
            w.cell_start, t, q, w.fp[FP_ROBOT_BIN_INV], w.ip[IP_ROBOT_BINS]
        )
        for k in range(c0 + c1):
            s = f0 + k if k < c0 else f1 + k - c0
            dv = w.snap_pos[t, s] - q
            if dv.dot(dv) < b2:
                near = 1
    else:
        for j in range(n):
            dv = w.pos[t, j] - q
            if dv.dot(dv) < b2:
                near = 1
    return near


@ti.func
def _func_cars_step(w: ti.template(), t, n, cells: ti.template()):
    """Move trial t's cars one step (module docstring), then list them for the robots.
    `cells`: the robots were filed into the cell list this step (spatial per-step runs)."""
    lay = w.layout_of[t]
    n_cars = w.ip[IP_CARS]
    bound = w.fp[FP_RADIUS] + w.fp[FP_CAR_RADIUS]
    for c in range(n_cars):
        lane = w.car_lane[t, c]
        per = _func_perimeter(w, lay, lane)
        s = w.car_s[t, c]
        fwd = ti.cast(w.car_dir[t, c], ti.f32)
        nxt = s + fwd * w.fp[FP_CAR_STEP]
        nxt = nxt - per if nxt >= per else (nxt + per if nxt < 0.0 else nxt)
        go = 1
        ahead = w.car_ahead[t, c]
        if ahead != c:
            gap = (w.car_s[t, ahead] - nxt) * fwd
            gap = gap + per if gap < 0.0 else gap
            if gap < w.fp[FP_CAR_SPACING]:
                go = 0
        check = 1
        if ti.static(not w.spatial):  # only a car some robot sensed last step can be near one
            check = w.car_near[t, c]
            w.car_near[t, c] = 0
        q = ti.Vector([0.0, 0.0])
        if go == 1:
            q = _func_lane_point(w, lay, lane, nxt)
            if check == 1:
                if _func_robot_near(w, t, c, n, q, bound, cells) == 1:
                    go = 0
        # Nothing in this loop reads positions or car_next, only other cars' car_s.
        if go == 1:
            w.car_next[t, c] = nxt
            w.car_pos[t, c] = q
        else:
            w.car_next[t, c] = s
            w.car_stopped[t, c] = w.car_stopped[t, c] + 1
    for c in range(n_cars):
        w.car_s[t, c] = w.car_next[t, c]
    _func_refile_cars(w, t, n_cars)


@ti.func
def _func_refile_cars(w: ti.template(), t, n_cars):
    """List trial t's cars for the robots after their moves: filed again
    (`_func_file_cars`) where a car changed car cell (and at step 0, whose cells are -1);
    else the slots keep their cars and only their positions change. The filing is a
    function of the cars' cells alone, so both give the same `car_start`, `car_snap`
    and `car_snap_id`; cars cross a cell edge seldom (a cell is wider than two ray
    reaches, a car moves millimetres a step)."""
    changed = 0
    for c in range(n_cars):
        if _func_car_cell(w, t, c) != w.car_cell[t, c]:
            changed = 1
    if changed == 1:
        _func_file_cars(w, t, n_cars)
    else:
        for slot in range(n_cars):
            w.car_snap[t, slot] = w.car_pos[t, w.car_snap_id[t, slot]]


@ti.func
def _func_car_cell(w: ti.template(), t, c):
    """The car cell (bx * bins + by) car c of trial t stands in now."""
    bins = w.ip[IP_CAR_BINS]
    bx, by = _func_bin(w.car_pos[t, c], w.fp[FP_CAR_BIN_INV], bins)
    return bx * bins + by


@ti.func
def _func_file_cars(w: ti.template(), t, n_cars):
    """Counting sort of trial t's cars into car cells: `car_start`, `car_snap` and the car
    in each slot, `car_snap_id`."""
    bins = w.ip[IP_CAR_BINS]
    n_cells = bins * bins
    for k in range(n_cells + 1):
        w.car_start[t, k] = 0
    for c in range(n_cars):
        cell = _func_car_cell(w, t, c)
        w.car_cell[t, c] = cell
        w.car_start[t, cell + 1] = w.car_start[t, cell + 1] + 1
    for k in range(n_cells):
        w.car_start[t, k + 1] = w.car_start[t, k + 1] + w.car_start[t, k]
    for c in range(n_cars):
        cell = w.car_cell[t, c]
        slot = w.car_start[t, cell]
        w.car_snap[t, slot] = w.car_pos[t, c]
        w.car_snap_id[t, slot] = c
        w.car_start[t, cell] = slot + 1
    for k in range(n_cells):  # each start moved to its cell's end: shift back by one cell
        w.car_start[t, n_cells - k] = w.car_start[t, n_cells - k - 1]
    w.car_start[t, 0] = 0


@ti.func
def _func_car_runs(w: ti.template(), t, p):
    """(first0, count0, first1, count1): the runs of `car_snap` that hold every car a robot
    at p can sense (the 2 x 2 car cells nearest p)."""
    return _func_block_runs(w.car_start, t, p, w.fp[FP_CAR_BIN_INV], w.ip[IP_CAR_BINS])


@ti.func
def _func_sense_cars(w: ti.template(), t, i, p, d_f, rd, gap):
    """Robot i at p heading d_f against the cars: readings rd (m) and the body gap (m, to
    the nearest car surface), each lowered where a car is nearer."""
    reach = w.fp[FP_CAR_REACH]
    r_car = w.fp[FP_CAR_RADIUS]
    srange = w.fp[FP_SENSOR_RANGE]
    radius = w.fp[FP_RADIUS]
    skip = 0
    if ti.static(not w.spatial):
        if w.car_far[t, i] > 0:
            w.car_far[t, i] = w.car_far[t, i] - 1
            skip = 1
    if skip == 0:
        f0, c0, f1, c1 = _func_car_runs(w, t, p)
        d2_min = 1e18
        for k in range(c0 + c1):
            slot = f0 + k if k < c0 else f1 + k - c0
            q = w.car_snap[t, slot]
            dv = q - p
            d2 = dv.dot(dv)
            d2_min = ti.min(d2_min, d2)
            if d2 < reach * reach:
                if ti.static(not w.spatial):
                    w.car_near[t, w.car_snap_id[t, slot]] = 1
                gap = ti.min(gap, ti.sqrt(d2) - radius - r_car)
                o_l, o_f, o_r, d_l, d_r = _func_rays(w, p, d_f)
                if (q - o_f).dot(d_f) > -radius - r_car:
                    rd[0] = ti.min(rd[0], _func_ray_circle(o_l, d_l, q, r_car, srange))
                    rd[1] = ti.min(rd[1], _func_ray_circle(o_f, d_f, q, r_car, srange))
                    rd[2] = ti.min(rd[2], _func_ray_circle(o_r, d_r, q, r_car, srange))
        if ti.static(not w.spatial):
            # Speeds change only at syncs, which restart the count. A car outside the
            # 2 x 2 cells is at least as far as their edge.
            closing = (w.speed[t, i] * w.fp[FP_DT] + w.fp[FP_CAR_STEP]) * 1.01 + 1e-4
            d = ti.min(ti.sqrt(d2_min), _func_block_margin(p, w.fp[FP_CAR_BIN_INV]))
            w.car_far[t, i] = _func_idle_steps(d, reach, closing)
    return rd, gap


@ti.func
def _func_block_margin(p, inv):
    """Distance (m) from p to the outer edge of the 2 x 2 cells nearest it (cells of side
    1 / inv): every point nearer lies in them."""
    h = 1.0 / inv
    m = 1e18
    for a in ti.static(range(2)):
        lo = ti.floor(p[a] * inv - 0.5) * h  # the block's lower edge along axis a
        m = ti.min(m, ti.min(p[a] - lo, lo + 2.0 * h - p[a]))
    return m


@ti.func
def _func_car_free(w: ti.template(), t, p):
    """1 if a robot centred at p overlaps no car."""
    bound = w.fp[FP_RADIUS] + w.fp[FP_CAR_RADIUS]
    free = 1
    f0, c0, f1, c1 = _func_car_runs(w, t, p)
    for k in range(c0 + c1):
        dv = w.car_snap[t, f0 + k if k < c0 else f1 + k - c0] - p
        if dv.dot(dv) < bound * bound:
            free = 0
    return free


@ti.func
def _func_cars_clear(w: ti.template(), t, p, q):
    """1 if no car disc crosses the segment p -> q (q within the camera range of p): every
    car in grid worlds, whose car cells are sized for the rays; spatial worlds' cells
    cover the camera range."""
    r_car = w.fp[FP_CAR_RADIUS]
    clear = 1
    dv = q - p
    length2 = dv.dot(dv)
    f0, c0, f1, c1 = 0, w.ip[IP_CARS], 0, 0
    if ti.static(w.spatial):
        f0, c0, f1, c1 = _func_car_runs(w, t, p)
    for k in range(c0 + c1):
        c = w.car_snap[t, f0 + k if k < c0 else f1 + k - c0]
        u = 0.0
        if length2 > 0.0:
            u = ti.min(ti.max((c - p).dot(dv) / length2, 0.0), 1.0)
        e = p + u * dv - c
        if e.dot(e) < r_car * r_car:
            clear = 0
    return clear


def car_reach(robot_radius: float, sensor_range: float, camera_range: float, car_radius: float):
    """Centre distance (m) under which a robot can sense a car: a ray's end, the camera's
    line of sight to an object in range, or a body contact."""
    return max(robot_radius + sensor_range, camera_range) + car_radius


@dataclass(frozen=True)
class TrafficCapacity:
    """Sizes of a world with cars: cars per trial, lanes per layout, car cells per side
    (spatial worlds)."""

    cars: int = 1
    lanes: int = 1
    bins: int = 1


def _allocate(w, tc: TrafficCapacity) -> tuple:
    """The cars' fields: lanes per layout, cars per trial, the car cells (spatial
    worlds); returns the per-robot ones."""
    f32, i32 = ti.f32, ti.i32
    vec2 = ti.types.vector(2, f32)
    T, L, C = w.n_trial_slots, w.n_layout_slots, tc.cars  # noqa: N806
    w.lane = ti.field(ti.types.vector(4, f32), (L, tc.lanes))  # x0, y0, x1, y1 (m)
    w.car_lane = ti.field(i32, (T, C))
    w.car_dir = ti.field(i32, (T, C))  # +1 counter-clockwise, -1 clockwise
    w.car_ahead = ti.field(i32, (T, C))  # the next car on its lane
    w.car_s = ti.field(f32, (T, C))  # m of lane from its lower left corner
    w.car_next = ti.field(f32, (T, C))  # scratch: arc length after this step
    w.car_pos = ti.field(vec2, (T, C))  # m
    w.car_stopped = ti.field(i32, (T, C))  # steps the car stood still
    w.car_near = ti.field(i32, (T, C))  # grid worlds: a robot sensed it last step
    w.car_snap = ti.field(vec2, (T, C))  # m, in car-cell order
    w.car_snap_id = ti.field(i32, (T, C))  # the car in each slot of car_snap
    car_cells = tc.bins**2
    w.car_cell = ti.field(i32, (T, C))
    w.car_start = ti.field(i32, (T, car_cells + 1))
    # m from the robot's body to the nearest car it senses (sensing to its move), and
    # the steps its car test may be skipped (no car within reach)
    return (FieldSpec("car_gap", reset=1e9), FieldSpec("car_far", "i32"))


def _covers(have: TrafficCapacity, want: TrafficCapacity) -> bool:
    """`have` holds at least as many cars and lanes in as many car cells."""
    return have.cars >= want.cars and have.lanes >= want.lanes and have.bins == want.bins


@ti.func
def _func_sense_traffic(w: ti.template(), t, i, p, d_f, rd):
    """The sensing hook: readings lowered by the cars, and the body gap to the nearest
    car (also kept for the move test)."""
    rd, car_gap = _func_sense_cars(w, t, i, p, d_f, rd, 1e9)
    w.car_gap[t, i] = car_gap
    return rd, car_gap


@ti.func
def _func_move_free(w: ti.template(), t, i, q, step_len):
    """The move hook: 1 unless a car within the step's reach overlaps the robot at q."""
    free = 1
    if w.car_gap[t, i] < step_len + 1e-3:
        free = _func_car_free(w, t, q)
    return free


TRAFFIC = KernelFeature(
    "traffic",
    allocate=_allocate,
    covers=_covers,
    steps=True,
    step_begin=_func_cars_step,
    sense=_func_sense_traffic,
    line_clear=_func_cars_clear,
    move_free=_func_move_free,
)
