"""Counter-based random numbers: a PCG hash chained over (seed, robot, step, stream).

Never `ti.random()`: its per-thread state makes results depend on the thread
count. `opiga_ti.core.rng` holds the bit-identical numpy twin.
"""

from .backend import ti


@ti.func
def _func_pcg(v):
    state = v * ti.u32(747796405) + ti.u32(2891336453)
    word = ((state >> ((state >> ti.u32(28)) + ti.u32(4))) ^ state) * ti.u32(277803737)
    return (word >> ti.u32(22)) ^ word


@ti.func
def _func_hash(seed, robot, step, stream):
    h = _func_pcg(ti.u32(stream))
    h = _func_pcg(h ^ ti.u32(step))
    h = _func_pcg(h ^ ti.u32(robot))
    return _func_pcg(h ^ ti.u32(seed))


@ti.func
def _func_uniform(seed, robot, step, stream):
    """A float in [0, 1) from the top 24 bits of the hash."""
    return ti.f32(_func_hash(seed, robot, step, stream) >> ti.u32(8)) * ti.f32(1.0 / 16777216.0)
