"""Foundation invariants of the batched world (issue: foundation)."""

import dataclasses
import json
import os
import subprocess
import sys

import numpy as np
import pytest
from opiga_ti.kernels import codes

from opiga_ti import simulate
from opiga_ti.sim.simulator import prepare
from opiga_ti.world.environments import generate_layout
from opiga_ti.world.layouts import Layout

from ..conftest import CONTROLLERS
from ..helpers import body_clearance, ray_to_disc, ray_to_rectangles, small

RADIUS = 0.0704


@pytest.fixture(scope="module")
def urban_trace():
    """CRW, Urban, 600 s, every step traced."""
    return simulate(small(algorithm="crw", duration_s=600.0, n_trials=2, trace_every=1))


@pytest.mark.slow
def test_no_robot_inside_a_building_or_outside_the_arena(urban_trace):
    trace = urban_trace.trace
    layout = urban_trace.layouts[0]
    assert len(layout.buildings) > 0
    assert trace["step"].max() == 18750
    clearance = body_clearance(layout, trace)
    assert clearance.min() >= RADIUS - 1e-5
    for axis in ("x", "y"):
        assert trace[axis].between(RADIUS, layout.side_m - RADIUS).all()


@pytest.mark.slow
def test_objects_taken_once_and_collections_are_drops_in_the_nest(urban_trace):
    trials = urban_trace.trials
    assert (trials["pickups"] == trials["objects_taken"]).all()
    assert (trials["collected"] == trials["pickups"] - trials["carrying_at_end"]).all()
    assert (trials["objects_taken"] <= trials["objects"]).all()
    assert trials["collected"].sum() > 0
    trace = urban_trace.trace.sort_values(["trial", "robot", "step"])
    layout = urban_trace.layouts[0]
    prev = trace.groupby(["trial", "robot"])["state"].shift()
    drops = trace[(prev == codes.HOMING) & (trace["state"] != codes.HOMING)]
    assert len(drops) == trials["collected"].sum()
    dist = np.hypot(drops["x"] - layout.nest_xy[0], drops["y"] - layout.nest_xy[1])
    assert (dist < layout.nest_radius_m + 1e-5).all()


@pytest.mark.slow
@pytest.mark.parametrize("env", ["rn", "urban"])
def test_a_robot_that_picks_up_an_object_reaches_the_nest(env):
    result = simulate(small(env=env, algorithm="crw", duration_s=300.0, trace_every=5))
    trace = result.trace.sort_values(["trial", "robot", "step"])
    prev = trace.groupby(["trial", "robot"])["state"].shift()
    starts = trace[(prev != codes.HOMING) & (trace["state"] == codes.HOMING)]
    assert len(starts) > 0
    for (trial, robot), group in starts.groupby(["trial", "robot"]):
        mine = trace[(trace["trial"] == trial) & (trace["robot"] == robot)]
        for step in group["step"]:
            if step > trace["step"].max() - 60 / 0.032:
                continue  # picked up too late to be judged
            after = mine[mine["step"] > step]
            assert (after["state"] != codes.HOMING).any(), (trial, robot, step)


def _probe_layout():
    return Layout(
        env="urban",
        env_seed=0,
        side_m=1.0,
        nest_xy=(0.5, 0.5),
        nest_radius_m=0.1,
        object_radius_m=0.02,
        buildings=np.array([[0.6, 0.2, 0.8, 0.4], [0.15, 0.6, 0.3, 0.9]]),
        objects=np.zeros((0, 2)),
        cluster_of=np.zeros(0, dtype=np.int64),
    )


