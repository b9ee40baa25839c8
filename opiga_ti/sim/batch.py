"""The run in progress: a world of fields reused across runs of one capacity, and numpy
access to the block of it a run uses (`Batch`)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .. import kernels
from ..config.sim import SimConfig

_WORLDS: dict = {}
# A run may borrow a world of larger capacity (and its compiled kernels) while that world
# holds at most this many times the cells (robot, object, grid, bin) the run's own would.
COVER_SLACK = 4


def pow2(n: int, least: int = 1) -> int:
    """The least power of two >= n and >= least: world capacities, so that runs of
    nearby sizes share a world and its compiled kernels."""
    return max(least, 1 << max(0, math.ceil(math.log2(max(n, 1)))))


def get_world(capacity: tuple, need: tuple | None = None) -> kernels.World:
    """A World for a run, reused across runs so kernels compile once.

    Args:
        capacity: the World's arguments for a world of the run's own.
        need: (trials, robots, objects, layouts, grid cells per side) the run uses. With
            it, a world already made that holds them serves instead (the smallest such):
            one with the same fields and features, as many or more building, object,
            robot and homing bins (spatial worlds), feature capacities that cover the
            run's (cars and lanes), and at most
            `COVER_SLACK` times the cells a world of the run's own would hold. Kernels
            take the sizes in use as arguments, so the results are the same in either.
    """
    if capacity in _WORLDS:
        return _WORLDS[capacity]
    if need is not None:
        covering = [c for c in _WORLDS if _covers(c, capacity, need)]
        if covering:
            return _WORLDS[min(covering, key=_cells)]
    _WORLDS[capacity] = kernels.World(*capacity)
    return _WORLDS[capacity]


def _cells(capacity: tuple) -> int:
    """Cells in a world of this capacity: robot and object slots, obstacle-grid cells and
    (spatial worlds) building-bin entries, object bins, robot cells and homing cells."""
    trials, robots, objects, layouts, grid, spatial = capacity[:6]
    cells = trials * robots + (trials + layouts) * objects + layouts * grid * grid
    if spatial is None:
        return cells
    return cells + (
        layouts * spatial.rect_bins**2 * spatial.rect_per_bin
        + layouts * spatial.obj_bins**2
        + trials * spatial.robot_bins**2
        + layouts * spatial.nav**2
    )


def _covers(have: tuple, want: tuple, need: tuple) -> bool:
    if have[6] != want[6] or have[8:] != want[8:]:  # the controller's fields; counting
        return False
    if not (_covers_spatial(have[5], want[5]) and _covers_features(have[7], want[7])):
        return False
    if any(h < n for h, n in zip(have[:5], need, strict=True)):
        return False
    return _cells(have) <= COVER_SLACK * _cells(want)


def _covers_spatial(have, want) -> bool:
    """Both grid worlds, or both spatial with `have`'s every SpatialCapacity size at
    least `want`'s."""
    if have is None or want is None:
        return have is want
    sizes = zip(dataclasses.astuple(have), dataclasses.astuple(want), strict=True)
    return all(h >= w for h, w in sizes)


def _covers_features(have, want) -> bool:
    """The same features in the same order, each of `have`'s capacities covering
    `want`'s (`KernelFeature.covers`)."""
    if [k for k, _ in have] != [k for k, _ in want]:
        return False
    return all(k.covers(h, w) for (k, h), (_, w) in zip(have, want, strict=True))


