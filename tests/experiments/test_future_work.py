"""The paper's future work: several nests, cars on the city's streets, and the traffic and
fitness experiments (collective fitness itself: test_collective_fitness.py)."""

import dataclasses

import numpy as np
import pandas as pd
import pytest
from scipy.spatial import cKDTree

from opiga_ti import SimConfig
from opiga_ti.core.cli import run_cli
from opiga_ti.core.errors import ConfigError
from opiga_ti.figures.build import build_all
from opiga_ti.sim.simulator import prepare, simulate
from opiga_ti.tools.sweep import main as sweep_main
from opiga_ti.world.arenas import generate
from opiga_ti.world.lanes import boundary_distance, car_spacing, lane_point, urban_lanes
from opiga_ti.world.layouts import Layout, LayoutSpec, nearest_nest, rect_distance

from .. import kernel_harness
from ..helpers import assert_objects_conserved

FOUR_NESTS = LayoutSpec(side_m=4.0, n_objects=60, nests_per_side=2)
WIDE_CITY = dataclasses.replace(FOUR_NESTS, blocks_per_side=4, street_width_m=0.6)
TABLES = ("trials", "robots", "objects", "trace", "cars")


def _same(a, b) -> None:
    for name in TABLES:
        x, y = getattr(a, name), getattr(b, name)
        if x is None:
            assert y is None
            continue
        pd.testing.assert_frame_equal(x.reset_index(drop=True), y[x.columns].reset_index(drop=True))


def _drops(result):
    """Delivered objects with the delivering robot's centre at the drop."""
    o = result.objects
    d = o[o["dropped_step"] >= 0]
    trace = result.trace.set_index(["trial", "step", "robot"])
    at = list(zip(d["trial"], d["dropped_step"] + 1, d["picked_by"], strict=True))
    return d, trace.loc[at, ["x", "y"]].to_numpy()


def test_nests_lie_on_a_grid_and_leave_out_buildings():
    assert generate("rn", 11, FOUR_NESTS).nests.tolist() == [[1, 1], [1, 3], [3, 1], [3, 3]]
    assert generate("rn", 11).nests.tolist() == [[1.0, 1.0]]  # one nest: the centre
    city = generate("urban", 11, dataclasses.replace(FOUR_NESTS, nests_per_side=3))
    assert 0 < len(city.nests) < 9  # tile centres on buildings are left out
    assert rect_distance(city.nests, city.buildings).min() >= city.nest_radius_m
    assert nearest_nest(city.objects, city.nests)[0].min() > city.nest_radius_m


@pytest.mark.slow
@pytest.mark.parametrize(
    ("world", "env"),
    [
        ("grid", "rn"),
        ("grid", "urban"),
        ("spatial", "rn"),
        pytest.param("spatial", "urban", marks=pytest.mark.long),
    ],
)
def test_every_delivery_is_into_a_nest_and_the_nearest_one(world, env):
    kw = {"schedule": "per_step", "spatial": "on"} if world == "spatial" else {}
    config = SimConfig(
        env=env, algorithm="crw", n_robots=12, n_trials=2, duration_s=30.0, trace_every=1,
        layout=WIDE_CITY if env == "urban" else FOUR_NESTS, **kw,
    )  # fmt: skip
    result = simulate(config)
    layout = result.layouts[0]
    drops, at = _drops(result)
    dist, nest = nearest_nest(at, layout.nests)
    assert len(drops) > 20 and len(set(nest)) == len(layout.nests)
    assert (dist < layout.nest_radius_m + 1e-5).all()  # into a nest ...
    assert (nest == drops["dropped_nest"]).all()  # ... the one the table names
    if env == "rn":  # unobstructed: the nest nearest the pickup, away from Voronoi edges
        d2, k2 = cKDTree(layout.nests).query(drops[["x", "y"]].to_numpy(), k=2)
        clear = d2[:, 1] - d2[:, 0] > 0.5
        assert clear.sum() > 10 and (k2[clear, 0] == drops["dropped_nest"][clear]).all()
    assert_objects_conserved(result.trials)


def test_robots_start_round_every_nest():
    config = SimConfig(env="rn", n_robots=8, n_trials=1, duration_s=1.0, layout=FOUR_NESTS)
    batch, _ = prepare(config)
    pos = batch.get("pos")[0]
    assert (nearest_nest(pos, batch.layouts[0].nests)[1] == np.arange(8) % 4).all()


def test_lanes_keep_off_buildings_and_each_other():
    spec = LayoutSpec(cars=1)
    city = generate("urban", 11, spec)
    lanes = city.lanes
    assert np.array_equal(lanes, urban_lanes(spec, city.nests)) and len(lanes) == 8
    assert (boundary_distance(city.nests, lanes) >= spec.nest_radius_m + spec.car_radius_m).all()
    s = (
        np.linspace(0.0, 1.0, 400)[:, None]
        * 2
        * ((lanes[:, 2] - lanes[:, 0]) + (lanes[:, 3] - lanes[:, 1]))
    )
    points = lane_point(np.broadcast_to(lanes, s.shape + (4,)), s).reshape(-1, 2)
    assert rect_distance(points, city.buildings).min() >= spec.street_width_m / 4 - 1e-9
    lane_of = np.broadcast_to(np.arange(len(lanes)), s.shape).ravel()
    pairs = cKDTree(points).query_pairs(spec.street_width_m / 2 - 1e-6, output_type="ndarray")
    assert (lane_of[pairs[:, 0]] == lane_of[pairs[:, 1]]).all()  # other lanes are half a street off


