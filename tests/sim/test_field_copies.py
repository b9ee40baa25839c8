"""A world's fields read and written through its shared copy kernels (kernels/transfer.py)
give what Taichi's own per-field copies give, block by block."""

import numpy as np
import pytest

from opiga_ti import kernels

SPATIAL = kernels.SpatialCapacity(rects=8, rect_bins=2, rect_per_bin=4, obj_bins=2, robot_bins=2)


@pytest.fixture(scope="module")
def world():
    """A small spatial world: scalar fields of 1 to 4 dimensions, vectors of 2, 4 and 5."""
    return kernels.World(3, 4, 5, 2, 8, SPATIAL)


def _random_like(world, name, rng):
    shape = world.copier.shape(name)
    dtype = world.copier.dtype(name)
    if np.issubdtype(dtype, np.floating):
        return rng.normal(size=shape).astype(dtype)
    return rng.integers(0, 200, size=shape).astype(dtype)


NAMES = ("fp", "pos", "state", "rect", "rect_bin_n", "rect_bin", "robot_block", "nav_code", "tseed")


@pytest.mark.parametrize("name", NAMES)
def test_a_whole_field_round_trips_and_equals_taichis_copy(world, name):
    rng = np.random.default_rng(len(name))
    values = _random_like(world, name, rng)
    world.write(name, values)
    got = world.read(name)
    np.testing.assert_array_equal(got, values)
    np.testing.assert_array_equal(got, getattr(world, name).to_numpy())
    assert got.dtype == getattr(world, name).to_numpy().dtype


@pytest.mark.parametrize("name", ("pos", "state", "rect_bin", "robot_block"))
def test_a_block_write_leaves_the_rest_of_the_field(world, name):
    rng = np.random.default_rng(7)
    before = _random_like(world, name, rng)
    world.write(name, before)
    lead = tuple(max(1, n - 1) for n in getattr(world, name).shape[:2])
    block = _random_like(world, name, rng)[tuple(slice(0, n) for n in lead)]
    world.write(name, block, lead)
    expected = before.copy()
    expected[tuple(slice(0, n) for n in lead)] = block
    np.testing.assert_array_equal(getattr(world, name).to_numpy(), expected)
    np.testing.assert_array_equal(world.read(name, lead), block)


def test_fill_sets_every_element(world):
    world.fill("pos", 0.25)
    assert (world.pos.to_numpy() == np.float32(0.25)).all()
    world.fill("state", 3)
    assert (world.state.to_numpy() == 3).all()


def test_a_block_or_values_that_do_not_fit_are_refused(world):
    with pytest.raises(ValueError, match="has no block"):
        world.read("pos", (4, 1))  # 3 trials
    with pytest.raises(ValueError, match="has no block"):
        world.read("fp", (1, 1))
    with pytest.raises(ValueError, match="values of shape"):
        world.write("pos", np.zeros((2, 4)), (2,))
