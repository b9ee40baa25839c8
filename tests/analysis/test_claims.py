"""The paper's claims (opiga_ti.analysis.paper) on synthetic trials and generations tables (no
simulation): each holds on data built to hold it, fails on data built to fail it and is
inconclusive on equal, noisy data; the intervals against direct computations and scipy."""

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from opiga_ti.analysis import paper
from opiga_ti.analysis.claims import CLAIMS, all_claims
from opiga_ti.analysis.paper import (
    AGREEMENT_COLUMNS,
    AGREES,
    DISAGREES,
    EQUIVALENCE_MARGIN,
    FAILS,
    HOLDS,
    INCONCLUSIVE,
    NO_EFFECT,
    ClaimResult,
    agreement,
    claim_effects,
    gene_spread_change,
    generations_key,
    pmf_kinds,
)
from opiga_ti.analysis.stats import (
    diff_ci,
    spearman_ci,
    tost,
    welch_combination,
    wilson_interval,
)
from opiga_ti.experiments.spec import default_experiments
from opiga_ti.results.folder import PAPER_EXPERIMENTS

OFFSETS = np.array([-1.0, 0.0, 1.0])
OTHERS = ("crw", "levy", "las", "scaam")


def sample(mean, n=12, spread=1.0):
    """n values: mean + spread x (-1, 0, +1, -1, ...); the mean exact when 3 divides n."""
    return mean + spread * np.resize(OFFSETS, n)


def check(prefix):
    """The registered check whose claim starts with `prefix` (exactly one)."""
    found = [c for name, c in all_claims() if name.startswith(prefix)]
    assert len(found) == 1, prefix
    return found[0]


def _rows(values: dict, **labels) -> pd.DataFrame:
    """values[(algorithm, key)] -> samples of `collected`; key is a population or a seed."""
    rows = []
    for (alg, key), vs in values.items():
        for k, v in enumerate(np.asarray(vs, float)):
            rows.append(dict(algorithm=alg, key=key, trial=k, collected=v, duration_s=600.0,
                             time_to_half_s=300.0 - 10.0 * v, **labels))  # fmt: skip
    return pd.DataFrame(rows)


def comparison(env, values) -> dict:
    df = _rows(values, env=env, env_seed=11).rename(columns={"key": "population"})
    return {"comparison": df}


def generalization(env, values) -> dict:
    df = _rows(values, env=env, population=15).rename(columns={"key": "env_seed"})
    return {"generalization": df.assign(phase=[f"seed{s}" for s in df.env_seed])}


def by_pop(opiga: dict, others: dict, n=12, spread=1.0) -> dict:
    """OPI-GA's and every other algorithm's mean per population -> samples."""
    v = {("opiga", p): sample(m, n, spread) for p, m in opiga.items()}
    for alg in OTHERS:
        v.update({(alg, p): sample(m, n, spread) for p, m in others.items()})
    return v


# -- relative population claims -------------------------------------------------------

GROWS = {"rn": "RN: OPI-GA gains on the best other", "urban": "Urban: OPI-GA gains on the best"}


@pytest.mark.parametrize("env", ["rn", "urban"])
def test_relative_growth_holds_fails_and_is_inconclusive(env):
    grows = check(GROWS[env])
    r = grows(comparison(env, by_pop({5: 5, 10: 8, 15: 14}, {5: 8, 10: 9, 15: 10})), "collected")
    assert (r.verdict, r.holds) == (AGREES, HOLDS)
    assert r.effect == pytest.approx((14 - 10) - (5 - 8))
    # Every algorithm gains in absolute terms and OPI-GA too (the old, absolute claim
    # agreed), but OPI-GA gains less than the others: the relative claim fails.
    r = grows(comparison(env, by_pop({5: 5, 15: 8}, {5: 6, 15: 12})), "collected")
    assert (r.verdict, r.holds) == (DISAGREES, FAILS)
    assert r.effect == pytest.approx((8 - 12) - (5 - 6)) and r.hi < 0
    r = grows(comparison(env, by_pop({5: 5, 15: 9}, {5: 5, 15: 9}, n=6, spread=2)), "collected")
    assert r.holds == INCONCLUSIVE and r.lo < 0 < r.hi and r.effect == pytest.approx(0.0)