@pytest.mark.slow
@pytest.mark.parametrize("world", ["grid", pytest.param("spatial", marks=pytest.mark.long)])
def test_cars_keep_to_their_lanes_and_off_robots_in_both_schedules(world):
    kw = {"spatial": "on"} if world == "spatial" else {}
    config = SimConfig(
        env="urban", algorithm="crw", n_robots=15, n_trials=2, duration_s=20.0, trace_every=1,
        layout=LayoutSpec(cars=12), **kw,
    )  # fmt: skip
    fused = simulate(config.replace(schedule="fused"))
    per_step = simulate(config.replace(schedule="per_step"))
    _same(fused, per_step)
    layout, cars, trace = fused.layouts[0], fused.cars, fused.trace
    r_car, r_robot = config.layout.car_radius_m, config.robot.radius_m
    assert rect_distance(cars[["x", "y"]].to_numpy(), layout.buildings).min() >= r_car
    gaps = []
    for _, frame in cars.groupby(["trial", "step"]):
        xy = frame[["x", "y"]].to_numpy()
        gaps.append(np.sort(cKDTree(xy).query(xy, k=2)[0][:, 1])[0])
    assert min(gaps) >= 2 * r_car  # cars never overlap each other
    both = trace.merge(cars, on=["trial", "step"], suffixes=("_robot", "_car"))
    apart = np.hypot(both["x_robot"] - both["x_car"], both["y_robot"] - both["y_car"])
    assert apart.min() >= r_robot + r_car - 1e-5  # ... nor a robot
    moved = cars.groupby(["trial", "car"])["x"].nunique() > 1
    assert moved.mean() > 0.5 and (fused.trials["car_stop_s"] >= 0).all()


@pytest.mark.parametrize("world", ["grid", "spatial"])
def test_the_front_ray_sees_a_car_ahead(world):
    config = SimConfig(
        env="urban", n_robots=1, n_trials=1, duration_s=1.0, layout=LayoutSpec(cars=1),
        spatial="on" if world == "spatial" else "off",
    )  # fmt: skip
    batch, _ = prepare(config)
    w = batch.world
    p = np.array([2 / 3, 1.0], dtype=np.float32)  # on a street centre line, heading along it
    w.pos[0, 0] = p.tolist()
    w.dirv[0, 0] = [0.0, 1.0]
    r = config.robot.radius_m + config.layout.car_radius_m
    readings = {}
    for ahead in (0.05, 1.0):  # m from the robot's body to the car's
        car = [float(p[0]), float(p[1] + r + ahead)]
        w.car_pos[0, 0] = car
        kernel_harness.file_cars(w)  # into its car cell
        kernel_harness.sense_robot0(w)
        readings[ahead] = [w.reading[0, 0, k] for k in range(3)] + [w.gap[0, 0]]
    assert readings[0.05][1] == pytest.approx(0.05, abs=1e-4)  # front ray: the car
    assert readings[1.0][1] > 0.09  # the car gone: the street ahead is clear
    assert readings[0.05][3] == pytest.approx(0.05, abs=1e-4)  # body gap to the car


def test_cars_need_a_city_and_fit_their_lanes():
    with pytest.raises(ConfigError, match="needs a city"):
        simulate(SimConfig(env="rn", n_trials=1, duration_s=1.0, layout=LayoutSpec(cars=2)))
    with pytest.raises(ConfigError, match="street_width_m / 4"):
        LayoutSpec(cars=1, car_radius_m=0.08)
    LayoutSpec(car_radius_m=0.08, street_width_m=0.2)  # no cars: any positive radius
    per_lane = 2 * 2 * (2 / 3 - 0.3 + 0.15)
    too_many = 8 * int(per_lane / car_spacing(0.06) + 1)
    with pytest.raises(ConfigError, match="do not fit"):
        simulate(
            SimConfig(env="urban", n_trials=1, duration_s=1.0, layout=LayoutSpec(cars=too_many))
        )


def test_a_car_free_urban_layout_file_runs_with_cars():
    city = Layout.from_json(generate("urban", 11, LayoutSpec(cars=0)).to_json())
    assert np.array_equal(city.lanes, urban_lanes(LayoutSpec(), city.nests))
    config = SimConfig(
        env="urban", n_trials=1, duration_s=1.0, trace_every=10, layout=LayoutSpec(cars=3)
    )
    result = simulate(config, layouts=[city])
    assert len(result.trials) == 1 and sorted(set(result.cars["car"])) == [0, 1, 2]


