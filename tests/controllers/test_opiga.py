"""OPI-GA: GA operators (numpy) and behaviour updates (kernels) with hand-worked values."""

import numpy as np
import pytest
from opiga_ti.kernels import codes

from opiga_ti import SimConfig, simulate
from opiga_ti.controllers.opiga import (
    crossover_first_child,
    decode,
    encode,
    fitness,
    mutate,
    pick_mates,
)
from opiga_ti.core.rng import uniform
from opiga_ti.sim.simulator import prepare

from .. import kernel_harness as kh


# ---------------------------------------------------------------- GA operators
def test_decode_and_encode_at_the_range_ends():
    assert decode(np.zeros(8, np.uint8), 0.0, 10.0) == 0.0
    assert decode(np.ones(8, np.uint8), 0.0, 10.0) == 10.0
    assert decode(np.array([1, 0, 0], np.uint8), 0.0, 5.0) == pytest.approx(5.0 * 4 / 7)
    np.testing.assert_array_equal(encode(30.0, 0.0, 30.0, 8), np.ones(8))
    np.testing.assert_array_equal(encode(0.0, 0.0, 30.0, 8), np.zeros(8))
    values = np.linspace(0, 5, 8)
    np.testing.assert_allclose(decode(encode(values, 0, 5, 3), 0, 5), values)


def test_crossover_of_known_strings_at_known_cuts():
    own = np.array([[0, 0, 0, 0, 0, 0, 0, 0], [1, 0, 1, 0, 1, 0, 1, 0]], np.uint8)
    mate = np.array([[1, 1, 1, 1, 1, 1, 1, 1], [0, 0, 0, 0, 1, 1, 1, 1]], np.uint8)
    child = crossover_first_child(own, mate, np.array([3, 7]))
    np.testing.assert_array_equal(child[0], [0, 0, 0, 1, 1, 1, 1, 1])
    np.testing.assert_array_equal(child[1], [1, 0, 1, 0, 1, 0, 1, 1])


def test_mutation_flips_a_fifth_of_the_bits():
    n = 100_000
    bits = np.zeros(n, np.uint8)
    u = uniform(12345, np.arange(n), 1, 3000)
    flipped = int(mutate(bits, u, 0.2).sum())
    sd = np.sqrt(n * 0.2 * 0.8)  # binomial, 126.5 bits
    assert abs(flipped - 0.2 * n) < 5 * sd
    assert mutate(bits, u, 0.0).sum() == 0


def test_fitness_with_and_without_collisions():
    assert fitness(3, 0) == 6.0
    assert fitness(3, 4) == pytest.approx(6.25)
    assert fitness(0, 1) == 1.0  # as printed: one collision scores more than none
    np.testing.assert_allclose(fitness([1, 2], [0, 2]), [2.0, 4.5])


def test_pick_mates_takes_the_mates_bits_or_its_own():
    bits = np.arange(2 * 3 * 2).reshape(2, 3, 2)
    mate = np.array([[2, -1, 0], [-1, -1, 1]])
    got = pick_mates(bits, mate)
    np.testing.assert_array_equal(got[0, 0], bits[0, 2])
    np.testing.assert_array_equal(got[0, 1], bits[0, 1])
    np.testing.assert_array_equal(got[1, 2], bits[1, 1])


# ---------------------------------------------------------------- behaviour (kernels)
@pytest.fixture
def world():
    config = SimConfig(env="rn", algorithm="opiga", n_robots=4, n_trials=1, duration_s=1.0)
    batch, _ = prepare(config)
    return batch


def _set(batch, **fields):
    for name, value in fields.items():
        batch.set(name, value)


def test_find_below_threshold_boosts_the_current_strategy(world):
    _set(
        world,
        pmf=np.full((1, 4, 3), 1 / 3),
        succ=0,
        found=0,
        threshold=3,
        strategy=0,
        energy=2.0,
        e0=5.0,
    )
    kh.opiga_find(world.world, 4, 10)
    pmf = world.get("pmf")[0, 0]
    np.testing.assert_allclose(
        pmf, [0.4 / (0.4 + 2 / 3), 1 / 3 / (0.4 + 2 / 3), 1 / 3 / (0.4 + 2 / 3)], rtol=1e-6
    )
    assert world.get("found")[0, 0] == 1
    assert world.get("succ")[0, 0].tolist() == [1, 0, 0]
    assert world.get("energy")[0, 0] == pytest.approx(5.0)  # E += E(0), then reset to E(0)
    assert world.get("found_win")[0, 0] == 1


