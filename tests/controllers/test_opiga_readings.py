"""OPI-GA's readings of ambiguous lines of the paper (`opiga.crossover_first`, `mutation`,
`energy_out`, `zero_collision_fitness`, `speed_map`, `window_credit`): each one changes
what it should, in numpy and in the kernels' hooks, and the old readings give the old
results. All kernel tests share one tiny world (RN, 1 trial, 4 robots), so each hook
compiles once; `python -m tests.result_hashes --check` covers whole runs."""

import numpy as np
import pytest
from opiga_ti.kernels import codes, ctrl_opiga
from opiga_ti.kernels.backend import ti

from opiga_ti import ConfigError, SimConfig
from opiga_ti.config.sim import OpigaConfig
from opiga_ti.controllers.opiga import (
    GENES,
    collective_fitness,
    collision_term,
    crossover_first_child,
    decode,
    fitness,
    gene_speed_mps,
    mutate,
)
from opiga_ti.core.rng import uniform
from opiga_ti.sim.simulator import prepare

from .. import kernel_harness as kh

N = 4
DT = 0.032


def _world(**opiga):
    """The shared tiny world with the given `[opiga]` settings (a cached world: same
    shapes, so no new compile)."""
    config = SimConfig(
        env="rn", algorithm="opiga", n_robots=N, n_trials=1, duration_s=1.0, opiga=opiga
    )
    return prepare(config)


def _set(batch, **fields):
    for name, value in fields.items():
        batch.set(name, value)


def _ev(batch, bit):
    return (batch.get("events")[0] & bit) != 0


@ti.kernel
def _kernel_fitness(w: ti.template(), j: ti.i32) -> ti.f32:
    return ctrl_opiga._func_fitness(w, 0, j)


# ---------------------------------------------------------------- config
def test_the_defaults_are_the_argued_readings():
    g = OpigaConfig()
    assert (g.crossover_first, g.mutation, g.energy_out) == ("mate", "flip", "boost_once")
    assert (g.zero_collision_fitness, g.speed_map, g.window_credit) == (
        "as_one",
        "rev_per_s_capped",
        "running",
    )
    assert g.wheel_radius_m == 0.021
    for name, allowed in OpigaConfig.READINGS.items():
        for value in allowed:
            assert getattr(SimConfig(opiga={name: value}).opiga, name) == value


@pytest.mark.parametrize("name", sorted(OpigaConfig.READINGS))
def test_an_unknown_reading_is_a_config_error_naming_the_field(name):
    with pytest.raises(ConfigError, match=f"opiga.{name} must be one of"):
        SimConfig(opiga={name: "nonsense"})
    with pytest.raises(ConfigError, match=f"opiga.{name} must be a string"):
        SimConfig(opiga={name: 1})


def test_a_wheel_radius_must_be_positive():
    with pytest.raises(ConfigError, match="opiga.wheel_radius_m must be positive"):
        SimConfig(opiga={"wheel_radius_m": 0.0})


def test_the_kernel_slots_are_filled_and_zero_is_the_first_reading():
    batch, _ = _world(energy_out="boost_no_resample", zero_collision_fitness="one_plus")
    ip = batch.world.ip.to_numpy()
    assert ip[codes.IP_ENERGY_OUT] == codes.ENERGY_OUT_BOOST_NO_RESAMPLE
    assert ip[codes.IP_ZERO_FIT] == codes.ZERO_FIT_ONE_PLUS
    assert ip[codes.IP_WINDOW_CREDIT] == codes.CREDIT_RUNNING
    first = {name: allowed[0] for name, allowed in OpigaConfig.READINGS.items()}
    batch, _ = _world(**first)
    ip = batch.world.ip.to_numpy()
    assert ip[codes.IP_ENERGY_OUT] == ip[codes.IP_ZERO_FIT] == ip[codes.IP_WINDOW_CREDIT] == 0


# ---------------------------------------------------------------- crossover
OWN = np.array([[0, 0, 0, 0, 0, 0, 0, 0], [1, 1, 1, 1, 0, 0, 0, 0]], np.uint8)
MATE = np.array([[1, 1, 1, 1, 1, 1, 1, 1], [0, 0, 0, 0, 1, 1, 1, 1]], np.uint8)


