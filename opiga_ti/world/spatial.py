"""Indexes for spatial worlds (large arenas, large populations), built in numpy.

- buildings binned by position: each bin lists the rectangles within `cap_m`
  of it, so an in-kernel clearance query reads one bin and is exact to `cap_m`;
- objects sorted by bin (the kernels number them in this order; a robot scans
  the bins under a box around its pickup disc and view, one run of the sorted
  array per column of bins);
- the robot cell list's size (cells at least twice the interaction reach wide).

Arrays have a leading layout axis; bins are [ix, iy] over [0, side]^2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .layouts import Layout


@dataclass
class BinnedIndex:
    """counts (L, B, B) int32 and items (L, B, B, K) int32, bin side `bin_m` metres."""

    counts: np.ndarray
    items: np.ndarray
    bin_m: float

    @property
    def bins(self) -> int:
        return self.counts.shape[1]


def _bins_per_side(side_m: float, bin_m: float) -> int:
    return max(1, math.ceil(side_m / bin_m - 1e-9))


def _fill(lists: list, n_layouts: int, bins: int, bin_m: float) -> BinnedIndex:
    per_bin = max(1, max((len(v) for d in lists for v in d.values()), default=1))
    counts = np.zeros((n_layouts, bins, bins), dtype=np.int32)
    items = np.zeros((n_layouts, bins, bins, per_bin), dtype=np.int32)
    for k, d in enumerate(lists):
        for (bx, by), ids in d.items():
            counts[k, bx, by] = len(ids)
            items[k, bx, by, : len(ids)] = ids
    return BinnedIndex(counts, items, bin_m)


def rect_index(layouts: list[Layout], bin_m: float, cap_m: float) -> BinnedIndex:
    """Each bin lists every building whose distance to the bin is under `cap_m`."""
    side = layouts[0].side_m
    bins = _bins_per_side(side, bin_m)
    lists = []
    for layout in layouts:
        d: dict = {}
        for r, (x0, y0, x1, y1) in enumerate(layout.buildings):
            lo_x = max(0, int((x0 - cap_m) / bin_m))
            hi_x = min(bins - 1, int((x1 + cap_m) / bin_m))
            lo_y = max(0, int((y0 - cap_m) / bin_m))
            hi_y = min(bins - 1, int((y1 + cap_m) / bin_m))
            for bx in range(lo_x, hi_x + 1):
                for by in range(lo_y, hi_y + 1):
                    d.setdefault((bx, by), []).append(r)
        lists.append(d)
    return _fill(lists, len(layouts), bins, bin_m)


@dataclass
class SortedIndex:
    """Items sorted by bin: bin b = bx * bins + by holds order[start[b]:start[b + 1]].

    start (L, bins^2 + 1) int32, order (L, K) int32 item ids, bin side `bin_m` metres.
    """

    start: np.ndarray
    order: np.ndarray
    bins: int
    bin_m: float


def object_index(layouts: list[Layout], bin_m: float) -> SortedIndex:
    """Objects sorted by the bin of their centre."""
    side = layouts[0].side_m
    bins = _bins_per_side(side, bin_m)
    n_max = max(1, max(len(lay.objects) for lay in layouts))
    start = np.zeros((len(layouts), bins * bins + 1), dtype=np.int32)
    order = np.zeros((len(layouts), n_max), dtype=np.int32)
    for k, layout in enumerate(layouts):
        cell = np.clip((layout.objects / bin_m).astype(np.int64), 0, bins - 1)
        key = cell[:, 0] * bins + cell[:, 1]
        order[k, : len(key)] = np.argsort(key, kind="stable")
        start[k, 1:] = np.cumsum(np.bincount(key, minlength=bins * bins))
    return SortedIndex(start, order, bins, bin_m)


def robot_cells(side_m: float, reach_m: float, min_cell_m: float = 0.5) -> tuple[int, float]:
    """(cells per side, cell side m) of a robot cell list whose 2 x 2 query covers reach_m:
    cells at least 2 reach_m wide."""
    cell = max(2.0 * reach_m, min_cell_m)
    n = max(1, math.floor(side_m / cell))
    return n, side_m / n
