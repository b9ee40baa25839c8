"""The static part of a run: layouts turned into what the kernels read.

Paper-sized arenas use a clearance grid and a homing grid at `grid_cell_m`
(one load per query). Spatial scenes (large arenas or populations) bin
buildings and objects (opiga_ti.world.spatial), file robots in a cell list, and keep
a homing grid only for layouts with buildings, at most 1024 cells a side.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .. import kernels
from ..config.sim import SimConfig
from ..core.errors import ConfigError
from ..kernels import SpatialCapacity
from ..world.grids import (
    HOME_DIRECT,
    clearance_grid,
    distance_to_obstacles,
    home_direction_codes,
    home_grids,
)
from ..world.layouts import Layout
from ..world.spatial import BinnedIndex, SortedIndex, object_index, rect_index, robot_cells

SPATIAL_FROM_ROBOTS = 256  # auto: spatial scenes from this population ...
SPATIAL_FROM_SIDE_M = 8.0  # ... or this arena side up
NAV_MAX_CELLS = 1024  # homing-grid cells per side in spatial scenes
BIN_M = 0.5  # building bins
CLEAR_CAP_M = 0.5  # spatial clearance is exact up to this distance

_GRID_CACHE: dict = {}


def layout_grids(layout: Layout, cell_m: float, radius_m: float):
    """(clearance (G, G), home direction (G, G, 2), home nest (G, G)) of a layout, cached
    (opiga_ti.world.grids.home_grids).

    They depend only on the walls, buildings and nests, which key the cache.
    """
    key = (
        layout.side_m,
        layout.nests.tobytes(),
        layout.nest_radius_m,
        layout.buildings.tobytes(),
        cell_m,
        radius_m,
    )
    if key not in _GRID_CACHE:
        if len(_GRID_CACHE) > 64:
            _GRID_CACHE.clear()
        clr = clearance_grid(layout, cell_m)
        _GRID_CACHE[key] = (clr, *home_grids(layout, clr, cell_m, radius_m))
    return _GRID_CACHE[key]


def scan_reach_m(config: SimConfig, layout: Layout) -> float:
    """The farthest (m, centre to centre) a robot picks up or sees an object: the larger
    of the camera range and the pickup distance (body plus object radius)."""
    return max(config.robot.camera_range_m, config.robot.radius_m + layout.object_radius_m)


def object_candidates(layout: Layout, reach_m: float, words: int) -> np.ndarray:
    """(CAND_CELLS, CAND_CELLS, words) uint32: per candidate cell of a grid world (side /
    CAND_CELLS a side), the bit set of the layout's objects (object o: bit o % 32 of word
    o // 32) that lie within `reach_m` (m) of some point of the cell, with a millimetre
    to spare for rounding: every object a robot in the cell may pick up or see."""
    n = kernels.codes.CAND_CELLS
    h = layout.side_m / n
    centres = (np.arange(n) + 0.5) * h
    objects = np.asarray(layout.objects, dtype=np.float64).reshape(-1, 2)
    limit = reach_m + h * math.sqrt(0.5) + 1e-3
    dx = centres[:, None] - objects[None, :, 0]  # (n, O)
    dy = centres[:, None] - objects[None, :, 1]
    near = dx[:, None, :] ** 2 + dy[None, :, :] ** 2 < limit * limit  # (n, n, O)
    bits = np.zeros((n, n, 32 * words), dtype=bool)
    bits[..., : len(objects)] = near
    return np.packbits(bits, axis=-1, bitorder="little").view("<u4").astype(np.uint32)


def _free(layout: Layout, pts: np.ndarray, radius: float) -> np.ndarray:
    """Points at least radius + 1 cm from walls and buildings."""
    return distance_to_obstacles(layout, pts[:, 0], pts[:, 1]) >= radius + 0.01


def start_positions(layout: Layout, n: int, radius: float, gap: float) -> np.ndarray:
    """(n, 2) float32 start points in hexagonal rings around the nests, `gap` (m) between
    bodies, each at least radius + 1 cm from walls and buildings (cars start clear of
    them: opiga_ti.world.lanes.start_cars). With K nests, robot i starts at nest i mod K.

    Raises:
        ConfigError: when n robots do not fit in the arena's free space.
    """
    nests = layout.nests
    if len(nests) == 1:
        return _rings(layout, n, radius, gap, nests[0])
    out = np.empty((n, 2), dtype=np.float32)
    for k, centre in enumerate(nests[: min(n, len(nests))]):
        out[k :: len(nests)] = _rings(layout, len(range(k, n, len(nests))), radius, gap, centre)
    from scipy.spatial import cKDTree

    if len(cKDTree(out).query_pairs(0.999 * (2.0 * radius + gap))):  # float32 rounding
        raise ConfigError(
            f"cannot place {n} robots round {len(nests)} nests in the {layout.env} arena:"
            " the nests' start rings overlap"
        )
    return out


def _rings(layout, n, radius, gap, centre) -> np.ndarray:
    """(n, 2) float32 points in hexagonal rings round `centre` (see `start_positions`)."""
    spacing = 2.0 * radius + gap
    cx, cy = centre
    corners = np.array([(math.cos(math.pi / 3 * k), math.sin(math.pi / 3 * k)) for k in range(7)])
    placed, count, ring = [], 0, 0
    while count < n:
        if ring * spacing > layout.side_m:
            raise ConfigError(
                f"cannot place {n} robots in the {layout.env} arena (side {layout.side_m} m): "
                f"only {count} fit"
            )
        if ring == 0:
            pts = np.array([[cx, cy]])
        else:
            f = np.arange(ring)[:, None] / ring
            pts = np.concatenate(
                [corners[k] + f * (corners[k + 1] - corners[k]) for k in range(6)]
            ) * (ring * spacing) + [cx, cy]
        pts = pts[_free(layout, pts, radius)][: n - count]
        placed.append(pts)
        count += len(pts)
        ring += 1
    return np.concatenate(placed).astype(np.float32)


def spread_positions(layout: Layout, n: int, radius: float, gap: float) -> np.ndarray:
    """(n, 2) float32 start points spread over the whole arena: a jittered square
    lattice, free cells only, seeded by the layout (the same for every trial).

    Raises:
        ConfigError: when n robots do not fit.
    """
    side = layout.side_m
    rng = np.random.default_rng(np.random.SeedSequence([layout.env_seed, 0x5EED]))
    for m in range(max(1, math.ceil(math.sqrt(n))), 1 << 16):
        spacing = side / m
        slack = spacing - 2.0 * radius - gap
        if slack < 0:
            break
        centres = (
            np.stack(np.meshgrid(np.arange(m), np.arange(m), indexing="ij"), -1).reshape(-1, 2)
            + 0.5
        ) * spacing
        pts = centres + rng.uniform(-slack / 2, slack / 2, centres.shape)
        pts = pts[_free(layout, pts, radius)]
        if len(pts) >= n:
            return pts[np.sort(rng.permutation(len(pts))[:n])].astype(np.float32)
    raise ConfigError(f"cannot spread {n} robots over the {layout.env} arena (side {side} m)")


@dataclass
class Scene:
    """Layouts plus the kernels' view of them (see the module docstring)."""

    layouts: list
    spatial: bool
    starts: list  # (N, 2) per layout
    grid_n: int = 1
    clr: list = field(default_factory=list)  # (G, G) per layout (grid scenes)
    nav: list = field(default_factory=list)  # per layout: (NG, NG, 2) grid, or spatial codes
    nav_cell_m: float = 1.0
    nest_of: list = field(default_factory=list)  # per layout: (NG, NG) home nest, or None
    rects: BinnedIndex | None = None
    objects: SortedIndex | None = None
    robot_bins: int = 1
    robot_cell_m: float = 1.0

    @property
    def grid_capacity(self) -> int:
        return 64 * math.ceil(self.grid_n / 64) if not self.spatial else 1

    @property
    def nav_n(self) -> int:
        return max((h.shape[0] for h in self.nav), default=1)

    @property
    def nests(self) -> int:
        """The most nests of any layout."""
        return max(len(lay.nests) for lay in self.layouts)

    def spatial_capacity(self) -> SpatialCapacity | None:
        if not self.spatial:
            return None
        return SpatialCapacity(
            rects=max(1, max(len(lay.buildings) for lay in self.layouts)),
            rect_bins=self.rects.bins,
            rect_per_bin=self.rects.items.shape[-1],
            obj_bins=self.objects.bins,
            robot_bins=self.robot_bins,
            nav=self.nav_n,
        )


