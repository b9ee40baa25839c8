"""A world feature defined outside the package (the tests' own): a steady wind that
drifts every robot a little each step, where the drift keeps it clear of walls and
buildings. One file holds it all, the kernel hook and the Python side, and the package
is not touched: this is what adding a world feature takes.

Import it to register it; ``SimConfig`` then takes a ``[wind]`` section, and runs whose
``wind.speed_mps`` is above 0 have the feature.
"""

import math
from dataclasses import dataclass

from opiga_ti.kernels import KernelFeature
from opiga_ti.kernels.backend import ti
from opiga_ti.kernels.codes import FP_RADIUS
from opiga_ti.kernels.geometry import _func_clearance

from opiga_ti import Feature, register_feature
from opiga_ti.core.values import Strict


@dataclass(frozen=True)
class WindConfig(Strict):
    SECTION = "wind"
    speed_mps: float = 0.0
    heading_deg: float = 0.0  # the direction it blows to, counter-clockwise from +x


def _allocate(world, capacity) -> tuple:
    world.wind_step = ti.Vector.field(2, ti.f32, ())  # m per step
    return ()


@ti.func
def _func_drift(w: ti.template(), t, i, step, lay):
    q = w.pos[t, i] + w.wind_step[None]
    if _func_clearance(w, lay, q) >= w.fp[FP_RADIUS]:
        w.pos[t, i] = q


WIND = KernelFeature("wind", allocate=_allocate, moved=_func_drift)


@register_feature
class Wind(Feature):
    """Every robot drifts `wind.speed_mps` towards `wind.heading_deg`."""

    name = "wind"
    kernel = WIND
    settings = WindConfig

    @classmethod
    def active(cls, config) -> bool:
        return config.section("wind").speed_mps > 0

    def reset(self, world, batch) -> None:
        step = self.options.speed_mps * self.config.dt_s
        angle = math.radians(self.options.heading_deg)
        world.wind_step[None] = [step * math.cos(angle), step * math.sin(angle)]

    def trial_columns(self, batch) -> dict:
        return {"wind_mps": [self.options.speed_mps] * batch.n_trials}