def test_mate_first_child_takes_the_mates_high_bits():
    child = crossover_first_child(OWN, MATE, np.array([3, 5]), mate_first=True)
    np.testing.assert_array_equal(child[0], [1, 1, 1, 0, 0, 0, 0, 0])
    np.testing.assert_array_equal(child[1], [0, 0, 0, 0, 1, 0, 0, 0])
    own_first = crossover_first_child(OWN, MATE, np.array([3, 5]))
    np.testing.assert_array_equal(own_first[0], [0, 0, 0, 1, 1, 1, 1, 1])
    per_robot = crossover_first_child(OWN, MATE, np.array([3, 5]), np.array([True, False]))
    np.testing.assert_array_equal(per_robot, [child[0], own_first[1]])


def _one_generation(batch, controller, gen):
    """Robots 0/1 and 2/3 mate, bits all 0 for even robots, all 1 for odd ones; returns
    (genes, N) bools: the new gene has its mate's top bit (the mate came first)."""
    pattern = (np.arange(N) % 2).astype(np.uint8)
    for g in GENES:
        b = controller.bits_per_gene[g]
        controller.bits[g] = np.broadcast_to(pattern[None, :, None], (1, N, b)).copy()
    batch.set("mate", np.array([[1, 0, 3, 2]]))
    controller.on_sync(batch, int(controller.generation_steps[0]) * (gen + 1))
    tops = np.stack([controller.bits[g][0, :, 0] for g in GENES])
    return tops == 1 - pattern


@pytest.mark.parametrize("first", ["own", "mate"])
def test_the_controller_puts_the_chosen_parent_first(first):
    batch, controller = _world(crossover_first=first, mutation_rate=0.0)
    got = _one_generation(batch, controller, 0)
    assert got.all() if first == "mate" else not got.any()
    assert (batch.get("mate") == -1).all() and (batch.get("spent") == 0).all()


def test_random_crossover_order_is_a_seeded_coin_per_robot_and_generation():
    def coins():
        batch, controller = _world(crossover_first="random", mutation_rate=0.0)
        return np.array([_one_generation(batch, controller, g) for g in range(8)])

    got = coins()  # (generations, genes, N)
    np.testing.assert_array_equal(got, coins())  # seeded
    # one coin for all four genes of a robot: the child is one of the two children
    assert (got == got[:, :1]).all()
    first = got[:, 0]
    assert 0.2 < first.mean() < 0.8  # 32 coins: both orders occur
    assert (first != first[0]).any()  # a new coin each generation


# ---------------------------------------------------------------- mutation
def test_zero_to_one_never_clears_a_bit_and_sets_a_fifth_of_the_zeros():
    n = 50_000
    bits = (uniform(7, np.arange(n), 0, 11) < 0.5).astype(np.uint8)
    u = uniform(7, np.arange(n), 1, 3000)
    out = mutate(bits, u, 0.2, "zero_to_one")
    assert (out >= bits).all()
    zeros = bits == 0
    rate = out[zeros].mean()
    assert abs(rate - 0.2) < 5 * np.sqrt(0.2 * 0.8 / zeros.sum())
    flip = mutate(bits, u, 0.2, "flip")
    assert ((flip < bits) & (u < 0.2)).any()  # flip does clear bits
    np.testing.assert_array_equal(flip, mutate(bits, u, 0.2))  # the old default


# ---------------------------------------------------------------- fitness
WANT = {  # c_g = 1, e_g = 0, 1, 3 (a1 = 2, a2 = 1)
    "as_printed": [2.0, 3.0, 2.0 + 1 / 3],
    "as_one": [3.0, 3.0, 2.0 + 1 / 3],
    "one_plus": [3.0, 2.5, 2.25],
}


