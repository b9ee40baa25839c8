"""The paper's three foraging arenas (section 3.3, Fig. 1), generated from a seed.

- ``rn``: objects uniform at random.
- ``pl``: cluster centres uniform at random; each cluster holds ``k`` objects, ``k`` in
  ``1..cluster_max`` with ``P(k) ~ k^-cluster_exponent``, scattered uniformly in a disc of
  ``cluster_radius_m`` around its centre.
- ``urban``: the arena is a ``blocks_per_side`` x ``blocks_per_side`` grid of blocks with streets
  of ``street_width_m`` between them and half a street along each wall; each block holds one
  building whose width and height are each a uniform fraction in
  ``[building_fill - 0.25, building_fill + 0.25]`` (clipped to ``[0.1, 1]``) of the block, at a
  uniform offset inside it. A building within ``nest_radius_m + nest_clear_m`` of the centre is
  dropped. Objects are then placed as in RN. With ``cars``, the layout also lists the
  car lanes (`opiga_ti.world.lanes.urban_lanes`).

Nests: ``nests_per_side`` m gives m x m nests at the centres of an m x m tiling of the
arena (one: the arena centre); in a city, those that would overlap a building are left
out.

Every object centre is at least ``wall_margin_m`` from the walls and from every building, more
than ``nest_radius_m + object_radius_m`` from every nest centre, and at least two object radii
from every other object. Sampling is rejection
sampling that gives up after 1000 rejections in a row; a request that cannot be met raises
:class:`ConfigError`. Randomness comes only from
``np.random.default_rng(np.random.SeedSequence([env_seed, code]))`` with a fixed code per
environment, so ``(env, env_seed, spec)`` fixes the layout.
"""

from __future__ import annotations

import math

import numpy as np

from ..core.errors import ConfigError
from ..core.values import seed_value
from .lanes import urban_lanes
from .layouts import Layout, LayoutSpec, nearest_nest, rect_distance

ENV_CODE = {"rn": 1, "pl": 2, "urban": 3}  # second word of the layout's SeedSequence
_TRIES_PER_OBJECT = 1000  # rejection sampling gives up after this many rejections in a row
_BATCH = 64  # candidates drawn per call of a sampler
_BULK_FROM = 1000  # counts above this use the k-d tree placement
_FILL_SPREAD = 0.25  # building size fraction is uniform in building_fill +- this


def _place(n, sample, ok, min_dist, taken):
    """Rejection-sample ``n`` points, each ``>= min_dist`` from ``taken`` and from each other.

    Args:
        n: number of points wanted.
        sample: ``sample(k) -> (k, 2)`` candidate points.
        ok: ``ok(points) -> (k,) bool``, the static constraints (walls, nest, buildings).
        min_dist: minimum centre distance, metres (0 for no overlap test).
        taken: ``(T, 2)`` points already placed.

    Returns:
        ``(n, 2)`` points, or None if ``_TRIES_PER_OBJECT`` candidates in a row were rejected.
    """
    if n > _BULK_FROM:
        return _place_bulk(n, sample, ok, min_dist, taken)
    pts = np.empty((len(taken) + n, 2))
    pts[: len(taken)] = taken
    m, fails = len(taken), 0
    while m < len(pts) and fails < _TRIES_PER_OBJECT:
        cand = sample(_BATCH)
        for c, good in zip(cand, ok(cand), strict=True):
            if good and (m == 0 or np.min(np.sum((pts[:m] - c) ** 2, axis=1)) >= min_dist**2):
                pts[m], m, fails = c, m + 1, 0
            else:
                fails += 1
            if m == len(pts) or fails == _TRIES_PER_OBJECT:
                break
    return pts[len(taken) :] if m == len(pts) else None