def test_relative_growth_against_a_hand_computation():
    v = {
        ("opiga", 5): sample(5.0, 10, 1.0),
        ("crw", 5): sample(7.0, 8, 2.0),
        ("levy", 5): sample(6.0, 7, 1.0),
        ("opiga", 15): sample(12.0, 9, 1.5),
        ("crw", 15): sample(9.0, 8, 1.0),
        ("levy", 15): sample(11.0, 11, 0.5),
    }
    r = check(GROWS["rn"])(comparison("rn", v), "collected")
    xs = [v[("opiga", 15)], v[("levy", 15)], v[("opiga", 5)], v[("crw", 5)]]  # rivals by mean
    effect = xs[0].mean() - xs[1].mean() - (xs[2].mean() - xs[3].mean())
    parts = np.array([x.var(ddof=1) / x.size for x in xs])
    df = parts.sum() ** 2 / sum(p * p / (x.size - 1) for p, x in zip(parts, xs, strict=True))
    half = stats.t.ppf(0.975, df) * math.sqrt(parts.sum())
    assert r.rival == "crw at 5, levy at 15"
    assert r.effect == pytest.approx(effect, rel=1e-12)
    assert (r.lo, r.hi) == pytest.approx((effect - half, effect + half), rel=1e-12)
    assert r.holds == HOLDS and r.verdict == AGREES


def test_relative_growth_on_time_to_half_is_inverted():
    # time_to_half_s = 300 - 10 x collected: the same data in the other direction.
    tables = comparison("rn", by_pop({5: 5, 15: 14}, {5: 8, 15: 10}))
    r = check(GROWS["rn"])(tables, "time_to_half_s")
    assert r.effect == pytest.approx(-10 * ((14 - 10) - (5 - 8)))
    assert (r.verdict, r.holds) == (AGREES, HOLDS)


def test_relative_growth_needs_both_populations():
    with pytest.raises(paper.MissingData, match="populations 5 and 15"):
        check(GROWS["rn"])(comparison("rn", by_pop({5: 5, 10: 6}, {5: 5, 10: 6})), "collected")


# -- PL: OPI-GA like LAS, as an equivalence test -----------------------------------------

LIKE_LAS = "PL: OPI-GA is equivalent to LAS"


def pl(opiga, las, n=30, spread=0.3, pops=(5, 10, 15)):
    v = {}
    for p in pops:
        v[("opiga", p)] = sample(opiga, n, spread)
        v[("las", p)] = sample(las, n, spread)
        v[("crw", p)] = sample(1.0, n, spread)
    return comparison("pl", v)


def test_tost_holds_fails_and_is_inconclusive():
    r = check(LIKE_LAS)(pl(4.0, 4.0), "collected")
    assert (r.verdict, r.holds, r.rival) == (AGREES, HOLDS, "las")
    assert f"margin +-{4.0 * EQUIVALENCE_MARGIN:.2f}" in r.evidence
    r = check(LIKE_LAS)(pl(2.0, 4.0), "collected")  # 2 below, margin 1: clearly outside
    assert (r.verdict, r.holds) == (DISAGREES, FAILS)
    # Equal means but noisy and few: no significant difference, yet no equivalence either.
    r = check(LIKE_LAS)(pl(4.0, 4.0, n=6, spread=3.0), "collected")
    assert r.holds == INCONCLUSIVE and r.verdict == AGREES
    assert stats.ttest_ind(sample(4.0, 6, 3.0), sample(4.0, 6, 3.0)).pvalue > 0.05
    # A difference inside the margin but an interval across it: inconclusive, not failed.
    r = check(LIKE_LAS)(pl(3.3, 4.0, n=6, spread=2.0), "collected")
    assert r.holds == INCONCLUSIVE


