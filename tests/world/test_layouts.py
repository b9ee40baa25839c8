"""Tests of the RN / PL / Urban layout generators, their JSON round trip and PNG export."""

import json

import numpy as np
import pytest

from opiga_ti.core.errors import ConfigError
from opiga_ti.figures.arena import draw_layout, save_layout_png, save_layouts_png
from opiga_ti.world.environments import PAPER as ENVIRONMENTS
from opiga_ti.world.environments import generate_layout
from opiga_ti.world.layouts import Layout, LayoutSpec

SIDES = (2.0, 1.4)  # the paper's arena and the scaled-down one
SEEDS = (0, 11, 15, 123)


def _rect_gap(p, rects):
    """Distance from each point (N, 2) to each rectangle (B, 4): (N, B)."""
    dx = np.maximum(np.maximum(rects[:, 0] - p[:, None, 0], p[:, None, 0] - rects[:, 2]), 0)
    dy = np.maximum(np.maximum(rects[:, 1] - p[:, None, 1], p[:, None, 1] - rects[:, 3]), 0)
    return np.hypot(dx, dy)


def _pairwise(p):
    d = np.hypot(*(p[:, None, :] - p[None, :, :]).transpose(2, 0, 1))
    return d[np.triu_indices(len(p), k=1)]


@pytest.mark.parametrize("env", ENVIRONMENTS)
def test_same_seed_same_layout_other_seed_differs(env):
    a, b = generate_layout(env, 11), generate_layout(env, 11)
    assert a.same_as(b)
    c = generate_layout(env, 12)
    assert not a.same_as(c)
    assert not np.array_equal(a.objects[:5], c.objects[:5])


def test_environments_use_different_streams():
    rn, urban = generate_layout("rn", 3), generate_layout("urban", 3)
    assert not np.array_equal(rn.objects, urban.objects)


@pytest.mark.parametrize("env", ENVIRONMENTS)
def test_json_round_trip_and_save_load(env, tmp_path):
    layout = generate_layout(env, 15)
    assert Layout.from_json(layout.to_json()).same_as(layout)
    assert Layout.from_dict(json.loads(json.dumps(layout.to_dict()))).same_as(layout)
    path = tmp_path / f"{env}.json"
    layout.save(path)
    back = Layout.load(path)
    assert back.same_as(layout)
    assert back.objects.dtype == np.float64 and back.cluster_of.dtype == np.int64
    assert back.buildings.shape == (len(layout.buildings), 4)


@pytest.mark.parametrize("side", SIDES)
@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("env", ENVIRONMENTS)
def test_objects_respect_walls_nest_buildings_and_each_other(env, seed, side):
    spec = LayoutSpec(side_m=side)
    lay = generate_layout(env, seed, spec)
    obj = lay.objects
    assert obj.ndim == 2 and obj.shape[1] == 2 and lay.cluster_of.shape == (len(obj),)
    if env == "pl":
        assert len(obj) >= spec.n_clusters
    else:
        assert len(obj) == spec.n_objects
    assert np.all(obj >= spec.wall_margin_m) and np.all(obj <= side - spec.wall_margin_m)
    nest_d = np.hypot(*(obj - np.array(lay.nest_xy)).T)
    assert np.all(nest_d > spec.nest_radius_m + spec.object_radius_m)
    assert lay.nest_xy == (side / 2, side / 2)
    assert np.all(_pairwise(obj) >= 2 * spec.object_radius_m)
    if len(lay.buildings):
        assert np.all(_rect_gap(obj, lay.buildings) >= spec.wall_margin_m)


@pytest.mark.parametrize("side", SIDES)
@pytest.mark.parametrize("seed", SEEDS)
def test_pl_clusters(seed, side):
    spec = LayoutSpec(side_m=side)
    lay = generate_layout("pl", seed, spec)
    sizes = np.bincount(lay.cluster_of, minlength=spec.n_clusters)
    assert len(sizes) == spec.n_clusters
    assert np.all((sizes >= 1) & (sizes <= spec.cluster_max))
    assert np.all(np.diff(lay.cluster_of) >= 0)  # objects are grouped by cluster
    for c in range(spec.n_clusters):
        members = lay.objects[lay.cluster_of == c]
        assert np.all(_pairwise(members) <= 2 * spec.cluster_radius_m + 1e-12)


def test_pl_cluster_sizes_follow_the_power_law():
    # P(k) ~ k^-2 on 1..5: P(1) = 1 / sum(k^-2) = 0.683; 2000 clusters give a standard error of
    # 0.010, so 0.04 is a 4-sigma tolerance. A 20 m arena leaves room for all of them.
    spec = LayoutSpec(side_m=20.0, n_clusters=2000)
    sizes = np.bincount(generate_layout("pl", 7, spec).cluster_of)
    k = np.arange(1, 6)
    p = k**-2.0 / np.sum(k**-2.0)
    freq = np.bincount(sizes, minlength=6)[1:] / len(sizes)
    assert np.all(np.abs(freq - p) < 0.04)


def test_rn_objects_spread_over_the_arena():
    # 400 uniform points in [0.1, 1.9]^2: the mean coordinate has a standard error of ~0.026 m.
    lay = generate_layout("rn", 5, LayoutSpec(n_objects=400))
    assert np.all(np.abs(lay.objects.mean(axis=0) - 1.0) < 0.1)
    assert np.all(lay.objects.min(axis=0) < 0.2) and np.all(lay.objects.max(axis=0) > 1.8)