def use_spatial(config: SimConfig) -> bool:
    if config.spatial != "auto":
        return config.spatial == "on"
    return config.n_robots >= SPATIAL_FROM_ROBOTS or config.layout.side_m > SPATIAL_FROM_SIDE_M


def build_scene(config: SimConfig, layouts: list[Layout]) -> Scene:
    """Everything static the kernels need for these layouts."""
    r = config.robot.radius_m
    gap = config.robot.collision_distance_m + 0.01
    place = start_positions if config.start == "nest" else spread_positions
    starts = [place(lay, config.n_robots, r, gap) for lay in layouts]
    multi = [len(lay.nests) > 1 for lay in layouts]
    if not use_spatial(config):
        grids = [layout_grids(lay, config.grid_cell_m, r) for lay in layouts]
        return Scene(
            layouts=layouts,
            spatial=False,
            starts=starts,
            grid_n=grids[0][0].shape[0],
            clr=[c for c, _, _ in grids],
            nav=[h for _, h, _ in grids],
            nav_cell_m=config.grid_cell_m,
            nest_of=[k if m else None for (_, _, k), m in zip(grids, multi, strict=True)],
        )
    reach = max(config.robot.camera_range_m, config.robot.sensor_range_m)
    if reach > CLEAR_CAP_M:
        raise ConfigError(
            f"camera and sensor ranges must not exceed {CLEAR_CAP_M} m in spatial worlds "
            f"(got {reach} m): rays are traced against one bin of buildings"
        )
    side = layouts[0].side_m
    nav_cell = max(config.grid_cell_m, side / NAV_MAX_CELLS)
    nav, nest_of = [], []
    for lay, m in zip(layouts, multi, strict=True):
        if len(lay.buildings) or m:
            _, home, nest = layout_grids(lay, nav_cell, r)
            nav.append(home_direction_codes(home))
            nest_of.append(nest if m else None)
        else:
            nav.append(np.full((1, 1), HOME_DIRECT, dtype=np.uint8))
            nest_of.append(None)
    bins, cell = robot_cells(side, config.robot.interaction_reach_m)
    return Scene(
        layouts=layouts,
        spatial=True,
        starts=starts,
        nav=nav,
        nav_cell_m=nav_cell,
        nest_of=nest_of,
        rects=rect_index(layouts, BIN_M, CLEAR_CAP_M),
        # Half the larger of the camera and pickup ranges: a searching robot's scan box
        # (pickup disc and view) then spans about 3 x 4 bins, a third of the area of
        # the 3 x 3 camera-range bins it scanned before.
        objects=object_index(layouts, scan_reach_m(config, layouts[0]) / 2),
        robot_bins=bins,
        robot_cell_m=cell,
    )