@pytest.mark.parametrize("shift", [0.1, 0.45, -0.1, -0.45])
def test_tost_against_two_one_sided_welch_tests(shift):
    rng = np.random.default_rng(3)
    a = rng.normal(2.0 + shift, 0.5, 40)
    b = rng.normal(2.0, 0.6, 35)
    margin = EQUIVALENCE_MARGIN * b.mean()
    effect, _lo, _hi, se, df = welch_combination([a, b], [1, -1])
    p, lo90, hi90 = tost(effect, se, df, margin)
    p_low = stats.ttest_ind(a + margin, b, equal_var=False, alternative="greater").pvalue
    p_high = stats.ttest_ind(a - margin, b, equal_var=False, alternative="less").pvalue
    assert p == pytest.approx(max(p_low, p_high), rel=1e-9)
    ci = stats.ttest_ind(a, b, equal_var=False).confidence_interval(0.90)
    assert (lo90, hi90) == pytest.approx((ci.low, ci.high), rel=1e-9)
    r = check(LIKE_LAS)(comparison("pl", {("opiga", 15): a, ("las", 15): b}), "collected")
    assert r.effect == pytest.approx(a.mean() - b.mean())
    assert r.holds == (HOLDS if p < 0.05 else INCONCLUSIVE)
    assert paper.fmt_p(p) in r.evidence
    assert (abs(shift) == 0.1) == (r.holds == HOLDS)  # the small shift is shown equivalent


def test_tost_is_stratified_by_population():
    v = {
        ("opiga", 5): sample(2.0, 9),
        ("las", 5): sample(2.5, 12),
        ("opiga", 15): sample(6.0, 6, 2.0),
        ("las", 15): sample(5.0, 9, 0.5),
    }
    r = check(LIKE_LAS)(comparison("pl", v), "collected")
    xs = [v[("opiga", 5)], v[("opiga", 15)], v[("las", 5)], v[("las", 15)]]
    effect, lo, hi, _se, _df = welch_combination(xs, [0.5, 0.5, -0.5, -0.5])
    assert effect == pytest.approx(((2.0 - 2.5) + (6.0 - 5.0)) / 2)
    assert (r.effect, r.lo, r.hi) == pytest.approx((effect, lo, hi))


# -- the other comparison claims ---------------------------------------------------------


def test_extreme_claims_effects_and_intervals():
    v = by_pop({5: 3.0, 15: 12.0}, {5: 6.0, 15: 8.0})
    v.update({("levy", 5): sample(11.0), ("levy", 15): sample(11.0)})
    both = [comparison(env, v)["comparison"] for env in ("rn", "urban")]
    tables = {"comparison": pd.concat(both, ignore_index=True)}
    worst = check("RN: OPI-GA is the worst")(tables, "collected")
    assert worst.effect == pytest.approx(3.0 - 6.0) and worst.holds == HOLDS
    best15 = check("Urban: OPI-GA is the best algorithm at population 15")(tables, "collected")
    want = diff_ci(v[("opiga", 15)], v[("levy", 15)])
    assert best15.rival == "levy" and (best15.effect, best15.lo, best15.hi) == pytest.approx(want)
    assert best15.holds == HOLDS and best15.verdict == AGREES
    levy = check("RN: Levy is the best")(tables, "collected")  # pooled: Levy 11, OPI-GA 7.5
    assert levy.holds == HOLDS and levy.rival == "opiga"


# -- generalization ----------------------------------------------------------------------


def by_seed(opiga: dict, others: dict, n=12, spread=1.0) -> dict:
    v = {("opiga", s): sample(m, n, spread) for s, m in opiga.items()}
    for alg in OTHERS:
        v.update({(alg, s): sample(m, n, spread) for s, m in others.items()})
    return v


