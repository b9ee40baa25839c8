"""Steering shared by the controllers' kernels (kernels/ctrl_*.py).

Robot headings are unit vectors `w.dirv`; search turns are multiples of 90 degrees. With
compass headings (IP_COMPASS) every heading is one of the four axis directions.
"""

from .backend import ti
from .codes import FP_CRW_AHEAD, FP_LEG_TOL, IP_COMPASS, S_CRW
from .geometry import _func_axis_leg, _func_left, _func_right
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
