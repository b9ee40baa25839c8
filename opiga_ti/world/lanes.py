"""Cars in the city: lanes round the blocks, and where each trial's cars start.

A lane is the boundary of a rectangle a quarter street outside one city block (none that
would take a car into a nest: the paper's city has 8 lanes, not round the nest's block), so
the two lanes of a street run a quarter street either side of its centre line (half a
street apart) and a lane keeps a quarter street from every building of the city. Each
car drives round one lane, the same way as the other cars of that lane, at
``car_speed_mps``; with ``car_radius_m`` under a quarter street, cars of different
lanes never touch and no car touches a building.

A car's place on its lane is its arc length s in [0, perimeter) from the lane's lower
left corner, counter-clockwise. Cars are dealt to lanes round-robin over a seeded
permutation of the lanes, spaced evenly round each lane from a seeded offset (a car that
would sit on a robot's start slides along the lane to the nearest clear place within its
share of the lane; a lane where one finds none draws a new offset), and each lane's
direction is seeded: all from the trial seed. A car
then stops for a step when its next place would come within a body of a robot or within
`car_spacing` of the car ahead on its lane (kernels/traffic.py), so it never overlaps
either.
"""

from __future__ import annotations

import math

import numpy as np

from ..core.errors import ConfigError
from ..core.rng import S_CAR_DIRECTION, S_CAR_LANES, S_CAR_OFFSET, uniform
from .layouts import LayoutSpec

CAR_GAP_M = 0.01  # clearance kept between cars of one lane beyond their bodies
_SLIDE_M = 0.01  # a car whose start sits on a robot slides along its lane in these steps
_OFFSET_DRAWS = 32  # offsets a lane may draw before its cars give up


def urban_lanes(spec: LayoutSpec, nests: np.ndarray) -> np.ndarray:
    """(R, 4) lane rectangles ``x0, y0, x1, y1`` (m), one round each block of the city but
    those that would take a car into a nest (nests (K, 2))."""
    n, street = spec.blocks_per_side, spec.street_width_m
    pitch = spec.side_m / n
    lo = np.arange(n) * pitch + street / 2 - street / 4
    hi = (np.arange(n) + 1) * pitch - street / 2 + street / 4
    bx, by = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    lanes = np.stack([lo[bx], lo[by], hi[bx], hi[by]], axis=-1).reshape(-1, 4)
    return lanes[
        boundary_distance(nests, lanes).min(axis=0) >= spec.nest_radius_m + spec.car_radius_m
    ]


def boundary_distance(points: np.ndarray, rects: np.ndarray) -> np.ndarray:
    """(N, R) distance (m) from points (N, 2) to the boundaries of rectangles (R, 4)."""
    p = np.asarray(points, dtype=np.float64)[:, None, :]
    x0, y0, x1, y1 = (rects[None, :, k] for k in range(4))
    dx = np.maximum(np.maximum(x0 - p[..., 0], p[..., 0] - x1), 0.0)
    dy = np.maximum(np.maximum(y0 - p[..., 1], p[..., 1] - y1), 0.0)
    inside = np.minimum.reduce([p[..., 0] - x0, x1 - p[..., 0], p[..., 1] - y0, y1 - p[..., 1]])
    return np.where((dx > 0) | (dy > 0), np.hypot(dx, dy), inside)


def car_spacing(radius_m: float) -> float:
    """Least arc length (m) between cars of one lane: two bodies and `CAR_GAP_M` apart even
    across a corner, where the straight distance is at least the arc over sqrt(2)."""
    return math.sqrt(2.0) * (2.0 * radius_m + CAR_GAP_M)


def perimeters(lanes: np.ndarray) -> np.ndarray:
    """(R,) lane perimeters (m)."""
    return 2.0 * ((lanes[:, 2] - lanes[:, 0]) + (lanes[:, 3] - lanes[:, 1]))


def lane_point(r: np.ndarray, s: np.ndarray) -> np.ndarray:
    """(..., 2) positions (m) at arc length s (...) (m) on lanes r (..., 4), counter-clockwise
    from the lower left corner; the numpy twin of the kernels' `_func_lane_point`."""
    w, h = r[..., 2] - r[..., 0], r[..., 3] - r[..., 1]
    s = np.mod(s, 2 * (w + h))
    x = np.select(
        [s < w, s < w + h, s < 2 * w + h],
        [r[..., 0] + s, r[..., 2], r[..., 2] - (s - w - h)],
        r[..., 0],
    )
    y = np.select(
        [s < w, s < w + h, s < 2 * w + h],
        [r[..., 1], r[..., 1] + (s - w), r[..., 3]],
        r[..., 3] - (s - 2 * w - h),
    )
    return np.stack([x, y], axis=-1)