@pytest.mark.slow
def test_traffic_and_fitness_experiments_run_in_the_quick_preset(tmp_path):
    cfg = tmp_path / "s.toml"
    cfg.write_text('[sweep]\nalgorithms = ["crw"]\nenvs = ["rn"]\ntraffic_cars = [0, 10]\n'
                   "fitness_populations = [5]\n")  # fmt: skip
    out = tmp_path / "run"
    args = ["--preset", "quick", "--config", str(cfg), "--out", str(out), "--no-progress",
            "--no-figures", "--experiment", "traffic", "--experiment", "fitness"]  # fmt: skip
    assert run_cli(sweep_main, args) == 0
    traffic = pd.read_parquet(out / "traffic" / "trials.parquet")
    assert traffic.groupby(["algorithm", "layout_cars"]).size().to_dict() == {
        ("crw", 0): 3,
        ("crw", 10): 3,
    }
    assert traffic["car_stop_s"].notna().sum() == 3
    seeds = traffic.groupby(["algorithm", "layout_cars"])["seed"].apply(tuple)
    assert seeds["crw", 0] == seeds["crw", 10]  # common random numbers
    fitness = pd.read_parquet(out / "fitness" / "trials.parquet")
    assert set(fitness["opiga_fitness"]) == {"individual", "collective"}
    assert len(fitness) == 2 * 1 * 1 * 3
    result = build_all(out)
    written = {p.rsplit("/", 1)[-1] for p in result["written"]}
    assert {"fig_traffic.png", "fig_fitness.png"} <= written
    report = (out / "report.md").read_text()
    assert "## Traffic: cars" in report and "## Fitness: individual against collective" in report


@pytest.mark.slow
def test_a_layout_file_lists_its_own_nests(tmp_path):
    """Nests given as a list (a layout file's `nests`) are homed to and delivered into."""
    base = generate("rn", 11, LayoutSpec(side_m=4.0, n_objects=40))
    nests = np.array([[0.8, 0.8], [3.2, 3.2]])
    keep = nearest_nest(base.objects, nests)[0] > base.nest_radius_m + base.object_radius_m
    data = base.to_dict()
    data.update(nest_xy=[0.8, 0.8], nests=nests.tolist(), objects=base.objects[keep].tolist(),
                cluster_of=base.cluster_of[keep].tolist())  # fmt: skip
    path = tmp_path / "two_nests.json"
    path.write_text(Layout.from_dict(data).to_json())
    layout = Layout.load(path)
    assert layout.nests.tolist() == [[0.8, 0.8], [3.2, 3.2]]
    config = SimConfig(env="rn", algorithm="crw", n_robots=8, n_trials=1, duration_s=30.0,
                       layout=LayoutSpec(side_m=4.0))  # fmt: skip
    result = simulate(config, layouts=[layout])
    dropped = result.objects["dropped_nest"]
    assert set(dropped[dropped >= 0]) == {0, 1}


def _filed(pos: np.ndarray, inv: float, bins: int):
    """The cars at pos (C, 2) filed by car cell as `kernels/traffic._func_file_cars` files
    them: (cell start per cell, slot order of the cars), stable by car index."""
    cell = np.clip((pos * inv).astype(np.int32), 0, bins - 1) @ np.array([bins, 1])
    order = np.argsort(cell, kind="stable")
    start = np.searchsorted(cell[order], np.arange(bins * bins + 1))
    return start, order


@pytest.mark.slow
def test_the_cars_list_the_robots_read_is_the_cars_filing_at_every_step():
    """Cars are filed again only where one changed car cell (kernels/traffic.py
    `_func_refile_cars`); at every stop the list equals a filing from scratch, and cars
    did cross cells on the way."""
    from opiga_ti.kernels import codes

    config = SimConfig(env="urban", algorithm="crw", n_robots=10, n_trials=2, duration_s=20.0,
                       layout=LayoutSpec(cars=12), schedule="fused")  # fmt: skip
    batch, controller = prepare(config)
    world, T, C = batch.world, config.n_trials, config.layout.cars
    bins = int(world.read("ip")[codes.IP_CAR_BINS])
    inv = float(world.read("fp")[codes.FP_CAR_BIN_INV])
    crossings, cells_before = 0, None
    for s0 in range(0, config.n_steps - 25, 25):
        world.run_fused(s0, s0 + 25, T, config.n_robots, controller.kernel)
        pos = world.read("car_pos", (T, C))
        snap, ids = world.read("car_snap", (T, C)), world.read("car_snap_id", (T, C))
        cells = world.read("car_cell", (T, C))
        starts = world.read("car_start", (T,))
        for t in range(T):
            start, order = _filed(pos[t], inv, bins)
            np.testing.assert_array_equal(starts[t, : len(start)], start)
            np.testing.assert_array_equal(ids[t], order)
            np.testing.assert_array_equal(snap[t], pos[t][order])
        if cells_before is not None:
            crossings += int((cells != cells_before).sum())
        cells_before = cells
    assert crossings > 0