def test_find_at_the_threshold_switches_to_naive_bayes(world):
    succ = np.zeros((1, 4, 3), np.int32)
    succ[0, :, :] = [2, 1, 0]
    _set(
        world,
        pmf=np.full((1, 4, 3), 1 / 3),
        succ=succ,
        found=3,
        threshold=1,
        strategy=1,
        energy=2.0,
        e0=5.0,
    )
    kh.opiga_find(world.world, 4, 10)
    np.testing.assert_allclose(world.get("pmf")[0, 0], [0.5, 0.5, 0.0], rtol=1e-6)
    assert world.get("energy")[0, 0] == pytest.approx(7.0)  # E += E(0), no reset
    assert world.get("strategy")[0, 0] in (0, 1)


def test_energy_exhaustion_boosts_forward_and_restores_energy():
    """The reset_resample reading (tests/controllers/test_opiga_readings.py has the others)."""
    config = SimConfig(
        env="rn",
        algorithm="opiga",
        n_robots=4,
        n_trials=1,
        duration_s=1.0,
        opiga={"energy_out": "reset_resample"},
    )
    world, _ = prepare(config)
    _set(world, pmf=np.full((1, 4, 3), 1 / 3), energy=0.1, e0=4.0, penalty=10.0, strategy=2)
    kh.opiga_search(world.world, 4, 3)
    pmf = world.get("pmf")[0, 0]
    np.testing.assert_allclose(pmf, np.array([0.4, 1 / 3, 1 / 3]) / (0.4 + 2 / 3), rtol=1e-6)
    assert world.get("energy")[0, 0] == pytest.approx(4.0)
    _set(world, energy=1.0)
    kh.opiga_search(world.world, 4, 4)
    assert world.get("energy")[0, 0] == pytest.approx(1.0 - 10.0 * 0.032)


@pytest.mark.parametrize(
    "start, found, want",
    [
        ([0.5, 0.3, 0.2], 0, np.array([0.48, 0.3, 0.2]) / 0.98),
        ([0.5, 0.3, 0.2], 1, np.array([0.52, 0.3, 0.2]) / 1.02),
        ([0.01, 0.59, 0.4], 0, np.array([0.0, 0.59, 0.4]) / 0.99),  # clipped at 0
    ],
)
def test_end_of_strategy_update_clips_and_renormalises(world, start, found, want):
    _set(
        world,
        pmf=np.broadcast_to(start, (1, 4, 3)),
        strategy=0,
        win_strategy=0,
        found_win=found,
    )
    window = world.world.ip.to_numpy()[codes.IP_WINDOW]
    kh.opiga_clock(world.world, 1, 4, int(window))
    np.testing.assert_allclose(world.get("pmf")[0, 0], want, rtol=1e-6)
    assert world.get("found_win")[0, 0] == 0


@pytest.mark.slow
def test_resampling_follows_the_pmf():
    config = SimConfig(env="rn", algorithm="opiga", n_robots=100, n_trials=40, duration_s=1.0)
    batch, _ = prepare(config)
    batch.set("pmf", np.broadcast_to([0.7, 0.2, 0.1], (40, 100, 3)))
    kh.opiga_clock(batch.world, 40, 100, 0)  # step 0 only samples (no +-0.02 update)
    freq = np.bincount(batch.get("strategy").ravel(), minlength=3) / 4000
    np.testing.assert_allclose(freq, [0.7, 0.2, 0.1], atol=0.03)  # ~4 binomial sd


def test_mate_is_the_fittest_of_several_fitter_robots(world):
    # fitness 2 c + 1/max(e, 1): robot 0 -> 1.0, robots 1..3 -> 2.5, 6.5, 5.0
    _set(
        world,
        c_g=np.array([[0, 1, 3, 2]]),
        e_g=np.array([[1, 2, 2, 0]]),
        mate=-1,
        mate_f=-1.0,
        enc_g=0,
        enc_fit_g=0,
    )
    for j in (1, 2, 3):
        kh.encounter(world.world, 0, j)
    assert world.get("mate")[0, 0] == 2
    assert world.get("enc_fit_g")[0, 0] == 3
    assert world.get("enc_g")[0, 0] == 3
    kh.encounter(world.world, 2, 0)  # the fittest robot meets a weaker one: no mate
    assert world.get("mate")[0, 2] == -1
    assert world.get("enc_fit_g")[0, 2] == 0