@pytest.mark.parametrize("env", ["rn", "urban"])
def test_ahead_on_both_seeds(env):
    name = {"rn": "Generalization (RN): OPI-GA", "urban": "Generalization (Urban): OPI-GA is"}
    ahead = check(name[env])
    r = ahead(generalization(env, by_seed({11: 10, 15: 9}, {11: 6, 15: 7})), "collected")
    assert (r.verdict, r.holds) == (AGREES, HOLDS)
    assert r.effect == pytest.approx(9 - 7) and r.rival == "crw on seed 15"  # smaller lead
    r = ahead(generalization(env, by_seed({11: 10, 15: 5}, {11: 6, 15: 7})), "collected")
    assert (r.verdict, r.holds) == (DISAGREES, FAILS) and r.effect == pytest.approx(-2)
    r = ahead(generalization(env, by_seed({11: 6, 15: 7}, {11: 6, 15: 7}, n=6)), "collected")
    assert r.holds == INCONCLUSIVE and r.verdict == DISAGREES  # tied: not strictly ahead


def test_behind_most_others_in_pl():
    behind = check("Generalization (PL)")

    def run(opiga, others):
        v = {("opiga", s): sample(opiga) for s in (11, 15)}
        for alg, m in zip(OTHERS, others, strict=True):
            v.update({(alg, s): sample(m) for s in (11, 15)})
        return behind(generalization("pl", v), "collected")

    r = run(3.0, (6.0, 6.5, 7.0, 2.0))  # 3 of 4 ahead
    assert (r.verdict, r.holds) == (AGREES, HOLDS) and r.rival == "crw"  # third best
    r = run(8.0, (6.0, 6.5, 7.0, 2.0))
    assert (r.verdict, r.holds) == (DISAGREES, FAILS)
    r = run(6.0, (9.0, 7.0, 5.0, 1.0))  # 2 of 4 ahead: not "most"
    assert r.verdict == DISAGREES and r.rival == "las" and r.effect == pytest.approx(1.0)
    r = run(5.0, (5.0, 5.0, 5.0, 5.0))
    assert r.holds == INCONCLUSIVE


def test_no_drop_in_urban_is_non_inferiority():
    no_drop = check("Generalization (Urban): OPI-GA does not drop")
    same = by_seed({11: 10, 15: 10}, {11: 5, 15: 5}, n=30)
    r = no_drop(generalization("urban", same), "collected")
    assert (r.verdict, r.holds) == (AGREES, HOLDS)
    r = no_drop(generalization("urban", by_seed({11: 10, 15: 5}, {11: 5, 15: 5})), "collected")
    assert (r.verdict, r.holds) == (DISAGREES, FAILS) and r.effect == pytest.approx(-5)
    noisy = by_seed({11: 10, 15: 10}, {11: 5, 15: 5}, n=6, spread=5.0)
    r = no_drop(generalization("urban", noisy), "collected")
    assert r.holds == INCONCLUSIVE and r.lo < 0 < r.hi


def test_las_improves_most_and_all_improve():
    v = by_seed({11: 5, 15: 6}, {11: 5, 15: 6})
    v.update({("las", 11): sample(4.0), ("las", 15): sample(9.0)})
    tables = generalization("rn", v)
    r = check("Generalization (RN): LAS")(tables, "collected")
    assert (r.verdict, r.holds) == (AGREES, HOLDS) and r.effect == pytest.approx(5 - 1)
    r = check("Generalization (RN): every")(tables, "collected")
    assert (r.verdict, r.holds) == (AGREES, HOLDS) and r.effect == pytest.approx(1.0)
    v[("crw", 15)] = sample(3.0)  # CRW worse on seed 15
    r = check("Generalization (RN): every")(generalization("rn", v), "collected")
    assert (r.verdict, r.holds, r.rival) == (DISAGREES, FAILS, "crw")


# -- behaviour (Fig. 9) ------------------------------------------------------------------

