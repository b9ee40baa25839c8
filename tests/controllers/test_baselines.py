"""The controller registry: shared invariants, and each baseline's own rules."""

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from opiga_ti import SimConfig, simulate
from opiga_ti.controllers import BUILT_IN, REGISTRY
from opiga_ti.controllers.las import las_penalty, las_reward
from opiga_ti.sim.simulator import prepare
from opiga_ti.world.layouts import LayoutSpec

from .. import kernel_harness as kh
from ..conftest import CONTROLLERS
from ..helpers import assert_inside_and_out_of_buildings, assert_objects_conserved


def test_the_registry_holds_the_papers_five_with_their_own_kernels():
    assert BUILT_IN == ("opiga", "crw", "levy", "las", "scaam")
    kernels = [REGISTRY[name].kernel for name in BUILT_IN]
    assert len({id(k) for k in kernels}) == len(kernels)
    assert [k.name for k in kernels] == list(BUILT_IN)


@pytest.fixture(scope="module", params=CONTROLLERS)
def urban_run(request, spiral):
    config = SimConfig(
        env="urban",
        algorithm=request.param,
        n_robots=8,
        n_trials=2,
        duration_s=600.0,
        trace_every=8,
        seed=5,
    )
    return config, simulate(config)


@pytest.mark.slow
def test_every_controller_stays_inside_and_out_of_buildings(urban_run):
    assert_inside_and_out_of_buildings(urban_run[1])


@pytest.mark.slow
def test_every_controller_conserves_objects(urban_run):
    assert_objects_conserved(urban_run[1].trials)


@pytest.mark.slow
def test_every_controller_is_deterministic(urban_run):
    config, result = urban_run
    again = simulate(config)
    for col in ("collected", "collisions", "encounters", "x", "y"):
        np.testing.assert_array_equal(result.robots[col], again.robots[col])


# ---------------------------------------------------------------- CRW
def test_crw_turn_choices_match_the_markov_chain():
    config = SimConfig(env="rn", algorithm="crw", n_robots=100, n_trials=100, duration_s=1.0)
    batch, _ = prepare(config)
    counts = np.zeros(4)
    for step in range(10):
        batch.set("dirv", np.array([1.0, 0.0]))
        kh.crw_turns(batch.world, 100, 100, step * 31)
        d = np.rint(batch.get("dirv")).astype(int).reshape(-1, 2)
        counts += [
            np.sum((d[:, 0] == 1) & (d[:, 1] == 0)),  # ahead
            np.sum((d[:, 0] == 0) & (d[:, 1] == 1)),  # left
            np.sum((d[:, 0] == 0) & (d[:, 1] == -1)),  # right
            np.sum((d[:, 0] == -1) & (d[:, 1] == 0)),  # back
        ]
    assert counts.sum() == 100_000
    # 10^5 draws: binomial sd 0.0015 (ahead) and 0.001 (each turn); tolerance ~4 sd.
    np.testing.assert_allclose(counts / counts.sum(), [0.7, 0.1, 0.1, 0.1], atol=0.006)


# ---------------------------------------------------------------- Levy
def _truncated_power_law_mle(x, lo, hi):
    n, s = len(x), np.log(x).sum()

    def nll(mu):
        return -(n * np.log((mu - 1) / (lo ** (1 - mu) - hi ** (1 - mu))) - mu * s)

    return minimize_scalar(nll, bounds=(1.05, 4.0), method="bounded").x


def test_levy_run_lengths_have_exponent_two():
    config = SimConfig(env="rn", algorithm="levy", n_robots=100, n_trials=20, duration_s=1.0)
    batch, _ = prepare(config)
    draws = []
    for step in range(5):  # 20 x 100 x 5 = 10^4 runs
        kh.levy_draws(batch.world, 20, 100, step)
        draws.append(batch.get("run_left").ravel())
    x = np.concatenate(draws).astype(np.float64)
    assert len(x) == 10_000
    assert x.min() >= 0.1 - 1e-6 and x.max() <= 2.0 + 1e-5
    mu = _truncated_power_law_mle(x, 0.1, 2.0)
    assert abs(mu - 2.0) < 0.15, mu


@pytest.mark.slow
def test_levy_robots_run_straight_between_turns():
    config = SimConfig(
        env="rn",
        algorithm="levy",
        n_robots=1,
        n_trials=4,
        duration_s=60.0,
        trace_every=1,
        layout=LayoutSpec(n_objects=0),
    )
    trace = simulate(config).trace
    turns = (trace.groupby("trial")["heading"].diff().abs() > 1e-4).sum()
    assert 0 < turns < len(trace) / 5