@pytest.mark.parametrize("env", ["rn", "pl"])
def test_rn_pl_have_no_buildings(env):
    lay = generate_layout(env, 11)
    assert lay.buildings.shape == (0, 4)
    if env == "rn":
        assert np.all(lay.cluster_of == -1)


@pytest.mark.parametrize("side", SIDES)
@pytest.mark.parametrize("seed", SEEDS)
def test_urban_buildings(seed, side):
    spec = LayoutSpec(side_m=side)
    lay = generate_layout("urban", seed, spec)
    b = lay.buildings
    assert 0 < len(b) <= spec.blocks_per_side**2
    assert np.all(lay.cluster_of == -1)
    assert np.all(b[:, 0] < b[:, 2]) and np.all(b[:, 1] < b[:, 3])
    assert np.all(b >= 0) and np.all(b <= side)
    centre = np.array([lay.nest_xy])
    assert np.all(_rect_gap(centre, b) > spec.nest_radius_m + spec.nest_clear_m)
    for i in range(len(b)):
        for j in range(i + 1, len(b)):
            apart = (
                b[i, 2] <= b[j, 0] or b[j, 2] <= b[i, 0] or b[i, 3] <= b[j, 1] or b[j, 3] <= b[i, 1]
            )
            assert apart, (i, j)
    widths = b[:, 2] - b[:, 0]
    assert np.ptp(widths) > 0  # sizes vary


def test_urban_default_arena_keeps_only_the_blocks_away_from_the_nest():
    # 3 x 3 blocks of ~0.37 m: only the central block touches the 0.4 m nest clearance.
    assert len(generate_layout("urban", 11).buildings) == 8


def test_zero_objects_is_allowed():
    lay = generate_layout("rn", 0, LayoutSpec(n_objects=0))
    assert lay.objects.shape == (0, 2) and lay.cluster_of.shape == (0,)
    assert Layout.from_json(lay.to_json()).same_as(lay)


def test_layout_arrays_are_read_only():
    lay = generate_layout("rn", 0)
    with pytest.raises(ValueError):
        lay.objects[0, 0] = 1.0


@pytest.mark.parametrize(
    "make, words",
    [
        (lambda: generate_layout("rn", 0, LayoutSpec(side_m=0.6, n_objects=10000)), "10000"),
        (lambda: generate_layout("urban", 0, LayoutSpec(side_m=1.4, n_objects=500)), "space"),
        (lambda: generate_layout("rn", 0, LayoutSpec(side_m=0.55, n_objects=20)), "space"),
        (lambda: generate_layout("forest", 0), "forest"),
        (lambda: generate_layout("rn", -1), "env_seed"),
        (lambda: generate_layout("urban", 0, LayoutSpec(street_width_m=0.7)), "do not fit"),
        (lambda: generate_layout("pl", 0, LayoutSpec(cluster_radius_m=0.001)), "cluster"),
        (lambda: LayoutSpec(side_m=0), "side_m"),
        (lambda: LayoutSpec(side_m=float("nan")), "side_m"),
        (lambda: LayoutSpec(n_objects=-1), "n_objects"),
        (lambda: LayoutSpec(n_objects=2.5), "n_objects"),
        (lambda: LayoutSpec(cluster_max=0), "cluster_max"),
        (lambda: LayoutSpec(building_fill=1.5), "building_fill"),
        (lambda: LayoutSpec(nest_radius_m=1.0), "nest_radius_m"),
        (lambda: LayoutSpec(object_radius_m=0.2), "wall_margin_m"),
        (lambda: Layout.from_json("{not json"), "JSON"),
        (lambda: Layout.from_dict({"env": "rn"}), "keys"),
    ],
)
def test_impossible_requests_raise_config_error(make, words):
    with pytest.raises(ConfigError, match=words) as info:
        make()
    assert "\n" not in str(info.value)


def test_load_missing_file_is_config_error(tmp_path):
    with pytest.raises(ConfigError, match="cannot read"):
        Layout.load(tmp_path / "absent.json")


def _check_png(path):
    from matplotlib.image import imread

    img = imread(path)
    assert img.ndim == 3 and img.shape[2] in (3, 4)
    assert img.shape[0] > 300 and img.shape[1] > 300
    assert float(img[..., :3].std()) > 0.05
    return img


@pytest.mark.parametrize("env", ENVIRONMENTS)
def test_single_png_is_drawn(env, tmp_path):
    path = tmp_path / f"{env}.png"
    save_layout_png(generate_layout(env, 11), path, title=env)
    _check_png(path)


def test_side_by_side_png(tmp_path):
    path = tmp_path / "fig1.png"
    save_layouts_png([generate_layout(env, 11) for env in ENVIRONMENTS], path)
    img = _check_png(path)
    assert img.shape[1] > 2 * img.shape[0]


def test_draw_layout_labels_and_legend():
    ax = draw_layout(generate_layout("urban", 11), title="Urban")
    assert ax.get_xlabel() == "x (m)" and ax.get_ylabel() == "y (m)"
    assert ax.get_title() == "Urban"
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert {"building", "nest", "object"} <= set(labels)
    assert ax.get_aspect() == 1.0