@pytest.mark.slow
def test_ray_distances_match_a_numpy_hand_computation():
    layout = _probe_layout()
    config = small(env="urban", n_robots=12, n_trials=3, duration_s=1.0)
    batch, ctrl = prepare(config, layouts=[layout])
    rng = np.random.default_rng(5)
    pos = np.zeros((3, 12, 2))
    for t in range(3):  # random free, non-overlapping placements
        placed = []
        while len(placed) < 12:
            p = rng.uniform(0.08, 0.92, 2)
            free = all(np.hypot(*(p - q)) > 2 * RADIUS + 0.002 for q in placed)
            if free and body_clearance(layout, {"x": p[:1], "y": p[1:]})[0] > RADIUS + 0.002:
                placed.append(p)
        pos[t] = placed
    angle = rng.uniform(0, 2 * np.pi, (3, 12))
    dirv = np.stack([np.cos(angle), np.sin(angle)], axis=-1)
    batch.set("pos", pos)
    batch.set("pos_prev", pos)
    batch.set("dirv", dirv)
    batch.world.sense(0, 3, 12, ctrl.kernel)
    got = batch.get("reading")
    checked = 0
    for t in range(3):
        for i in range(12):
            for k, off in enumerate((np.pi / 4, 0.0, -np.pi / 4)):
                d = np.array([np.cos(angle[t, i] + off), np.sin(angle[t, i] + off)])
                o = pos[t, i] + RADIUS * d
                want_static = ray_to_rectangles(o, d, layout, 0.1)
                want_robot = min(
                    [ray_to_disc(o, d, pos[t, j], RADIUS, 0.1) for j in range(12) if j != i]
                )
                want = min(want_static, want_robot)
                value = float(got[t, i, k])
                assert value <= want + 1e-4, (t, i, k, value, want)
                if want_robot < want_static:
                    assert value == pytest.approx(want, abs=1e-4)
                # Sphere tracing on the 1 cm grid: exact to within the grid resolution
                # unless the ray grazes an obstacle (then it stops early, conservatively).
                grazing = any(
                    body_clearance(layout, {"x": [q[0]], "y": [q[1]]})[0] < 0.015
                    for q in (o + s * d for s in np.linspace(0, want, 20)[:-1])
                )
                if not grazing:
                    assert value >= want - 0.015, (t, i, k, value, want)
                    checked += 1
    assert checked > 50


def _same(a, b):
    for col in ("collected", "collisions", "encounters", "pickups", "x", "y"):
        np.testing.assert_array_equal(a[col].to_numpy(), b[col].to_numpy(), err_msg=col)


@pytest.mark.slow
@pytest.mark.parametrize(
    "algorithm",
    # Levy and the spiral plugin in full runs only: per-robot walkers as CRW is, whose
    # kernels the two schedules call alike.
    [
        pytest.param(a, marks=pytest.mark.long) if a in ("levy", "spiral") else a
        for a in CONTROLLERS
    ],
)
def test_fused_and_per_step_schedules_agree(algorithm, spiral):
    config = small(algorithm=algorithm, n_robots=6, n_trials=3, duration_s=40.0)
    fused = simulate(config.replace(schedule="fused"))
    per_step = simulate(config.replace(schedule="per_step"))
    _same(fused.robots, per_step.robots)


@pytest.mark.parametrize("algorithm", CONTROLLERS)
def test_a_trial_alone_equals_the_same_trial_in_a_batch_of_200(algorithm, spiral):
    from opiga_ti.core.rng import trial_seeds

    config = small(algorithm=algorithm, n_robots=5, duration_s=30.0)
    seeds = trial_seeds(7, (1,), 200)
    batch = simulate(config.replace(n_trials=200), seeds=seeds)
    for k in (0, 137):
        alone = simulate(config.replace(n_trials=1), seeds=seeds[k : k + 1])
        _same(alone.robots, batch.robots[batch.robots["trial"] == k].reset_index(drop=True))


@pytest.mark.parametrize(
    "algorithm, cars, spatial",
    [
        pytest.param("crw", 0, "off", marks=pytest.mark.long),  # OPI-GA's run covers it
        ("opiga", 0, "off"),
        pytest.param("crw", 3, "off", marks=pytest.mark.long),
        pytest.param("opiga", 0, "on", marks=pytest.mark.long),
    ],
)
def test_a_run_in_a_borrowed_larger_world_equals_one_in_its_own(
    algorithm, cars, spatial, monkeypatch
):
    from opiga_ti.sim import batch

    from ..result_hashes import TABLES, table_hash

    config = small(algorithm=algorithm, n_robots=5, n_trials=3, duration_s=30.0, spatial=spatial)
    config = config.replace(layout=dataclasses.replace(config.layout, cars=cars))
    own = simulate(config)
    monkeypatch.setattr(batch, "_WORLDS", {})
    more = dataclasses.replace(config.layout, n_objects=60, cars=40 if cars else 0)
    simulate(config.replace(n_robots=20, duration_s=0.1, regenerate_layout=True, layout=more))
    (world,) = batch._WORLDS.values()
    assert world.capacity[1:3] == (32, 64)  # robots, objects: 16 and 32 in a world of its own
    traffic = [cap for feature, cap in world.capacity[7] if feature.name == "traffic"]
    assert traffic == ([] if not cars else [traffic[0]]) and all(c.cars == 64 for c in traffic)
    borrowed = simulate(config)
    assert list(batch._WORLDS.values()) == [world]
    for name in TABLES:
        assert table_hash(getattr(own, name)) == table_hash(getattr(borrowed, name)), name