GENES = ("speed", "reward", "penalty", "threshold")


def generations(pmf_last, pmf_before=(0.4, 0.35, 0.25), trials=2, robots=10, n_gen=6, genes=None):
    """Behaviour generations rows; pmf_last: per robot of the last generation (cycled)."""
    rows = []
    for t in range(trials):
        for r in range(robots):
            for g in range(n_gen):
                p = pmf_last[(t * robots + r) % len(pmf_last)] if g == n_gen - 1 else pmf_before
                row = dict(
                    env="urban",
                    algorithm="opiga",
                    population=robots,
                    trial=t,
                    robot=r,
                    generation=g,
                    pmf_forward=p[0],
                    pmf_circular=p[1],
                    pmf_correlated=p[2],
                )
                for k, gene in enumerate(GENES):
                    row[f"gene_{gene}"] = genes(t, r, g, k) if genes else 1.0
                rows.append(row)  # fmt: skip
    return {generations_key("behaviour"): pd.DataFrame(rows)}


PMF = "Behaviour (Fig. 9): strategy"
GENE = "Behaviour (Fig. 9): genes"


def test_pmf_kinds():
    g = pd.DataFrame(
        [
            (0.6, 0.2, 0.2),
            (0.2, 0.1, 0.7),
            (0.4, 0.3, 0.3),
            (1 / 3, 1 / 3, 1 / 3),
            (0.45, 0.35, 0.2),
        ],
        columns=["pmf_forward", "pmf_circular", "pmf_correlated"],
    )
    assert pmf_kinds(g).tolist() == ["preferential", "preferential", "even", "even", "mixed"]


def test_pmf_shapes_holds_fails_and_is_inconclusive():
    r = check(PMF)(generations([(0.9, 0.05, 0.05), (0.34, 0.33, 0.33)], trials=10), "collected")
    assert (r.verdict, r.holds) == (AGREES, HOLDS) and r.effect == 1.0  # 100 robots
    assert "preferential 50, even 50, mixed 0" in r.evidence
    r = check(PMF)(generations([(0.5, 0.3, 0.2)]), "collected")
    assert (r.verdict, r.holds) == (DISAGREES, FAILS) and r.effect == 0.0
    pmfs = [(0.9, 0.05, 0.05)] * 8 + [(0.5, 0.3, 0.2)] * 2  # 8 of 10: on the threshold
    r = check(PMF)(generations(pmfs, trials=1), "collected")
    assert r.holds == INCONCLUSIVE and r.effect == pytest.approx(0.8)
    assert (r.lo, r.hi) == pytest.approx(wilson_interval(8, 10))
    # Only the last generation counts (earlier ones are mixed) and the metric plays no part.
    assert check(PMF)(generations([(0.9, 0.05, 0.05)]), "time_to_half_s").effect == 1.0


@pytest.mark.parametrize(("k", "n"), [(8, 10), (0, 7), (30, 30), (41, 50)])
def test_wilson_interval_against_scipy(k, n):
    ci = stats.binomtest(k, n).proportion_ci(0.95, method="wilson")
    assert wilson_interval(k, n) == pytest.approx((ci.low, ci.high), abs=1e-12)


def _spread(scale_first, scale_last):
    """Gene values whose across-robot spread goes from scale_first to scale_last."""

    def genes(t, r, g, k):
        scale = scale_first if g < 2 else scale_last if g >= 4 else 1.0
        if callable(scale):
            scale = scale(t, k)
        return 5.0 + k + scale * (r - 4.5)

    return genes


def test_gene_spread_change_against_a_hand_computation():
    g = pd.DataFrame(
        dict(trial=0, robot=[0, 1] * 3, generation=[0, 0, 1, 1, 2, 2],
             gene_speed=[0.0, 4.0, 1.0, 2.0, 3.0, 3.0])
    )  # fmt: skip
    s_first, s_last = np.std([0.0, 4.0], ddof=1), 0.0  # generation 0; generation 2
    want = (s_last - s_first) / (s_last + s_first)
    assert gene_spread_change(g)["gene_speed"].tolist() == pytest.approx([want])
    assert want == -1.0


