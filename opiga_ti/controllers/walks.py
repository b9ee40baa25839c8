"""Memoryless baselines (paper section 4.1): correlated random walk and Levy walk.

Both keep no learned state, so a trial that starts "from another trial's end
state" starts as any other. Their rules run in kernels/steering.py.
"""

from ..kernels import codes
from .base import Controller


class CorrelatedRandomWalk(Controller):
    """Every `crw.interval_s`: ahead with `crw.p_ahead`, else left, right or back."""

    name = "crw"
    code = codes.CTRL_CRW


class LevyWalk(Controller):
    """Straight runs, lengths ~ l^-mu on [min_run_m, max_run_m], a uniform new heading."""

    name = "levy"
    code = codes.CTRL_LEVY