@pytest.mark.slow
def test_layouts_can_be_given_and_seeds_must_match():
    from opiga_ti import ConfigError

    layout = generate_layout("rn", 4)
    result = simulate(small(env="rn", n_trials=2, duration_s=2.0), layouts=[layout])
    assert result.layouts[0].same_as(layout)
    with pytest.raises(ConfigError):
        simulate(small(n_trials=2, duration_s=1.0), seeds=np.arange(3, dtype=np.uint32))


@pytest.mark.slow
def test_results_do_not_depend_on_the_thread_count(tmp_path):
    script = (
        "import sys, json\n"
        "from opiga_ti import SimConfig, simulate\n"
        "c = SimConfig(env='urban', algorithm='opiga', n_robots=8, n_trials=6, duration_s=30.0)\n"
        "r = simulate(c, threads=int(sys.argv[1]))\n"
        "print(json.dumps(r.robots[['collected','collisions','encounters','x','y']]"
        ".astype(float).values.tolist()))\n"
    )
    outs = []
    for threads in (1, 2):
        done = subprocess.run(
            [sys.executable, "-c", script, str(threads)],
            capture_output=True,
            text=True,
            timeout=300,
            check=True,
        )
        outs.append(json.loads(done.stdout.strip().splitlines()[-1]))
    assert outs[0] == outs[1]


@pytest.mark.long
@pytest.mark.slow
@pytest.mark.skipif(not hasattr(os, "sched_setaffinity"), reason="thread affinity is Linux only")
def test_pinned_threads_change_no_result():
    """OPIGA_PIN_THREADS=1 pins each thread Taichi starts to one core, in turn, and
    changes no result (per-step schedule, cell lists); any other value is refused."""
    script = (
        "import json, os\n"
        "from opiga_ti import SimConfig, simulate\n"
        "from opiga_ti.kernels import backend\n"
        "from opiga_ti.world.layouts import LayoutSpec\n"
        "c = SimConfig(env='rn', algorithm='crw', n_robots=300, n_trials=2, duration_s=5.0,\n"
        "              schedule='per_step', spatial='on', start='spread',\n"
        "              layout=LayoutSpec(side_m=10.0, n_objects=200))\n"
        "r = simulate(c)\n"
        "pins = [(sorted(os.sched_getaffinity(t)), core) for t, core in backend.pinned_threads()]\n"
        "print(json.dumps([pins, r.robots[['collected','collisions','x','y']]"
        ".astype(float).values.tolist()]))\n"
    )

    def run(pin):
        env = {**os.environ, "OPIGA_PIN_THREADS": pin}
        return subprocess.run(
            [sys.executable, "-c", script], capture_output=True, text=True, timeout=300, env=env
        )

    free, pinned = (json.loads(run(p).stdout.strip().splitlines()[-1]) for p in ("0", "1"))
    assert free[0] == []
    assert len(pinned[0]) >= 2  # at least Taichi's worker threads
    assert all(cores == [core] for cores, core in pinned[0])
    assert len({core for _, core in pinned[0]}) == min(len(pinned[0]), len(os.sched_getaffinity(0)))
    assert pinned[1] == free[1]
    bad = run("yes")
    assert bad.returncode != 0 and "OPIGA_PIN_THREADS must be 0 or 1" in bad.stderr


@pytest.mark.slow
def test_the_object_table_agrees_with_the_trial_counts(urban_trace):
    objects, trials = urban_trace.objects, urban_trace.trials
    per = objects.groupby("trial")
    np.testing.assert_array_equal(
        per["picked_step"].apply(lambda s: (s >= 0).sum()), trials["objects_taken"]
    )
    np.testing.assert_array_equal(
        per["dropped_step"].apply(lambda s: (s >= 0).sum()), trials["collected"]
    )
    done = objects[objects["dropped_step"] >= 0]
    assert (done["dropped_step"] > done["picked_step"]).all()
    assert ((objects["picked_step"] >= 0) == (objects["picked_by"] >= 0)).all()


def test_a_batch_declares_every_attribute():
    from opiga_ti.sim.batch import Batch

    batch, _ = prepare(small(algorithm="opiga", n_robots=4))
    assert all(hasattr(batch, name) for name in Batch.__slots__)
    assert batch.layout_index.shape == (2,) and len(batch.layouts) == 1
    with pytest.raises(AttributeError):
        batch.extra = 1  # a module adding state of its own to the run