def _place_bulk(n, sample, ok, min_dist, taken):
    """`_place` for large counts: candidates in bulk, overlaps found with a k-d tree.

    Same constraints as `_place`; O(n log n) instead of O(n^2), so scaled-up
    arenas with 10^5-10^6 objects generate in seconds.
    """
    from scipy.spatial import cKDTree

    accepted = np.asarray(taken, dtype=np.float64).reshape(-1, 2)
    need = n
    for _ in range(64):
        cand = sample(max(2 * need, _BATCH))
        cand = cand[ok(cand)]
        if min_dist > 0 and len(cand):
            if len(accepted):
                near, _ = cKDTree(accepted).query(cand, distance_upper_bound=min_dist)
                cand = cand[~np.isfinite(near)]
            pairs = cKDTree(cand).query_pairs(min_dist, output_type="ndarray")
            drop = np.zeros(len(cand), dtype=bool)
            drop[pairs.max(axis=1)] = True
            cand = cand[~drop]
        cand = cand[:need]
        accepted = np.concatenate([accepted, cand])
        need -= len(cand)
        if need == 0:
            return accepted[len(taken) :]
    return None


def _urban_buildings(rng, spec: LayoutSpec) -> np.ndarray:
    """One building per city block, ``(B, 4)`` rows ``x0, y0, x1, y1``, the nest kept clear."""
    n, street = spec.blocks_per_side, spec.street_width_m
    extent = spec.side_m / n - street  # block side; half a street along each wall
    if extent <= 0:
        raise ConfigError(
            f"urban buildings do not fit: {n} blocks per side with {street} m streets need a side"
            f" over {n * street:g} m (side is {spec.side_m} m)"
        )
    lo = max(0.1, spec.building_fill - _FILL_SPREAD)
    hi = min(1.0, spec.building_fill + _FILL_SPREAD)
    size = extent * rng.uniform(lo, hi, size=(n, n, 2))
    corner = np.stack(np.meshgrid(np.arange(n), np.arange(n), indexing="ij"), axis=-1)
    start = corner * (spec.side_m / n) + street / 2 + rng.uniform(size=(n, n, 2)) * (extent - size)
    rects = np.concatenate([start, start + size], axis=-1).reshape(-1, 4)
    centre = np.full((1, 2), spec.side_m / 2)
    rects = rects[rect_distance(centre, rects)[0] > spec.nest_radius_m + spec.nest_clear_m]
    if len(rects) == 0:
        raise ConfigError(
            f"no urban building fits outside the nest clearance"
            f" ({spec.nest_radius_m + spec.nest_clear_m:g} m) in a {spec.side_m} m arena"
        )
    return rects


def nest_grid(spec: LayoutSpec, buildings: np.ndarray) -> np.ndarray:
    """(K, 2) nest centres: the centres of an m x m tiling of the arena (m =
    ``nests_per_side``), x-major, without those whose disc would overlap a building (so a
    city keeps about a nest per tile of free space).

    Raises:
        ConfigError: nests closer than 4 radii, or every nest would overlap a building.
    """
    m, side, r = spec.nests_per_side, spec.side_m, spec.nest_radius_m
    if m > 1 and side / m < 4 * r:
        raise ConfigError(
            f"layout.nests_per_side = {m} puts nests {side / m:g} m apart in a {side:g} m"
            f" arena; they need 4 nest radii ({4 * r:g} m)"
        )
    c = (np.arange(m) + 0.5) * side / m
    nests = np.stack(np.meshgrid(c, c, indexing="ij"), axis=-1).reshape(-1, 2)
    if len(buildings):
        nests = nests[rect_distance(nests, buildings).min(axis=1) >= r]
    if len(nests) == 0:
        raise ConfigError(f"every one of the {m} x {m} nests would overlap a building")
    return nests


