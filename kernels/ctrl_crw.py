"""Correlated random walk (paper section 4.1), in the kernels: every `crw.interval_s`
keep the heading with `crw.p_ahead`, else turn left, right or back (equally likely)."""

from .backend import ti
from .codes import IP_CRW_EVERY
from .controller import KernelController
from .steering import _func_crw_turn


@ti.func
def _func_crw_search(w: ti.template(), t, i, step):
    if step % w.ip[IP_CRW_EVERY] == 0:
        _func_crw_turn(w, t, i, step)


CRW = KernelController("crw", search=_func_crw_search)