def test_genes_converge_holds_fails_and_is_inconclusive():
    pmf = [(0.9, 0.05, 0.05)]
    r = check(GENE)(generations(pmf, trials=4, genes=_spread(1.0, 0.2)), "collected")
    assert (r.verdict, r.holds) == (AGREES, HOLDS)
    assert r.effect == pytest.approx((0.2 - 1.0) / 1.2)  # the same for every gene and trial
    # The penalty gene's spread grows (0.3-0.45 -> 1), the others shrink (1 -> 0.2).
    grows = _spread(
        lambda t, k: 1.0 if k != 2 else 0.3 + 0.05 * t, lambda t, k: 0.2 if k != 2 else 1.0
    )
    r = check(GENE)(generations(pmf, trials=4, genes=grows), "collected")
    assert (r.verdict, r.holds, r.rival) == (DISAGREES, FAILS, "gene_penalty")
    # Half the trials converge, half diverge as much: no change on average.
    mixed = _spread(lambda t, k: 1.0 if t % 2 else 0.5, lambda t, k: 0.5 if t % 2 else 1.0)
    r = check(GENE)(generations(pmf, trials=4, genes=mixed), "collected")
    assert r.holds == INCONCLUSIVE and r.effect == pytest.approx(0.0, abs=1e-12)
    assert r.lo < 0 < r.hi


# -- encounters (Figs. 11-13) --------------------------------------------------------------


def encounters(collected, fitter, all_encounters=None):
    n = len(collected)
    t = pd.DataFrame(
        dict(
            env="rn",
            algorithm="opiga",
            population=15,
            trial=range(n),
            seed=range(100, 100 + n),
            collected=collected,
            duration_s=600.0,
            time_to_half_s=300.0 - 10.0 * np.asarray(collected, float),
            encounters=all_encounters if all_encounters is not None else 0,
        )
    )
    # Each trial's fitter encounters split over two robots and three generations.
    g = t[["env", "algorithm", "population", "trial", "seed"]].merge(
        pd.DataFrame(dict(robot=[0, 0, 0, 1, 1, 1], generation=[0, 1, 2] * 2)), how="cross"
    )
    g["encounters_fitter"] = np.repeat(np.asarray(fitter, float) / 6, 6)
    return {"encounters": t, generations_key("encounters"): g}


ENC = "Encounters (Figs. 11-13)"


def test_encounter_correlation_holds_fails_and_is_inconclusive():
    rng = np.random.default_rng(7)
    collected = rng.integers(0, 10, 30).astype(float)
    r = check(ENC)(encounters(collected, 20 * collected + rng.normal(0, 5, 30)), "collected")
    assert (r.verdict, r.holds) == (AGREES, HOLDS) and r.effect > 0.9
    assert "encounters with fitter robots (generations)" in r.evidence
    r = check(ENC)(encounters(collected, 200 - 20 * collected + rng.normal(0, 5, 30)), "collected")
    assert (r.verdict, r.holds) == (DISAGREES, FAILS)
    r = check(ENC)(encounters(collected, rng.normal(100, 20, 30)), "collected")
    assert r.holds == INCONCLUSIVE and r.lo < 0 < r.hi
    # Shorter times to half with more encounters: the time metric is sign-inverted.
    r = check(ENC)(encounters(collected, 20 * collected + rng.normal(0, 5, 30)), "time_to_half_s")
    assert r.holds == HOLDS and r.effect > 0.9


def test_encounters_come_from_the_generations_table():
    collected = np.arange(12, dtype=float)
    tables = encounters(collected, fitter=collected * 6, all_encounters=100 - collected)
    assert check(ENC)(tables, "collected").holds == HOLDS  # fitter encounters rise
    del tables[generations_key("encounters")]
    r = check(ENC)(tables, "collected")  # without generations: the trials' encounters
    assert r.holds == FAILS and "all encounters" in r.evidence