def start_cars(
    lanes: np.ndarray,
    n_cars: int,
    spec: LayoutSpec,
    seeds: np.ndarray,
    robots: np.ndarray,
    clear_m: float,
):
    """Each trial's cars at step 0, each at least `clear_m` from every robot's start.

    Args:
        lanes: (R, 4) the layout's lanes.
        n_cars: cars per trial.
        spec: the layout settings (car radius).
        seeds: (T,) trial seeds.
        robots: (N, 2) the robots' start points (m), the same in every trial.
        clear_m: least centre distance (m) from a car to a robot at the start.

    Returns:
        dict of (T, C) arrays: ``lane`` (int32), ``s`` (arc length, m, float64),
        ``direction`` (+1 counter-clockwise, -1 clockwise; int32) and ``ahead`` (the
        index of the next car on the same lane in its direction; itself when alone).

    Raises:
        ConfigError: no lanes, more cars than a lane holds at `car_spacing`, or a car finds
            no place clear of the robots in its slot.
    """
    T, C, R = len(seeds), n_cars, len(lanes)  # noqa: N806
    if C and R == 0:
        raise ConfigError("layout.cars needs a city: only the urban environment has streets")
    seeds = np.asarray(seeds, dtype=np.uint32)
    per = perimeters(lanes)
    order = np.argsort(uniform(seeds[:, None], 0, np.arange(R)[None, :], S_CAR_LANES), axis=1)
    lane = order[:, np.arange(C) % R]
    rank = np.broadcast_to(np.arange(C) // R, (T, C))
    on_lane = (C - 1 - np.arange(C) % R) // R + 1  # cars sharing each car's lane
    need = car_spacing(spec.car_radius_m)
    if C and (per[lane] / on_lane < need).any():
        raise ConfigError(
            f"{C} cars do not fit the city's lanes at {need:.3f} m apart; use fewer or smaller"
        )
    s = _clear_arc_lengths(lanes, lane, rank, on_lane, need, seeds, robots, clear_m)
    direction = np.where(uniform(seeds[:, None], 0, lane, S_CAR_DIRECTION) < 0.5, 1, -1)
    return {
        "lane": lane.astype(np.int32),
        "s": s,
        "direction": direction.astype(np.int32),
        "ahead": cars_ahead(lane, s, direction, per).astype(np.int32),
    }


def _clear_arc_lengths(lanes, lane, rank, on_lane, need, seeds, robots, clear_m):
    """(T, C) each car's start arc length (m) on its lane: evenly spaced from a seeded
    offset, slid off the robots' starts (`start_cars`)."""
    T, C = lane.shape  # noqa: N806
    R = len(lanes)  # noqa: N806
    per = perimeters(lanes)
    # Evenly spaced from a seeded offset; a car that would sit on a robot's start slides
    # along the lane, nearest first, within half the slack of its slot (so it keeps order
    # and spacing); a lane with a car that finds no place draws a new offset.
    from scipy.spatial import cKDTree

    tree = cKDTree(np.asarray(robots, dtype=np.float64).reshape(-1, 2))
    rects = lanes[lane]
    slack = per[lane] / on_lane - need
    steps = np.arange(int(slack.max(initial=0.0) / 2 / _SLIDE_M) + 1) * _SLIDE_M
    shifts = np.stack([steps, -steps], axis=1).ravel()[1:]
    s = np.zeros((T, C))
    todo = np.ones((T, C), dtype=bool)
    for draw in range(_OFFSET_DRAWS):
        offset = uniform(seeds[:, None], draw, lane, S_CAR_OFFSET) * per[lane]
        base = offset + per[lane] * rank / on_lane
        placed = ~todo
        for shift in shifts:
            idx = np.flatnonzero(todo & ~placed & (np.abs(shift) <= slack / 2))
            if len(idx) == 0:
                if (placed | ~todo).all():
                    break
                continue
            t_i, c_i = np.unravel_index(idx, (T, C))
            cand = np.mod(base[t_i, c_i] + shift, per[lane[t_i, c_i]])
            ok = tree.query(lane_point(rects[t_i, c_i], cand))[0] >= clear_m
            s[t_i[ok], c_i[ok]] = cand[ok]
            placed[t_i[ok], c_i[ok]] = True
        # A lane is done when all its cars found a place; else all of them draw again.
        failed = np.zeros((T, R), dtype=bool)
        np.logical_or.at(failed, (np.repeat(np.arange(T), C), lane.ravel()), ~placed.ravel())
        todo = failed[np.arange(T)[:, None], lane]
        if not todo.any():
            break
    if todo.any():
        raise ConfigError(f"no start for {C} cars keeps them {clear_m:g} m from the robots' starts")
    return s


def cars_ahead(lane: np.ndarray, s: np.ndarray, direction: np.ndarray, per: np.ndarray):
    """(T, C) index of the car ahead of each: on the same lane, the next in the lane's
    direction (cars keep order); itself when alone. Each trial's cars are sorted by (lane,
    arc length `s` along the direction); each points to the next in its lane's run, the
    last to the first. `per`: (R,) lane perimeters (m)."""
    T, C = lane.shape  # noqa: N806
    key = np.argsort(lane * 4.0 * per.max(initial=1.0) + s * direction, axis=1, kind="stable")
    lane_sorted = np.take_along_axis(lane, key, axis=1)
    nxt = np.roll(key, -1, axis=1)
    new_run = np.ones((T, C), dtype=bool)
    new_run[:, 1:] = lane_sorted[:, 1:] != lane_sorted[:, :-1]
    run_start = np.maximum.accumulate(np.where(new_run, np.arange(C), 0), axis=1)
    last = np.ones((T, C), dtype=bool)
    last[:, :-1] = new_run[:, 1:]
    target = np.where(last, np.take_along_axis(key, run_start, axis=1), nxt)
    ahead = np.empty((T, C), dtype=np.int64)
    np.put_along_axis(ahead, key, target, axis=1)
    return ahead
