"""Spatial worlds: cell-list neighbours equal brute force, binned buildings equal the grid,
a crowded cell still equals brute force, the GPU schedule equals the CPU's, renumbered
objects and byte-coded homing are invisible, and the scaling experiment's smallest grid
runs."""

import dataclasses
import shutil

import numpy as np
import pandas as pd
import pytest

from opiga_ti import SimConfig, simulate
from opiga_ti.core.cli import run_cli
from opiga_ti.sim.scene import layout_grids
from opiga_ti.sim.simulator import prepare
from opiga_ti.tools.sweep import main as sweep_main
from opiga_ti.world.environments import generate_layout
from opiga_ti.world.grids import HOME_DIRECT, HOME_STEPS, cell_centres, home_direction_codes
from opiga_ti.world.layouts import LayoutSpec

from ..helpers import (
    assert_inside_and_out_of_buildings,
    assert_objects_conserved,
    body_clearance,
    ray_to_rectangles,
)

RADIUS = 0.0704
# A 9 m Urban arena: large enough for the spatial world, small enough to run in seconds.
SMALL_CITY = LayoutSpec(side_m=9.0, n_objects=400, street_width_m=1.35, nest_clear_m=0.7)


def _sense(config, pos, angle):
    batch, ctrl = prepare(config)
    batch.set("pos", pos)
    batch.set("pos_prev", pos)
    batch.set("dirv", np.stack([np.cos(angle), np.sin(angle)], axis=-1))
    w = batch.world
    w.sense(0, batch.n_trials, batch.n_robots, ctrl.kernel)
    names = ("reading", "contact", "encounters", "enc_fit_g", "mate")  # the last two: OPI-GA's
    return {k: batch.get(k) for k in names if hasattr(w, k)}


def _sense_brute_and_cells(pos, angle, side):
    """One sensing phase of OPI-GA robots at pos (T, N, 2), headings angle (T, N), in an
    empty RN arena of this side: all pairs, then the cell list."""
    base = SimConfig(
        env="rn",
        algorithm="opiga",
        n_robots=pos.shape[1],
        n_trials=pos.shape[0],
        duration_s=1.0,
        layout=LayoutSpec(side_m=side, n_objects=0),
    )
    brute = _sense(base.replace(spatial="off"), pos, angle)
    cells = _sense(base.replace(spatial="on"), pos, angle)
    return brute, cells


def _assert_same_contacts_and_encounters(cells, brute):
    for key in ("contact", "encounters", "enc_fit_g", "mate"):
        np.testing.assert_array_equal(cells[key], brute[key], err_msg=key)