def test_spearman_interval_against_scipy():
    rng = np.random.default_rng(11)
    x = rng.normal(size=25)
    y = x + rng.normal(size=25)
    y[:3] = y[3]  # ties
    rho, lo, hi, n = spearman_ci(x, y)
    assert n == 25 and rho == pytest.approx(stats.spearmanr(x, y).statistic, rel=1e-12)
    ci = stats.pearsonr(stats.rankdata(x), stats.rankdata(y)).confidence_interval(0.95)
    assert (lo, hi) == pytest.approx((ci.low, ci.high), rel=1e-12)


# -- the uniform structure ---------------------------------------------------------------


def test_welch_combination_of_two_is_diff_ci_and_scipy():
    rng = np.random.default_rng(5)
    a, b = rng.normal(1, 1, 9), rng.normal(0, 2, 14)
    effect, lo, hi, _se, _df = welch_combination([a, b], [1, -1])
    assert (effect, lo, hi) == pytest.approx(diff_ci(a, b), rel=1e-12)
    ci = stats.ttest_ind(a, b, equal_var=False).confidence_interval(0.95)
    assert (lo, hi) == pytest.approx((ci.low, ci.high), rel=1e-12)
    assert math.isnan(welch_combination([a, b[:1]], [1, -1])[1])  # one trial: no interval
    const = welch_combination([np.ones(3), np.zeros(4)], [1, -1])
    assert const[:4] == (1.0, 1.0, 1.0, 0.0)


def test_every_paper_experiment_registers_its_claims():
    assert PAPER_EXPERIMENTS == default_experiments()  # the run folder's five are the sweep's
    for name in PAPER_EXPERIMENTS:
        assert CLAIMS[name], name
    assert CLAIMS["behaviour"] == paper.BEHAVIOUR_CLAIMS
    assert CLAIMS["encounters"] == paper.ENCOUNTER_CLAIMS
    names = [c for c, _ in all_claims()]
    assert len(names) == len(set(names)) == 18


def test_agreement_rows_carry_effects_on_a_full_synthetic_run(tmp_path):
    from opiga_ti.results.folder import load_run
    from tests.figures.test_figures import make_run

    data = load_run(make_run(tmp_path / "run", n_trials=4))
    a = agreement(data.trials, all_claims(), data.generations)
    assert a.columns.tolist() == AGREEMENT_COLUMNS
    assert set(a["verdict"]) <= {AGREES, DISAGREES}  # every claim tested
    assert set(a["holds"]) <= {HOLDS, FAILS, INCONCLUSIVE}
    assert np.isfinite(a[["effect", "lo", "hi"]].to_numpy(float)).all()
    assert ((a["lo"] <= a["effect"] + 1e-12) & (a["effect"] <= a["hi"] + 1e-12)).all()
    # claim_effects is the same measure as the agreement rows of the comparison claims
    effects = claim_effects(data.trials["comparison"]).set_index("claim")
    rows = a[a.metric == "collected"].set_index("claim").loc[effects.index]
    assert (effects["holds"] == rows["holds"]).all()
    np.testing.assert_allclose(effects[["effect", "lo", "hi"]], rows[["effect", "lo", "hi"]])


def test_a_check_of_verdict_and_evidence_only_still_reports():
    a = agreement({}, [("plugin claim", lambda tables, metric: (AGREES, "said so"))])
    assert a["verdict"].tolist() == [AGREES, AGREES] and set(a["holds"]) == {NO_EFFECT}
    assert a["effect"].isna().all()
    assert isinstance(check("RN: OPI-GA is the worst")(comparison("rn", by_pop({5: 1}, {5: 2})),
                                                       "collected"), ClaimResult)  # fmt: skip
