"""The counting build (kernels/work.py): the same results as the ordinary build, counts
that repeat exactly, totals that follow from the sizes where they must, and the object
scan's candidate cells visiting a small part of the layout's objects."""

import numpy as np
import pytest
from opiga_ti.kernels import WORK_NAMES

from opiga_ti import SimConfig, simulate
from opiga_ti.config.regimes import in_regime
from opiga_ti.results.hashing import frame_hash
from opiga_ti.sim.scene import object_candidates
from opiga_ti.world.environments import generate_layout
from opiga_ti.world.layouts import LayoutSpec

N_ROBOTS, N_TRIALS = 10, 3


def _config(schedule="fused", env="urban", alg="crw"):
    base = SimConfig(
        env=env, algorithm=alg, n_robots=N_ROBOTS, n_trials=N_TRIALS, duration_s=8.0, seed=3,
        schedule=schedule,
    )  # fmt: skip
    return in_regime(base, "paper")


@pytest.mark.parametrize("schedule", ["fused", "per_step"])
def test_counting_changes_no_result_and_repeats(schedule):
    config = _config(schedule)
    plain = simulate(config)
    counted = simulate(config, count_work=True)
    again = simulate(config, count_work=True)
    assert frame_hash(counted.trials) == frame_hash(plain.trials)
    assert frame_hash(counted.robots) == frame_hash(plain.robots)
    assert counted.timing["work"] == again.timing["work"]
    assert set(counted.timing["work"]) == set(WORK_NAMES)
    assert "work" not in plain.timing


@pytest.mark.parametrize(("schedule", "per_trial_step"), [
    ("fused", N_ROBOTS * (N_ROBOTS - 1) // 2),  # each pair once
    ("per_step", N_ROBOTS * N_ROBOTS),  # each robot against all, itself included
])  # fmt: skip
def test_pair_tests_follow_from_the_sizes(schedule, per_trial_step):
    config = _config(schedule)
    work = simulate(config, count_work=True).timing["work"]
    assert work["pair_tests"] == N_TRIALS * config.n_steps * per_trial_step
    assert 0 < work["near_pairs"] < work["pair_tests"]


def test_counts_are_consistent():
    config = _config()
    work = simulate(config, count_work=True).timing["work"]
    robot_steps = N_TRIALS * N_ROBOTS * config.n_steps
    assert work["ray_traces"] % 3 == 0
    assert work["ray_steps"] >= work["ray_traces"] > 0
    assert work["los_steps"] >= work["los_traces"] > 0
    assert 0 < work["scans"] <= robot_steps
    assert work["in_reach"] <= work["object_visits"] <= 20 * work["scans"]
    assert work["draws"] > 0


def test_candidate_cells_visit_few_objects():
    """Urban, paper regime: a scan visits under a quarter of the 20 objects (it would
    visit all of them without the candidate cells), and most visits are in reach."""
    work = simulate(_config(), count_work=True).timing["work"]
    assert work["object_visits"] < 0.25 * 20 * work["scans"]
    assert work["in_reach"] > 0.5 * work["object_visits"]


def test_candidate_cells_hold_every_object_in_reach():
    """Brute force over random points: every object within reach of a point is in the
    bit set of the point's cell."""
    layout = generate_layout("pl", 7, LayoutSpec())
    reach = 0.3
    bits = object_candidates(layout, reach, 1)
    n = bits.shape[0]
    rng = np.random.default_rng(1)
    points = rng.uniform(0, layout.side_m, (5000, 2))
    cells = np.minimum((points / layout.side_m * n).astype(int), n - 1)
    d = np.linalg.norm(points[:, None, :] - layout.objects[None, :, :], axis=-1)
    for (cx, cy), near in zip(cells, d < reach, strict=True):
        held = (bits[cx, cy, 0] >> np.arange(len(layout.objects))) & 1
        assert np.all(held[near] == 1)