@pytest.mark.parametrize("zero", sorted(WANT))
def test_each_zero_collision_rule_at_0_1_3_collisions(zero):
    e_g = np.array([0, 1, 3])
    np.testing.assert_allclose(fitness(np.ones(3), e_g, 2.0, 1.0, zero), WANT[zero])
    np.testing.assert_allclose(collision_term(e_g, 1.0, zero), np.array(WANT[zero]) - 2.0)
    c = np.array([[0, 3, 1]])
    team = collective_fitness(c, e_g[None], 2.0, 1.0, zero)
    np.testing.assert_allclose(team[0], 2.0 * 4 / 3 + collision_term(e_g, 1.0, zero))


def test_as_printed_is_the_old_formula():
    e_g = np.array([0, 1, 2, 7])
    old = np.where(e_g != 0, 1.0 / np.where(e_g != 0, e_g, 1.0), 0.0) + 2.0 * 3
    np.testing.assert_array_equal(fitness(3, e_g), old)


@pytest.mark.parametrize("zero", sorted(WANT))
def test_kernel_and_numpy_fitness_agree(zero):
    batch, _ = _world(zero_collision_fitness=zero)
    c_g, e_g = np.array([[1, 1, 1, 4]]), np.array([[0, 1, 3, 6]])
    _set(batch, c_g=c_g, e_g=e_g)
    got = np.array([_kernel_fitness(batch.world, j) for j in range(N)])
    np.testing.assert_allclose(got, fitness(c_g, e_g, 2.0, 1.0, zero)[0], rtol=1e-6)


@pytest.mark.parametrize("zero, mate", [("as_printed", -1), ("as_one", -1), ("one_plus", 1)])
def test_the_rule_decides_mate_choice_at_encounters(zero, mate):
    # robot 0: 1 collision; robot 1: none, nothing delivered by either
    batch, _ = _world(zero_collision_fitness=zero)
    _set(batch, c_g=0, e_g=np.array([[1, 0, 0, 0]]), mate=-1, mate_f=-1.0, enc_fit_g=0)
    kh.encounter(batch.world, 0, 1)
    assert batch.get("mate")[0, 0] == mate  # fitter only when 0 scores above 1 collision


# ---------------------------------------------------------------- energy out
def _exhaust(energy_out, pmf=(1 / 3, 1 / 3, 1 / 3)):
    batch, _ = _world(energy_out=energy_out)
    _set(
        batch,
        pmf=np.broadcast_to(pmf, (1, N, 3)),
        energy=0.1,
        e0=4.0,
        penalty=10.0,
        strategy=2,
        spent=0,
        events=0,
    )
    return batch


BOOSTED = np.array([0.4, 1 / 3, 1 / 3]) / (0.4 + 2 / 3)


def test_boost_once_boosts_once_and_energy_stays_below_zero():
    batch = _exhaust("boost_once")
    kh.opiga_search(batch.world, N, 3)
    np.testing.assert_allclose(batch.get("pmf")[0], np.broadcast_to(BOOSTED, (N, 3)), rtol=1e-6)
    assert (batch.get("strategy") == 2).all()  # no resample
    assert _ev(batch, codes.EV_ENERGY_OUT).all()
    for k in range(20):
        batch.set("events", 0)
        kh.opiga_search(batch.world, N, 4 + k)
        assert not _ev(batch, codes.EV_ENERGY_OUT).any()
    np.testing.assert_allclose(batch.get("pmf")[0], np.broadcast_to(BOOSTED, (N, 3)), rtol=1e-6)
    np.testing.assert_allclose(batch.get("energy"), 0.1 - 21 * 10.0 * DT, rtol=1e-5)
    assert (batch.get("strategy") == 2).all()


def test_boost_once_boosts_again_after_a_find_restores_energy():
    batch = _exhaust("boost_once")
    _set(batch, threshold=5, found=0, succ=0)
    boosts = 0
    for k in range(40):
        if k == 10:
            kh.opiga_find(batch.world, N, 100 + k)  # below the threshold: E = E(0) = 4
            np.testing.assert_allclose(batch.get("energy"), 4.0)
        batch.set("events", 0)
        kh.opiga_search(batch.world, N, 100 + k)
        boosts += int(_ev(batch, codes.EV_ENERGY_OUT)[0])
    assert boosts == 2  # at step 0, and 13 steps of 0.32 after the find
    assert (batch.get("energy") < 0).all()


