"""Arena layouts of the three foraging environments (paper section 3.3, Fig. 1).

A layout is the static part of a trial: a square walled arena ``[0, side]^2``, the nest disc at
its centre, rectangular buildings (Urban only) and the object centres. All lengths are metres.

- ``rn``: objects uniform at random.
- ``pl``: cluster centres uniform at random; each cluster holds ``k`` objects, ``k`` in
  ``1..cluster_max`` with ``P(k) ~ k^-cluster_exponent``, scattered uniformly in a disc of
  ``cluster_radius_m`` around its centre.
- ``urban``: the arena is a ``blocks_per_side`` x ``blocks_per_side`` grid of blocks with streets
  of ``street_width_m`` between them and half a street along each wall; each block holds one
  building whose width and height are each a uniform fraction in
  ``[building_fill - 0.25, building_fill + 0.25]`` (clipped to ``[0.1, 1]``) of the block, at a
  uniform offset inside it. A building within ``nest_radius_m + nest_clear_m`` of the centre is
  dropped. Objects are then placed as in RN.

Every object centre is at least ``wall_margin_m`` from the walls and from every building, more
than ``nest_radius_m + object_radius_m`` from the nest centre, and at least two object radii from
every other object. Sampling is rejection sampling that gives up after 1000 rejections in a row; a
request that cannot be met raises :class:`ConfigError`. Randomness comes only from
``np.random.default_rng(np.random.SeedSequence([env_seed, code]))`` with a fixed code per
environment, so ``(env, env_seed, spec)`` fixes the layout.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from opiga_ti.errors import ConfigError
from opiga_ti.values import Strict, seed_value

ENVIRONMENTS = ("rn", "pl", "urban")
_ENV_CODE = {"rn": 1, "pl": 2, "urban": 3}  # second word of the layout's SeedSequence
_TITLES = {"rn": "RN", "pl": "PL", "urban": "Urban"}
_TRIES_PER_OBJECT = 1000  # rejection sampling gives up after this many rejections in a row
_BATCH = 64  # candidates drawn per call of a sampler
_FILL_SPREAD = 0.25  # building size fraction is uniform in building_fill +- this


@dataclass(frozen=True)
class LayoutSpec(Strict):
    """Settings a layout is generated from; lengths in metres. Ranges are checked on creation."""

    SECTION = "layout"

    side_m: float = 2.0
    nest_radius_m: float = 0.25
    n_objects: int = 20
    n_clusters: int = 20
    cluster_max: int = 5
    cluster_exponent: float = 2.0
    cluster_radius_m: float = 0.1
    object_radius_m: float = 0.02
    wall_margin_m: float = 0.1
    blocks_per_side: int = 3
    street_width_m: float = 0.3
    building_fill: float = 0.55
    nest_clear_m: float = 0.15

    def __post_init__(self):
        super().__post_init__()

        def bad(name, need):
            return ConfigError(f"layout.{name} must be {need}, got {getattr(self, name)!r}")

        rules = {
            "side_m": (self.side_m > 0, "> 0"),
            "nest_radius_m": (0 < 2 * self.nest_radius_m < self.side_m, "in (0, side_m / 2)"),
            "n_objects": (self.n_objects >= 0, ">= 0"),
            "n_clusters": (self.n_clusters >= 0, ">= 0"),
            "cluster_max": (self.cluster_max >= 1, ">= 1"),
            "cluster_radius_m": (self.cluster_radius_m > 0, "> 0"),
            "object_radius_m": (self.object_radius_m > 0, "> 0"),
            "wall_margin_m": (self.wall_margin_m >= self.object_radius_m, ">= object_radius_m"),
            "blocks_per_side": (self.blocks_per_side >= 1, ">= 1"),
            "street_width_m": (self.street_width_m > 0, "> 0"),
            "building_fill": (0 < self.building_fill <= 1, "in (0, 1]"),
            "nest_clear_m": (self.nest_clear_m >= 0, ">= 0"),
        }
        for name, (good, need) in rules.items():
            if not good:
                raise bad(name, need)


def _check_env(env, env_seed) -> None:
    """Raise ConfigError unless ``env`` is known and ``env_seed`` is a non-negative integer."""
    if env not in ENVIRONMENTS:
        raise ConfigError(f"unknown environment {env!r}; choose one of {ENVIRONMENTS}")
    seed_value("env_seed", env_seed)


@dataclass(frozen=True, eq=False)
class Layout:
    """One generated arena. Arrays are float64/int64 copies, made read-only.

    Attributes:
        env: environment name, one of ``ENVIRONMENTS``.
        env_seed: the seed the layout was generated from.
        side_m: arena side; the arena is ``[0, side_m]^2``, walled.
        nest_xy: nest centre ``(x, y)`` in metres (the arena centre).
        nest_radius_m: nest disc radius.
        object_radius_m: object radius.
        buildings: ``(B, 4)`` rows ``x0, y0, x1, y1`` with ``x0 < x1``, ``y0 < y1``; ``(0, 4)``
            for RN and PL.
        objects: ``(O, 2)`` object centres.
        cluster_of: ``(O,)`` PL cluster index of each object, ``-1`` for RN and Urban.

    ``==`` is identity (arrays have no single truth value); use :meth:`same_as`.
    """

    env: str
    env_seed: int
    side_m: float
    nest_xy: tuple[float, float]
    nest_radius_m: float
    object_radius_m: float
    buildings: np.ndarray
    objects: np.ndarray
    cluster_of: np.ndarray

    def __post_init__(self):
        _check_env(self.env, self.env_seed)
        try:
            arrays = {
                "buildings": np.array(self.buildings, np.float64).reshape(-1, 4),
                "objects": np.array(self.objects, np.float64).reshape(-1, 2),
                "cluster_of": np.array(self.cluster_of, np.int64).reshape(-1),
            }
            nest = tuple(float(v) for v in self.nest_xy)
        except (TypeError, ValueError) as e:
            raise ConfigError(f"layout arrays have the wrong shape or type: {e}") from None
        if len(nest) != 2 or len(arrays["cluster_of"]) != len(arrays["objects"]):
            raise ConfigError("layout: nest_xy needs 2 values and cluster_of one per object")
        for name, a in arrays.items():
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        object.__setattr__(self, "nest_xy", nest)
        object.__setattr__(self, "env_seed", int(self.env_seed))
        for name in ("side_m", "nest_radius_m", "object_radius_m"):
            object.__setattr__(self, name, float(getattr(self, name)))
        self._check_geometry()

    def _check_geometry(self) -> None:
        """Raise ConfigError unless the nest, buildings and objects fit the arena: every
        object inside the walls by its radius, outside every building and the nest."""
        side, r = self.side_m, self.object_radius_m
        values = [side, self.nest_radius_m, r, *self.nest_xy]
        arrays = (self.buildings, self.objects)
        if not (all(map(math.isfinite, values)) and all(np.isfinite(a).all() for a in arrays)):
            raise ConfigError("layout: every length and coordinate must be a finite number")
        if not (side > 0 and self.nest_radius_m > 0 and r > 0):
            raise ConfigError("layout: side_m, nest_radius_m and object_radius_m must be > 0")
        (nx, ny), nest_r = self.nest_xy, self.nest_radius_m
        if min(nx, ny) < nest_r or max(nx, ny) > side - nest_r:
            raise ConfigError(f"layout: the nest disc at {self.nest_xy} leaves the arena")
        b = self.buildings
        flat = (b[:, 0] >= b[:, 2]) | (b[:, 1] >= b[:, 3])
        if flat.any() or (b < 0).any() or (b > side).any():
            raise ConfigError("layout: every building must be x0 < x1, y0 < y1 inside the arena")
        o = self.objects

        def refuse(k, what):
            raise ConfigError(f"layout: object {k} at ({o[k, 0]:g}, {o[k, 1]:g}) {what}")

        outside = ((o < r) | (o > side - r)).any(axis=1)
        if outside.any():
            refuse(int(np.argmax(outside)), "is not inside the arena")
        if len(b) and len(o):
            inside = (_rect_dist(o, b) < r).any(axis=1)
            if inside.any():
                refuse(int(np.argmax(inside)), "overlaps a building")
            if (_rect_dist(np.array([self.nest_xy]), b) < nest_r).any():
                raise ConfigError("layout: a building overlaps the nest")
        in_nest = np.hypot(o[:, 0] - nx, o[:, 1] - ny) <= nest_r + r
        if in_nest.any():
            refuse(int(np.argmax(in_nest)), "lies in the nest")

    def same_as(self, other: Layout) -> bool:
        """True if every field is equal (arrays compared with ``np.array_equal``)."""
        return all(
            np.array_equal(getattr(self, f.name), getattr(other, f.name)) for f in fields(self)
        )

    def to_dict(self) -> dict:
        """Plain JSON-ready dict: scalars, and arrays as nested lists."""
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        for name in ("nest_xy", "buildings", "objects", "cluster_of"):
            d[name] = np.asarray(d[name]).tolist()
        return d

    @classmethod
    def from_dict(cls, d: dict) -> Layout:
        """Inverse of :meth:`to_dict`; missing or unknown keys raise ConfigError."""
        names = {f.name for f in fields(cls)}
        if not isinstance(d, dict) or set(d) != names:
            got = set(d) if isinstance(d, dict) else type(d).__name__
            raise ConfigError(f"layout needs exactly the keys {sorted(names)}, got {got}")
        return cls(**d)

    def to_json(self) -> str:
        """JSON text; floats are written exactly, so the round trip is lossless."""
        return json.dumps(self.to_dict(), indent=1)

    @classmethod
    def from_json(cls, text: str) -> Layout:
        """Layout from :meth:`to_json` text."""
        try:
            d = json.loads(text)
        except json.JSONDecodeError as e:
            raise ConfigError(f"layout is not valid JSON: {e}") from None
        return cls.from_dict(d)

    def save(self, path) -> None:
        """Write the layout as JSON to ``path``."""
        Path(path).write_text(self.to_json() + "\n")

    @classmethod
    def load(cls, path) -> Layout:
        """Read a layout written by :meth:`save`."""
        try:
            text = Path(path).read_text()
        except OSError as e:
            raise ConfigError(f"cannot read layout file {path}: {e.strerror}") from None
        return cls.from_json(text)


def _rect_dist(points: np.ndarray, rects: np.ndarray) -> np.ndarray:
    """Distances ``(N, B)`` from points ``(N, 2)`` to axis-aligned rectangles ``(B, 4)``."""
    p = points[:, None, :]
    dx = np.maximum(np.maximum(rects[:, 0] - p[..., 0], p[..., 0] - rects[:, 2]), 0.0)
    dy = np.maximum(np.maximum(rects[:, 1] - p[..., 1], p[..., 1] - rects[:, 3]), 0.0)
    return np.hypot(dx, dy)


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
    rects = rects[_rect_dist(centre, rects)[0] > spec.nest_radius_m + spec.nest_clear_m]
    if len(rects) == 0:
        raise ConfigError(
            f"no urban building fits outside the nest clearance"
            f" ({spec.nest_radius_m + spec.nest_clear_m:g} m) in a {spec.side_m} m arena"
        )
    return rects


_BULK_FROM = 1000  # counts above this use the k-d tree placement
_DEFAULT_SPEC = LayoutSpec()


def generate_layout(env: str, env_seed: int, spec: LayoutSpec = _DEFAULT_SPEC) -> Layout:
    """Generate the layout of ``env`` from ``env_seed``.

    Args:
        env: one of ``ENVIRONMENTS`` (``"rn"``, ``"pl"``, ``"urban"``).
        env_seed: non-negative integer; the same ``(env, env_seed, spec)`` gives the same layout.
        spec: environment settings (default ``LayoutSpec()``; None means the default too).

    Returns:
        The :class:`Layout`.

    Raises:
        ConfigError: unknown env, bad seed, or constraints that cannot be met (too many objects
            for the free space, buildings that do not fit).
    """
    spec = _DEFAULT_SPEC if spec is None else spec
    _check_env(env, env_seed)
    rng = np.random.default_rng(np.random.SeedSequence([int(env_seed), _ENV_CODE[env]]))
    side, margin, r_obj = spec.side_m, spec.wall_margin_m, spec.object_radius_m
    centre = np.array([side / 2, side / 2])
    buildings = _urban_buildings(rng, spec) if env == "urban" else np.zeros((0, 4))
    where = f"the {env} layout (side {side} m)"

    def ok(p):
        inside = np.all((p >= margin) & (p <= side - margin), axis=1)
        clear = np.hypot(*(p - centre).T) > spec.nest_radius_m + r_obj
        if len(buildings):
            clear &= np.all(_rect_dist(p, buildings) >= margin, axis=1)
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
        lo, hi = margin + spec.cluster_radius_m, side - margin - spec.cluster_radius_m
        if hi <= lo:
            raise ConfigError(
                f"no room for clusters of radius {spec.cluster_radius_m} m in {where}"
            )
        centres = _place(spec.n_clusters, uniform(lo, hi), ok, 0.0, np.zeros((0, 2)))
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
        cluster_of = np.repeat(np.arange(spec.n_clusters), sizes)
    return Layout(
        env=env,
        env_seed=int(env_seed),
        side_m=side,
        nest_xy=(side / 2, side / 2),
        nest_radius_m=spec.nest_radius_m,
        object_radius_m=r_obj,
        buildings=buildings,
        objects=objects,
        cluster_of=cluster_of,
    )


def draw_layout(layout: Layout, ax=None, title: str | None = None):
    """Draw walls, buildings (grey), nest (disc) and objects (dots; PL coloured by cluster).

    Args:
        layout: the layout to draw.
        ax: matplotlib Axes to draw into; a new ``Figure`` (no pyplot state) if None.
        title: Axes title; none if None.

    Returns:
        The matplotlib Axes, equal aspect, axes in metres, with a legend.
    """
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle, Rectangle

    if ax is None:
        ax = Figure(figsize=(4.5, 4.5)).add_subplot()
    s = layout.side_m
    ax.add_patch(Rectangle((0, 0), s, s, fill=False, lw=2, ec="black", label="wall"))
    for i, (x0, y0, x1, y1) in enumerate(layout.buildings):
        label = "building" if i == 0 else None
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fc="0.6", ec="0.3", label=label))
    nest = Circle(layout.nest_xy, layout.nest_radius_m, fc="#b7dfb0", ec="#3d8b37", label="nest")
    ax.add_patch(nest)
    x, y = layout.objects.T
    if layout.env == "pl":
        colour = {"c": layout.cluster_of % 20, "cmap": "tab20", "vmin": 0, "vmax": 19}
    else:
        colour = {"c": "#c0392b"}
    ax.scatter(x, y, s=14, zorder=3, label="object", **colour)
    pad = 0.04 * s
    ax.set_xlim(-pad, s + pad)
    ax.set_ylim(-pad, s + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=4, fontsize=8, frameon=False)
    if title is not None:
        ax.set_title(title)
    return ax


def save_layout_png(layout: Layout, path, title: str | None = None) -> None:
    """Write one layout as a PNG at ``path`` (Agg canvas, no pyplot)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(4.5, 4.5), layout="constrained")
    FigureCanvasAgg(fig)
    draw_layout(layout, fig.add_subplot(), title)
    fig.savefig(path, dpi=150)


def save_layouts_png(layouts: list[Layout], path) -> None:
    """Write layouts side by side as one PNG (paper Fig. 1 style), panels titled by environment."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if not layouts:
        raise ConfigError("save_layouts_png needs at least one layout")
    fig = Figure(figsize=(4.2 * len(layouts), 4.5), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(layouts), squeeze=False)[0]
    for ax, layout in zip(axes, layouts, strict=True):
        draw_layout(layout, ax, _TITLES[layout.env])
    fig.savefig(path, dpi=150)
