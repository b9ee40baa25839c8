"""Test kernels that call the in-kernel controller functions on a prepared world."""

from opiga_ti.kernels import (
    codes,
    ctrl_las,
    ctrl_levy,
    ctrl_opiga,
    ctrl_scaam,
    sensing,
    steering,
    traffic,
)
from opiga_ti.kernels.backend import ti


@ti.kernel
def opiga_find(w: ti.template(), n: ti.i32, step: ti.i32):
    for i in range(n):
        ctrl_opiga._func_opiga_pickup(w, 0, i, step, w.pos[0, i])


@ti.kernel
def opiga_search(w: ti.template(), n: ti.i32, step: ti.i32):
    for i in range(n):
        ctrl_opiga._func_opiga_search(w, 0, i, step)


@ti.kernel
def opiga_clock(w: ti.template(), n_trials: ti.i32, n: ti.i32, step: ti.i32):
    for t, i in ti.ndrange(n_trials, n):
        ctrl_opiga._func_opiga_clock(w, t, i, step)


@ti.kernel
def encounter(w: ti.template(), i: ti.i32, j: ti.i32):
    """Robot i of trial 0 sees robot j (by slot)."""
    sensing._func_encounter(
        w, 0, i, ctrl_opiga._func_fitness(w, 0, j), w.rid[0, j], ctrl_opiga.OPIGA
    )


@ti.kernel
def crw_turns(w: ti.template(), n_trials: ti.i32, n: ti.i32, step: ti.i32):
    for t, i in ti.ndrange(n_trials, n):
        steering._func_crw_turn(w, t, i, step)


@ti.kernel
def levy_draws(w: ti.template(), n_trials: ti.i32, n: ti.i32, step: ti.i32):
    for t, i in ti.ndrange(n_trials, n):
        w.run_left[t, i] = 0.0
        ctrl_levy._func_levy_search(w, t, i, step)


@ti.kernel
def las_update(w: ti.template(), cell: ti.i32, reward: ti.i32):
    if reward == 1:
        ctrl_las._func_las_reward(w, 0, 0, cell)
    else:
        ctrl_las._func_las_penalise(w, 0, 0, cell)


@ti.kernel
def las_choose(w: ti.template(), n_trials: ti.i32, n: ti.i32, step: ti.i32):
    for t, i in ti.ndrange(n_trials, n):
        ctrl_las._func_las_choose(w, t, i, step)


@ti.kernel
def scaam_mark_and_evaporate(w: ti.template(), n: ti.i32, mark: ti.i32, evaporate: ti.i32):
    if evaporate == 1:
        side = w.marks.shape[1]
        for cx, cy in ti.ndrange(side, side):
            ctrl_scaam._func_scaam_evaporate(w, 0, cx, cy)
    if mark == 1:
        for i in range(n):
            ctrl_scaam._func_scaam_mark(w, 0, i, 0)


@ti.kernel
def sense_robot0(w: ti.template()):
    """Robot 0 of trial 0 senses walls, buildings and cars: readings into `reading`, the
    body gap into `gap`."""
    p, d_f, rd, gap = sensing._func_sense_begin(w, 0, 0, 0)
    for k in ti.static(range(3)):
        w.reading[0, 0, k] = rd[k]
    w.gap[0, 0] = gap


@ti.kernel
def file_cars(w: ti.template()):
    """Trial 0's cars into the car cells (spatial worlds), from `car_pos`."""
    traffic._func_file_cars(w, 0, w.ip[codes.IP_CARS])