# ---------------------------------------------------------------- LAS
def test_las_reward_and_penalty_match_hand_worked_vectors():
    p = np.full(5, 0.2)
    np.testing.assert_allclose(las_reward(p, 2, 0.1), [0.18, 0.18, 0.28, 0.18, 0.18])
    np.testing.assert_allclose(las_penalty(p, 2, 0.02), [0.201, 0.201, 0.196, 0.201, 0.201])
    config = SimConfig(env="rn", algorithm="las", n_robots=1, n_trials=1, duration_s=1.0)
    batch, _ = prepare(config)
    p25 = np.random.default_rng(1).dirichlet(np.ones(25))
    batch.set("las_p", p25)
    kh.las_update(batch.world, 7, 1)
    np.testing.assert_allclose(batch.get("las_p")[0, 0], las_reward(p25, 7, 0.1), rtol=1e-5)
    kh.las_update(batch.world, 7, 0)
    want = las_penalty(las_reward(p25, 7, 0.1), 7, 0.02)
    np.testing.assert_allclose(batch.get("las_p")[0, 0], want, rtol=1e-5)


@pytest.mark.slow
def test_a_las_robot_rewarded_in_a_cell_returns_to_it_more_often_than_chance():
    p = np.full(25, 1 / 25)
    for _ in range(10):
        p = las_reward(p, 0, 0.1)  # cell 0: the corner at the origin
    config = SimConfig(
        env="rn",
        algorithm="las",
        n_robots=10,
        n_trials=3,
        duration_s=600.0,
        trace_every=31,
        layout=LayoutSpec(n_objects=0),
    )
    share = {}
    for name, start in (("rewarded", p), ("uniform", np.full(25, 1 / 25))):
        state = {"las_p": np.broadcast_to(start, (3, 10, 25)).copy()}
        trace = simulate(config, initial_state=state).trace
        in_cell = (trace["x"] < 0.4) & (trace["y"] < 0.4)
        share[name] = in_cell.mean()
    assert share["rewarded"] > 3 * share["uniform"]
    assert share["rewarded"] > 1 / 25


# ---------------------------------------------------------------- SCAAM
def test_scaam_marks_and_evaporation_match_hand_worked_values():
    config = SimConfig(env="rn", algorithm="scaam", n_robots=3, n_trials=1, duration_s=1.0)
    batch, _ = prepare(config)
    pos = np.array([[[0.35, 0.45], [0.31, 0.49], [0.05, 0.08]]])  # cells (3, 4), (3, 4), (0, 0)
    batch.set("pos", pos)
    batch.set("pos_prev", pos)
    kh.scaam_mark_and_evaporate(batch.world, 3, 1, 0)
    kh.scaam_mark_and_evaporate(batch.world, 3, 1, 0)
    marks = batch.get_trial("marks")[0]
    assert marks[3, 4] == 4.0 and marks[0, 0] == 2.0 and marks.sum() == 6.0
    for _ in range(60):  # 60 one-second evaporations: one half-life
        kh.scaam_mark_and_evaporate(batch.world, 3, 0, 1)
    marks = batch.get_trial("marks")[0]
    assert marks[3, 4] == pytest.approx(2.0, rel=1e-5)
    assert marks[0, 0] == pytest.approx(1.0, rel=1e-5)


def _distinct_cells(algorithm):
    config = SimConfig(
        env="rn",
        algorithm=algorithm,
        n_robots=10,
        n_trials=4,
        duration_s=600.0,
        trace_every=31,
        layout=LayoutSpec(n_objects=0),
    )
    tr = simulate(config).trace
    cell = np.clip((tr["x"] / 0.1).astype(int), 0, 19) * 20 + np.clip(
        (tr["y"] / 0.1).astype(int), 0, 19
    )
    tr = tr.assign(cell=cell)
    per_robot = tr.groupby(["trial", "robot"])["cell"].nunique().mean()
    early = tr[tr["step"] <= 60 / 0.032].groupby("trial")["cell"].nunique().mean()
    return per_robot, early


@pytest.mark.slow
def test_scaam_robots_cover_more_cells_than_crw_robots():
    scaam, crw = _distinct_cells("scaam"), _distinct_cells("crw")
    assert scaam[0] > crw[0]  # distinct 10 cm cells per robot over 600 s
    assert scaam[1] > 1.05 * crw[1]  # cells covered by the team in its first 60 s


# ---------------------------------------------------------------- learned state
@pytest.mark.slow
@pytest.mark.parametrize("algorithm", CONTROLLERS)
def test_learned_state_carries_into_a_new_trial(algorithm, spiral):
    config = SimConfig(env="pl", algorithm=algorithm, n_robots=6, n_trials=2, duration_s=120.0)
    first = simulate(config)
    cls = REGISTRY[algorithm]
    assert set(first.end_state) == set(cls.state_keys)
    if not cls.state_keys:
        return  # CRW and Levy are memoryless
    batch, _ = prepare(config.replace(env_seed=15), initial_state=first.end_state)
    if algorithm == "las":
        np.testing.assert_allclose(batch.get("las_p"), first.end_state["las_p"])
    elif algorithm == "scaam":
        np.testing.assert_allclose(batch.get_trial("marks"), first.end_state["marks"])
    else:
        np.testing.assert_allclose(batch.get("pmf"), first.end_state["pmf"])
        np.testing.assert_array_equal(batch.get("succ"), first.end_state["succ"])
        from opiga_ti.controllers.opiga import decode, gene_speed_mps

        speed = gene_speed_mps(decode(first.end_state["speed"], 0, 10), config)
        np.testing.assert_allclose(batch.get("speed"), speed, rtol=1e-6)