class Batch:
    """The run in progress: its world, sizes and seeds, and numpy access to fields.

    `get(name)` returns a copy of the in-use block [:T, :N, ...] of a robot
    field, in robot-id order; `set(name, values)` writes it (values broadcast to
    that block). Spatial runs keep robots in cell order in memory (`reorder`);
    get and set hide that.

    Every attribute is declared here (`__slots__`): no module adds one of its own.

    Attributes:
        world: the `kernels.World` the run uses (perhaps larger than the run).
        config: the run's `SimConfig`.
        seeds: (T,) uint32 trial seeds; ``n_trials`` T, ``n_robots`` N, ``shape`` (T, N).
        layouts: the `Layout`s given; ``layout_index`` (T,) int32 each trial's.
        learning_time_s: (T,) float64 OPI-GA generation duration (s) per trial.
        robot_cell_m: side (m) of the cells robots are sorted into (spatial runs).
        rid: (T, N) robot id in each memory slot; None: slot k holds robot k.
        object_order: (T, O) layout index of each kernel object (spatial worlds number
            objects in bin order); None: kernel object k is the layout's object k.
        features: the run's world features (`opiga_ti.sim.features.Feature`s), in the
            order the step calls their hooks.
    """

    __slots__ = (
        "world", "config", "seeds", "n_trials", "n_robots", "shape", "_t", "layouts",
        "layout_index", "learning_time_s", "robot_cell_m", "rid", "object_order", "features",
    )  # fmt: skip

    def __init__(self, world, config: SimConfig, seeds: np.ndarray, layouts=(),
                 layout_index=None, learning_time_s=None, robot_cell_m: float = 0.0,
                 features=()):  # fmt: skip
        self.world = world
        self.config = config
        self.seeds = seeds.astype(np.uint32)
        self.n_trials = len(seeds)
        self.n_robots = config.n_robots
        self.shape = (self.n_trials, self.n_robots)
        self._t = np.arange(self.n_trials)[:, None]
        self.layouts = list(layouts)
        self.layout_index = (
            np.zeros(self.n_trials, np.int32) if layout_index is None else layout_index
        )
        self.learning_time_s = learning_time_s
        self.robot_cell_m = robot_cell_m
        self.rid = None
        self.object_order = None
        self.features = list(features)

    def get(self, name: str) -> np.ndarray:
        block = self.world.read(name, self.shape)
        if self.rid is None:
            return block
        out = np.empty_like(block)
        out[self._t, self.rid] = block
        return out

    def set(self, name: str, values) -> None:
        copier = self.world.copier
        shape = copier.shape(name, self.shape)
        values = np.broadcast_to(np.asarray(values, dtype=copier.dtype(name)), shape)
        if self.rid is not None:
            values = values[self._t, self.rid]
        self.world.write(name, values, self.shape)

    def take_events(self, trials: np.ndarray | None = None) -> np.ndarray:
        """(T, N) int32: the `kernels.codes.EV_*` bits each robot raised since they were
        last taken (or the start); clears them, only in `trials` (bool (T,)) if given."""
        events = self.get("events")
        keep = np.zeros(self.n_trials, dtype=bool) if trials is None else ~trials
        self.set("events", np.where(keep[:, None], events, 0))
        return events

    def reorder(self, cell_m: float) -> None:
        """Sort each trial's robots into cell order in memory (identity kept in `rid`)."""
        pos = self.world.read("pos", self.shape)
        key = np.floor(pos[..., 0] / cell_m) * 1e6 + np.floor(pos[..., 1] / cell_m)
        perm = np.argsort(key, axis=1, kind="stable")
        for name in self.world.robot_fields:
            self.world.write(name, self.world.read(name, self.shape)[self._t, perm], self.shape)
        self.rid = self.world.read("rid", self.shape)

    def get_trial(self, name: str) -> np.ndarray:
        return self.world.read(name, (self.n_trials,))

    def get_objects(self, name: str) -> np.ndarray:
        """(T, O) copy of a per-object field (taken_by, pick_step, drop_step) in each
        layout's object order, whatever order the kernels number objects in."""
        block = self.world.read(name, (self.n_trials,))
        if self.object_order is None:
            return block
        out = np.empty_like(block)
        out[self._t, self.object_order] = block
        return out

    def set_trial(self, name: str, values) -> None:
        copier, lead = self.world.copier, (self.n_trials,)
        values = np.asarray(values, dtype=copier.dtype(name))
        self.world.write(name, np.broadcast_to(values, copier.shape(name, lead)), lead)