@pytest.mark.slow
@pytest.mark.parametrize("n", [1200, 300, 40])  # largest first: the others borrow its worlds
def test_cell_list_encounters_equal_brute_force(n):
    side = 10.0
    rng = np.random.default_rng(n)
    pos = rng.uniform(0.4, side - 0.4, (2, n, 2))
    cell = 0.5  # the robot cell side for this arena (opiga_ti.world.spatial.robot_cells)
    pos[:, : n // 4] = np.round(pos[:, : n // 4] / cell) * cell  # exactly on cell borders
    pos[:, n // 4 : n // 2, 0] = np.round(pos[:, n // 4 : n // 2, 0] / cell) * cell
    angle = rng.uniform(0, 2 * np.pi, (2, n))
    brute, cells = _sense_brute_and_cells(pos, angle, side)
    assert brute["encounters"].sum() >= n // 20  # dense enough to matter
    _assert_same_contacts_and_encounters(cells, brute)
    # Robot rays are exact in both; walls are far, so the readings agree to float rounding.
    np.testing.assert_allclose(cells["reading"], brute["reading"], atol=1e-6)


@pytest.mark.slow
def test_cell_list_has_no_capacity_to_overflow():
    """A counting sort files any number of robots per cell: 200 robots crowded into
    one 0.5 m cell's neighbourhood still give the brute-force encounters."""
    n = 200
    rng = np.random.default_rng(7)
    pos = rng.uniform(4.6, 5.4, (1, n, 2))
    angle = rng.uniform(0, 2 * np.pi, (1, n))
    brute, cells = _sense_brute_and_cells(pos, angle, 10.0)
    assert brute["encounters"].min() >= 10
    _assert_same_contacts_and_encounters(cells, brute)


@pytest.mark.slow
@pytest.mark.parametrize("spatial", ["off", "on"])
def test_an_led_range_beyond_the_sensor_reach_still_gives_encounters(spatial):
    """Robots 0.4 m apart, centre to centre: out of each other's rays (0.1 m from the
    body), in each other's LED range when it is 0.3 m from the body. All pairs and the
    cell list (whose cells must then cover the LED range) both count the encounter."""
    n = 300
    pos = np.zeros((1, n, 2), dtype=np.float32)
    pos[0, :, 0] = 1.0 + 0.4 * (np.arange(n) % 20)  # rows of 20, 0.4 m apart
    pos[0, :, 1] = 1.0 + 0.6 * (np.arange(n) // 20)
    angle = np.zeros((1, n))
    config = SimConfig(
        env="rn",
        algorithm="opiga",
        n_robots=n,
        n_trials=1,
        duration_s=1.0,
        spatial=spatial,
        layout=LayoutSpec(side_m=10.0, n_objects=0),
    )
    near = _sense(config, pos, angle)
    wide = _sense(
        config.replace(robot=dataclasses.replace(config.robot, led_extra_m=0.3)), pos, angle
    )
    assert near["encounters"].sum() == 0
    assert (wide["encounters"] >= 1).all()
    np.testing.assert_array_equal(wide["reading"], near["reading"])


@pytest.mark.slow
@pytest.mark.parametrize("env_seed", [11, pytest.param(15, marks=pytest.mark.long)])
def test_binned_buildings_give_the_grid_ray_distances(env_seed):
    layout = generate_layout("urban", env_seed)
    n = 300
    rng = np.random.default_rng(env_seed)
    pos = np.zeros((n, 2))
    k = 0
    while k < n:
        p = rng.uniform(0.08, 1.92, 2)
        if body_clearance(layout, {"x": p[:1], "y": p[1:]})[0] > RADIUS + 0.002:
            pos[k] = p
            k += 1
    angle = rng.uniform(0, 2 * np.pi, n)
    # One robot per trial, so robots do not see each other.
    config = SimConfig(
        env="urban", env_seed=env_seed, algorithm="crw", n_robots=1, n_trials=n, duration_s=1.0
    )
    grid = _sense(config.replace(spatial="off"), pos[:, None], angle[:, None])["reading"][:, 0]
    rects = _sense(config.replace(spatial="on"), pos[:, None], angle[:, None])["reading"][:, 0]
    compared = 0
    for i in range(n):
        for k, off in enumerate((np.pi / 4, 0.0, -np.pi / 4)):
            d = np.array([np.cos(angle[i] + off), np.sin(angle[i] + off)])
            o = pos[i] + RADIUS * d
            exact = ray_to_rectangles(o, d, layout, 0.1)
            path = [o + s * d for s in np.linspace(0, exact, 20)[:-1]]
            grazing = min(body_clearance(layout, {"x": [q[0]], "y": [q[1]]})[0] for q in path)
            if grazing < 0.015:
                continue
            assert abs(rects[i, k] - exact) < 2e-3, (i, k)
            assert abs(rects[i, k] - grid[i, k]) < 0.015, (i, k)  # within the 1 cm grid
            compared += 1
    assert compared > 500


@pytest.mark.slow
def test_spatial_runs_keep_the_invariants():
    config = SimConfig(
        env="urban",
        algorithm="opiga",
        n_robots=300,
        n_trials=1,
        duration_s=60.0,
        trace_every=20,
        layout=SMALL_CITY,
    )
    result = simulate(config)
    assert result.timing["schedule"] == "per_step"
    assert result.trials["collected"].sum() > 0  # homing through the byte-coded grid works
    assert_inside_and_out_of_buildings(result)
    assert_objects_conserved(result.trials)


@pytest.mark.slow
def test_the_scaling_experiments_smallest_grid_runs(tmp_path):
    cfg = tmp_path / "s.toml"
    cfg.write_text(
        "[sweep]\nscaling_populations = [15, 150]\nscaling_trials = 1\nscaling_duration_s = 5.0\n"
        'scaling_algorithms = ["crw"]\n'  # the grid's mechanics; OPI-GA's spatial runs: above
    )
    out = tmp_path / "run"
    code = run_cli(
        sweep_main,
        ["--experiment", "scaling", "--config", str(cfg), "--out", str(out), "--no-progress"],
    )
    assert code == 0
    trials = pd.read_parquet(out / "scaling" / "trials.parquet")
    assert sorted(trials["population"].unique()) == [15, 150]
    side = trials.groupby("population")["arena_side_m"].first()
    assert side[150] == pytest.approx(2.0 * np.sqrt(10))
    objects = trials.groupby("population")["objects"].first()
    assert objects[150] == 200
    # Each population with one nest and with a nest per 4 m^2 (3 x 3 in a 6.3 m arena).
    nests = trials.groupby("population")["layout_nests_per_side"].unique()
    assert sorted(nests[15]) == [1] and sorted(nests[150]) == [1, 3]
    timing = pd.read_parquet(out / "scaling" / "timing.parquet")
    assert (timing["throughput_robot_steps_per_s"] > 0).all()
    assert "throughput_robot_steps_per_s" not in trials
    assert (out / "figures" / "fig_scaling.png").is_file()


@pytest.mark.skipif(shutil.which("nvidia-smi") is None, reason="no NVIDIA GPU on this machine")
def test_cuda_runs_the_per_step_schedule():  # pragma: no cover - needs a GPU
    import subprocess
    import sys

    script = (
        "from opiga_ti import SimConfig, simulate\n"
        "r = simulate(SimConfig(env='urban', algorithm='opiga', n_robots=300, n_trials=2, "
        "duration_s=20.0), arch='cuda')\n"
        "assert r.timing['schedule'] == 'per_step'\n"
        "print(r.trials.collected.sum())\n"
    )
    subprocess.run([sys.executable, "-c", script], check=True, timeout=600)


@pytest.mark.long
@pytest.mark.slow
@pytest.mark.parametrize("algorithm", ["opiga", "las"])
def test_reordering_robots_in_memory_changes_no_result(algorithm):
    config = SimConfig(
        env="urban",
        algorithm=algorithm,
        n_robots=400,
        n_trials=2,
        duration_s=15.0,
        layout=LayoutSpec(side_m=10.0, n_objects=500, street_width_m=1.5, nest_clear_m=0.75),
    )
    sorted_ = simulate(config.replace(reorder_every=64))
    plain = simulate(config.replace(reorder_every=0))
    for col in ("collected", "collisions", "encounters", "pickups", "x", "y"):
        np.testing.assert_array_equal(sorted_.robots[col], plain.robots[col], err_msg=col)
    if algorithm == "opiga":
        pd.testing.assert_frame_equal(sorted_.generations, plain.generations)


@pytest.mark.slow
def test_numbering_objects_in_bin_order_is_invisible():
    """Spatial worlds renumber objects in bin order inside the kernels; the same layout
    with its objects listed in another order gives the same run, row for row."""
    config = SimConfig(
        env="rn",
        algorithm="crw",
        n_robots=200,
        n_trials=2,
        duration_s=20.0,
        spatial="on",
        start="spread",
        layout=LayoutSpec(side_m=8.0, n_objects=300),
    )
    layout = generate_layout("rn", config.env_seed, config.layout)
    perm = np.random.default_rng(7).permutation(len(layout.objects))
    shuffled = dataclasses.replace(
        layout, objects=layout.objects[perm], cluster_of=layout.cluster_of[perm]
    )
    plain = simulate(config, layouts=[layout])
    other = simulate(config, layouts=[shuffled])
    assert plain.trials["pickups"].sum() > 50
    for col in ("collected", "pickups", "collisions", "x", "y"):
        np.testing.assert_array_equal(plain.robots[col], other.robots[col], err_msg=col)
    by_object = other.objects.copy()
    by_object["object"] = perm[by_object["object"].to_numpy()]
    by_object = by_object.sort_values(["trial", "object"]).reset_index(drop=True)
    pd.testing.assert_frame_equal(plain.objects, by_object)


def test_homing_codes_decode_to_the_homing_grid():
    """Spatial worlds keep the homing grid as a byte per cell: one of eight grid steps
    or "straight at the nest from the cell centre". Decoded, it is the grid."""
    spec = LayoutSpec(side_m=9.0, n_objects=10, street_width_m=1.35, nest_clear_m=0.7)
    layout = generate_layout("urban", 3, spec)
    cell = 0.05
    grid = layout_grids(layout, cell, RADIUS)[1]
    codes = home_direction_codes(grid)
    x, y, _ = cell_centres(layout.side_m, cell)
    direct = np.stack([layout.nest_xy[0] - x, layout.nest_xy[1] - y], axis=-1)
    direct /= np.linalg.norm(direct, axis=-1, keepdims=True)
    decoded = np.where((codes < HOME_DIRECT)[..., None], HOME_STEPS[np.minimum(codes, 7)], direct)
    np.testing.assert_allclose(decoded, grid, atol=1e-6)
    assert (codes == HOME_DIRECT).mean() > 0.2 and (codes < HOME_DIRECT).mean() > 0.05


@pytest.mark.slow
@pytest.mark.parametrize("algorithm", ["opiga", pytest.param("scaam", marks=pytest.mark.long)])
def test_the_gpu_schedule_gives_the_cpu_schedules_results(algorithm, monkeypatch):
    """The GPU's per-step schedule (atomic count, flattened (trial, robot) ranges, sense,
    act and resolve as separate tasks), compiled here on the CPU, against the CPU's
    (serial count, sense and act fused, resolve folded into the next step)."""
    from opiga_ti.kernels import world as world_module

    from opiga_ti.sim import batch as batch_module

    config = SimConfig(
        env="urban",
        algorithm=algorithm,
        n_robots=300,
        n_trials=2,
        duration_s=12.0,
        layout=SMALL_CITY,
    )
    cpu = simulate(config)
    monkeypatch.setattr(batch_module, "_WORLDS", {})
    monkeypatch.setattr(world_module, "current_arch", lambda: "cuda")
    gpu = simulate(config)
    assert not next(iter(batch_module._WORLDS.values())).robots_outer
    for col in ("collected", "pickups", "collisions", "encounters", "x", "y"):
        np.testing.assert_array_equal(gpu.robots[col], cpu.robots[col], err_msg=col)
    assert cpu.trials["pickups"].sum() > 0 and cpu.trials["encounters"].sum() > 0