def _clustered_objects(rng, spec: LayoutSpec, ok, where: str):
    """PL's objects: ``(objects (O, 2) m, cluster_of (O,))``, cluster sizes drawn from
    the power law, each cluster's objects placed in a disc round its centre; `ok` says
    which points are free, `where` names the layout in errors."""
    side, margin, r_obj = spec.side_m, spec.wall_margin_m, spec.object_radius_m
    lo, hi = margin + spec.cluster_radius_m, side - margin - spec.cluster_radius_m
    if hi <= lo:
        raise ConfigError(f"no room for clusters of radius {spec.cluster_radius_m} m in {where}")
    centres = _place(
        spec.n_clusters, lambda k: rng.uniform(lo, hi, size=(k, 2)), ok, 0.0, np.zeros((0, 2))
    )
    if centres is None:
        raise ConfigError(f"cannot place {spec.n_clusters} cluster centres in {where}")
    k = np.arange(1, spec.cluster_max + 1)
    p = k ** -float(spec.cluster_exponent)
    sizes = rng.choice(k, size=spec.n_clusters, p=p / p.sum())
    objects = np.zeros((0, 2))
    for c, size in zip(centres, sizes, strict=True):

        def in_disc(m, c=c):
            r = spec.cluster_radius_m * np.sqrt(rng.uniform(size=m))
            a = rng.uniform(0, 2 * np.pi, size=m)
            return c + np.stack([r * np.cos(a), r * np.sin(a)], axis=1)

        new = _place(int(size), in_disc, ok, 2 * r_obj, objects)
        if new is None:
            raise ConfigError(
                f"cannot place a cluster of {size} objects within {spec.cluster_radius_m} m"
                f" of its centre in {where}: objects would overlap or leave the free space"
            )
        objects = np.concatenate([objects, new])
    return objects, np.repeat(np.arange(spec.n_clusters), sizes)


def generate(env: str, env_seed: int, spec: LayoutSpec | None = None) -> Layout:
    """Generate the layout of ``env`` from ``env_seed``.

    Args:
        env: ``"rn"``, ``"pl"`` or ``"urban"``.
        env_seed: non-negative integer; the same ``(env, env_seed, spec)`` gives the same layout.
        spec: environment settings (default ``LayoutSpec()``; None means the default too).

    Returns:
        The :class:`Layout`.

    Raises:
        ConfigError: bad seed, or constraints that cannot be met (too many objects
            for the free space, buildings that do not fit).
    """
    spec = LayoutSpec() if spec is None else spec
    seed_value("env_seed", env_seed)
    rng = np.random.default_rng(np.random.SeedSequence([int(env_seed), ENV_CODE[env]]))
    side, margin, r_obj = spec.side_m, spec.wall_margin_m, spec.object_radius_m
    buildings = _urban_buildings(rng, spec) if env == "urban" else np.zeros((0, 4))
    nests = nest_grid(spec, buildings)
    where = f"the {env} layout (side {side} m)"

    def ok(p):
        inside = np.all((p >= margin) & (p <= side - margin), axis=1)
        clear = nearest_nest(p, nests)[0] > spec.nest_radius_m + r_obj
        if len(buildings):
            clear &= np.all(rect_distance(p, buildings) >= margin, axis=1)
        return inside & clear

    def uniform(lo, hi):
        return lambda k: rng.uniform(lo, hi, size=(k, 2))

    if env in ("rn", "urban"):
        n = spec.n_objects
        # Discs of radius r_obj around the centres are disjoint: a quick area bound first.
        too_many = n * math.pi * r_obj**2 > (side - 2 * margin + 2 * r_obj) ** 2
        sample = uniform(margin, side - margin)
        objects = None if too_many else _place(n, sample, ok, 2 * r_obj, np.zeros((0, 2)))
        if objects is None:
            raise ConfigError(f"cannot place {n} objects in {where}: not enough free space")
        cluster_of = np.full(n, -1)
    else:
        objects, cluster_of = _clustered_objects(rng, spec, ok, where)
    return Layout(
        env=env,
        env_seed=int(env_seed),
        side_m=side,
        nest_xy=tuple(nests[0]),
        nest_radius_m=spec.nest_radius_m,
        object_radius_m=r_obj,
        buildings=buildings,
        objects=objects,
        cluster_of=cluster_of,
        nests=nests,
        lanes=urban_lanes(spec, nests) if env == "urban" else None,  # cars or not
    )