def test_boost_no_resample_keeps_the_strategy_and_resets_energy():
    forward_heavy = (0.98, 0.01, 0.01)
    batch = _exhaust("boost_no_resample", forward_heavy)
    kh.opiga_search(batch.world, N, 3)
    assert (batch.get("strategy") == 2).all()
    np.testing.assert_allclose(batch.get("energy"), 4.0)
    want = np.array([0.98 * 1.2, 0.01, 0.01]) / (0.98 * 1.2 + 0.02)
    np.testing.assert_allclose(batch.get("pmf")[0], np.broadcast_to(want, (N, 3)), rtol=1e-6)
    assert _ev(batch, codes.EV_ENERGY_OUT).all()
    batch = _exhaust("reset_resample", forward_heavy)  # the old reading resamples
    kh.opiga_search(batch.world, N, 3)
    assert (batch.get("strategy") != 2).any()
    np.testing.assert_allclose(batch.get("energy"), 4.0)


# ---------------------------------------------------------------- window credit
@pytest.mark.parametrize("credit, lowered", [("running", 0), ("at_tick", 1)])
def test_window_credit_charges_the_strategy_that_ran(credit, lowered):
    batch, _ = _world(window_credit=credit)
    window = int(batch.world.ip.to_numpy()[codes.IP_WINDOW])
    _set(batch, pmf=np.full((1, N, 3), 1 / 3), strategy=1, win_strategy=0, found_win=0)
    kh.opiga_clock(batch.world, 1, N, window)
    want = np.full(3, 1 / 3)
    want[lowered] -= 0.02
    want = np.broadcast_to(want / want.sum(), (N, 3))
    np.testing.assert_allclose(batch.get("pmf")[0], want, rtol=1e-6)


def test_the_running_strategy_is_the_one_drawn_at_the_window_start_or_the_first_finder():
    batch, _ = _world(window_credit="running")
    kh.opiga_clock(batch.world, 1, N, 0)
    drawn = batch.get("strategy").copy()
    np.testing.assert_array_equal(batch.get("win_strategy"), drawn)
    batch.set("strategy", (drawn + 1) % 3)  # a mid-window resample (an energy-out)
    np.testing.assert_array_equal(batch.get("win_strategy"), drawn)
    _set(batch, threshold=5, found=0, succ=0, strategy=2)
    kh.opiga_find(batch.world, N, 10)
    assert (batch.get("win_strategy") == 2).all()  # a find credits its finder
    batch.set("strategy", 0)
    kh.opiga_find(batch.world, N, 11)
    assert (batch.get("win_strategy") == 2).all()  # ... the window's first


# ---------------------------------------------------------------- speed map
def test_speed_maps():
    s = np.array([0.0, 1.0, 5.0, 10.0])

    def speeds(speed_map):
        return gene_speed_mps(s, SimConfig(opiga={"speed_map": speed_map}))

    np.testing.assert_allclose(speeds("fraction_of_top"), 0.813 * s / 10)
    np.testing.assert_allclose(speeds("rad_per_s"), [0.0, 0.021, 0.105, 0.21])
    rev = 2 * np.pi * 0.021
    np.testing.assert_allclose(speeds("rev_per_s_capped"), [0.0, rev, 5 * rev, 0.813])
    wide = SimConfig(opiga={"speed_map": "rad_per_s", "wheel_radius_m": 0.1})
    np.testing.assert_allclose(gene_speed_mps(s, wide), [0.0, 0.1, 0.5, 0.813])


@pytest.mark.parametrize("speed_map", ["fraction_of_top", "rad_per_s", "rev_per_s_capped"])
def test_the_robots_drive_at_the_mapped_speed(speed_map):
    batch, controller = _world(speed_map=speed_map)
    gene = decode(controller.bits["speed"], 0.0, 10.0)
    want = gene_speed_mps(gene, batch.config)
    np.testing.assert_allclose(batch.get("speed"), want, rtol=1e-6)
    if speed_map == "fraction_of_top":  # the old formula
        np.testing.assert_allclose(batch.get("speed"), 0.813 * gene / 10, rtol=1e-6)
