"""The numpy twins of kernel functions, compared directly with the kernels: the counter
hash and its uniform draw bit for bit (the Python side draws GA cuts and car starts
with them), and the lanes' arc-length walk to float32 rounding (numpy works in
float64; the kernels in float32)."""

import numpy as np
from opiga_ti.kernels import init
from opiga_ti.kernels.backend import ti
from opiga_ti.kernels.rng import _func_hash, _func_uniform
from opiga_ti.kernels.traffic import _func_lane_point

from opiga_ti.core.rng import hash_u32, uniform
from opiga_ti.world.lanes import lane_point

N = 4096


@ti.data_oriented
class _Lanes:
    def __init__(self, lanes: np.ndarray):
        self.lane = ti.field(ti.types.vector(4, ti.f32), (1, len(lanes)))
        self.lane.from_numpy(lanes[None].astype(np.float32))


@ti.kernel
def _draws(seed: ti.template(), hashes: ti.template(), draws: ti.template()):
    for k in range(N):
        robot, step, stream = k % 97, k * 31, 1000 + k % 7
        hashes[k] = _func_hash(seed[k], robot, step, stream)
        draws[k] = _func_uniform(seed[k], robot, step, stream)


@ti.kernel
def _walk(w: ti.template(), lane: ti.template(), s: ti.template(), out: ti.template()):
    for k in range(N):
        out[k] = _func_lane_point(w, 0, lane[k], s[k])


def test_the_counter_hash_and_its_uniform_draw_are_bit_identical_to_the_kernels():
    init("cpu")
    seeds = np.random.default_rng(0).integers(0, 2**32, N, dtype=np.uint32)
    seed, hashes = ti.field(ti.u32, N), ti.field(ti.u32, N)
    draws = ti.field(ti.f32, N)
    seed.from_numpy(seeds)
    _draws(seed, hashes, draws)
    k = np.arange(N)
    robot, step, stream = k % 97, k * 31, 1000 + k % 7
    np.testing.assert_array_equal(hashes.to_numpy(), hash_u32(seeds, robot, step, stream))
    np.testing.assert_array_equal(draws.to_numpy(), uniform(seeds, robot, step, stream))


def test_the_lane_walk_matches_the_kernels_to_float32_rounding():
    init("cpu")
    lanes = np.array([[0.1, 0.2, 0.9, 0.5], [0.3, 0.3, 1.7, 1.9]])
    rng = np.random.default_rng(1)
    which = rng.integers(0, len(lanes), N)
    perimeter = 2 * (lanes[:, 2] - lanes[:, 0] + lanes[:, 3] - lanes[:, 1])
    s = rng.uniform(0, 1, N) * perimeter[which]
    lane, arc = ti.field(ti.i32, N), ti.field(ti.f32, N)
    out = ti.Vector.field(2, ti.f32, N)
    lane.from_numpy(which.astype(np.int32))
    arc.from_numpy(s.astype(np.float32))
    _walk(_Lanes(lanes), lane, arc, out)
    want = lane_point(lanes[which].astype(np.float32), s.astype(np.float32))
    np.testing.assert_allclose(out.to_numpy(), want, atol=1e-5)
