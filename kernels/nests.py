"""The nests: each layout's nest centres and, with several, the nest each homing cell
leads to (opiga_ti.world.grids.home_grids). Homing (kernels/physics.py) reads them; the
nests add no hook of their own to the step."""

from .backend import ti
from .feature import KernelFeature


def _allocate(w, nests: int) -> tuple:
    """`nest` (L, K) centres (m), `n_nests` (L,) and `nest_of`: the homing grid's nest
    per cell (one cell with one nest per layout: never read)."""
    w.nest = ti.field(ti.types.vector(2, ti.f32), (w.n_layout_slots, nests))
    w.n_nests = ti.field(ti.i32, w.n_layout_slots)
    w.nest_of = ti.field(ti.i32, w.nav_shape if nests > 1 else (1, 1, 1))
    return ()


NESTS = KernelFeature("nests", allocate=_allocate)