# ---------------------------------------------------------------- integration
@pytest.fixture(scope="module")
def urban_no_mutation():
    config = SimConfig(env="urban", algorithm="opiga", n_robots=15, n_trials=3, duration_s=600.0)
    config = config.replace(opiga=config.opiga.__class__(mutation_rate=0.0))
    return simulate(config)


def _bits(log, gene, bits, hi):
    return encode(log[f"gene_{gene}"].to_numpy(), 0.0, hi, bits)


@pytest.mark.slow
def test_generations_happen_at_the_learning_time(urban_no_mutation):
    log = urban_no_mutation.generations
    times = np.sort(log["time_s"].unique())
    generation_steps = round(50.0 / 0.032)  # 1562 steps of 32 ms
    want = np.append(np.arange(1, 13) * generation_steps * 0.032, 600.0)
    np.testing.assert_allclose(times, want, atol=1e-6)
    assert log.groupby(["trial", "robot"]).size().eq(13).all()
    assert log[log["time_s"] == 600.0]["complete"].eq(False).all()


@pytest.mark.slow
def test_a_robot_that_met_a_fitter_robot_carries_its_bits_before_the_cut(urban_no_mutation):
    """The default reading (opiga.crossover_first = "mate"): the mate's head, own tail."""
    log = urban_no_mutation.generations.sort_values(["trial", "generation", "robot"])
    genes = {"speed": (8, 10.0), "reward": (8, 30.0), "penalty": (8, 5.0), "threshold": (3, 5.0)}
    checked = 0
    for (trial, gen), now in log.groupby(["trial", "generation"]):
        nxt = log[(log["trial"] == trial) & (log["generation"] == gen + 1)]
        if nxt.empty:
            continue
        for _, row in now[now["mate"] >= 0].iterrows():
            robot, mate = int(row["robot"]), int(row["mate"])
            for gene, (b, hi) in genes.items():
                own = _bits(now[now["robot"] == robot], gene, b, hi)[0]
                theirs = _bits(now[now["robot"] == mate], gene, b, hi)[0]
                child = _bits(nxt[nxt["robot"] == robot], gene, b, hi)[0]
                assert any(
                    (child[:c] == theirs[:c]).all() and (child[c:] == own[c:]).all()
                    for c in range(1, b)
                ), (trial, gen, robot, gene)
            checked += 1
    assert checked > 20


@pytest.mark.slow
def test_chromosomes_change_over_a_trial():
    result = simulate(
        SimConfig(env="urban", algorithm="opiga", n_robots=15, n_trials=2, duration_s=300.0)
    )
    log = result.generations
    spread = log.groupby(["trial", "robot"])["gene_speed"].nunique()
    assert (spread > 1).mean() > 0.8


def test_without_encounters_no_robot_takes_another_robots_bits():
    config = SimConfig(env="urban", algorithm="opiga", n_robots=15, n_trials=3, duration_s=600.0)
    config = config.replace(opiga=config.opiga.__class__(mutation_rate=0.0, encounters=False))
    result = simulate(config)
    log = result.generations
    assert (log["mate"] == -1).all()
    assert (log["encounters"] == 0).all()
    for gene in ("speed", "reward", "penalty", "threshold"):
        assert log.groupby(["trial", "robot"])[f"gene_{gene}"].nunique().eq(1).all()


@pytest.mark.slow
def test_generation_logs_carry_the_event_flags_raised_in_each_generation(urban_no_mutation):
    log = urban_no_mutation.generations
    ev = log["events"].to_numpy()
    assert ((ev & codes.EV_STRATEGY_END) != 0).mean() > 0.5  # 800-step clock inside 1562
    assert ((ev & codes.EV_PICKUP) != 0).any()
    assert ((log["c_g"] > 0) <= ((ev & codes.EV_DROP) != 0)).all()  # collections imply drops
    assert (((ev & codes.EV_COLLISION) != 0) == (log["e_g"] > 0)).all()
