"""A square spiral search, added to opiga-ti from outside the package.

The spiral is a classic search pattern (the expanding square): legs of length L, L,
2L, 2L, 3L, ... with a left turn after each, so the robot sweeps ever wider rings around
the point where it started. Here L is `spiral.leg_m`; a robot restarts its spiral at
the nest after each delivery (and keeps spiralling from its new heading after an
avoidance turn).

Use it with any command's `--plugin`, and list it where the grids take algorithms:

    python -m opiga_ti.sweep --plugin examples/spiral_search.py \
        --config examples/spiral_comparison.toml --experiment comparison --preset quick

Nothing in the package changes: this file declares the controller's settings, its
fields, its in-kernel hooks and its Python half, and registers it.
"""

from dataclasses import dataclass

import numpy as np
from opiga_ti.kernels.backend import ti
from opiga_ti.kernels.codes import SEARCHING
from opiga_ti.kernels.controller import FieldSpec, KernelController
from opiga_ti.kernels.geometry import func_left

from opiga_ti import ConfigError, Controller, register_controller
from opiga_ti.core.values import Strict


@dataclass(frozen=True)
class SpiralConfig(Strict):
    """The `[spiral]` section of a config file."""

    SECTION = "spiral"
    leg_m: float = 0.3  # first leg; leg k is (k // 2 + 1) legs long

    def __post_init__(self):
        super().__post_init__()
        if self.leg_m <= 0:
            raise ConfigError(f"spiral.leg_m must be positive, got {self.leg_m!r}")


FIELDS = (
    FieldSpec("spiral_left", reset=0.0),  # m left of the current leg
    FieldSpec("spiral_legs", "i32"),  # legs finished since the spiral began
    FieldSpec("spiral_leg_m", kind="trial"),  # the first leg's length (m), per trial
)


@ti.func
def _func_spiral_search(w: ti.template(), t, i, step):
    if w.spiral_left[t, i] <= 0.0:
        if step > 0:
            w.dirv[t, i] = func_left(w.dirv[t, i])
            w.spiral_legs[t, i] += 1
        w.spiral_left[t, i] = w.spiral_leg_m[t] * (w.spiral_legs[t, i] // 2 + 1)


@ti.func
def _func_spiral_moved(w: ti.template(), t, i, dist):
    if w.state[t, i] == SEARCHING:
        w.spiral_left[t, i] -= dist


@ti.func
def _func_spiral_restart(w: ti.template(), t, i, step):
    w.spiral_legs[t, i] = 0
    w.spiral_left[t, i] = w.spiral_leg_m[t]


SPIRAL = KernelController(
    "spiral",
    search=_func_spiral_search,
    moved=_func_spiral_moved,
    on_drop=_func_spiral_restart,
)


@register_controller
class SpiralSearch(Controller):
    """Expanding-square spiral from the nest; memoryless across trials."""

    name = "spiral"
    title = "Spiral"
    colour = "#8c564b"
    kernel = SPIRAL
    settings = SpiralConfig

    def fields(self):
        return FIELDS

    def start(self, batch, initial_state):
        super().start(batch, initial_state)  # the baselines' speed
        batch.set_trial("spiral_leg_m", np.full(batch.n_trials, self.options.leg_m))
