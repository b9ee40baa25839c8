"""The paper's own numbers and findings, transcribed, and the checks of ours against them.

- `PAPER_TABLES`: its Tables 2-4 (mean, standard deviation, p-value per learning time);
- `learning_claim`, `COMPARISON_CLAIMS`, `GENERALIZATION_CLAIMS`, `BEHAVIOUR_CLAIMS` and
  `ENCOUNTER_CLAIMS`: its findings (sections 3.3, 4.2, 4.3, 5 and 6), each a check that
  returns a `ClaimResult`: a verdict from the point estimates, the evidence, the claim's
  effect with its 95 % interval and whether the interval supports it (holds / fails /
  inconclusive). The experiments that hold the data register them (opiga_ti.experiments.builtin);
- `agreement`: every claim on ``collected`` (the paper's metric) and on ``time_to_half_s``
  (lower is better);
- `claim_effects` and `sensitivity_effects`: the comparison claims' effects, and how they
  move with the detection knob (the sensitivity experiment).

Population claims are relative (OPI-GA against the best other algorithm), "like LAS" is
an equivalence test and "no significant decrease" a non-inferiority test, both at
`EQUIVALENCE_MARGIN` (section 1.7 of the project's model-vs-paper review).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import stats

from ..core.labels import title
from .stats import (
    ALPHA,
    METRICS,
    diff_ci,
    learning_time_table,
    metric_values,
    spearman_ci,
    tost,
    ttest_p,
    welch_combination,
    wilson_interval,
)

AGREES, DISAGREES, NOT_TESTED = "agrees", "disagrees", "not tested (missing data)"
_PAPER_ROWS = {
    "rn": [
        (20, 1.90, 1.348, None),
        (30, 1.73, 1.172, 0.611),
        (40, 1.17, 1.117, 0.025),
        (50, 1.67, 1.516, 0.531),
        (60, 1.53, 1.167, 0.265),
        (70, 0.97, 0.999, 0.004),
        (80, 1.43, 0.971, 0.130),
        (90, 2.10, 1.626, 0.606),
        (100, 1.37, 1.129, 0.102),
        (110, 2.07, 1.388, 0.639),
    ],
    "pl": [
        (20, 2.40, 1.567, 0.871),
        (30, 2.33, 1.605, None),
        (40, 1.97, 1.586, 0.377),
        (50, 2.06, 1.530, 0.512),
        (60, 2.17, 1.555, 0.684),
        (70, 1.83, 1.206, 0.178),
        (80, 1.63, 2.076, 0.150),
        (90, 1.20, 1.126, 0.003),
        (100, 2.00, 1.912, 0.468),
        (110, 1.47, 1.383, 0.029),
    ],
    "urban": [
        (20, 1.60, 1.354, 0.402),
        (30, 1.13, 1.042, 0.019),
        (40, 1.60, 1.453, 0.418),
        (50, 1.90, 1.398, None),
        (60, 1.57, 1.357, 0.353),
        (70, 1.87, 1.279, 0.924),
        (80, 1.40, 1.329, 0.161),
        (90, 1.23, 1.073, 0.043),
        (100, 1.10, 0.803, 0.009),
        (110, 1.17, 1.177, 0.032),
    ],
}

TARGET = 1.90  # Table 2: OPI-GA, RN, 10 robots, learning time 20 s, mean collected
PAPER_STDEV = 1.348  # Table 2, the same cell (the calibration's target and its spread)


PAPER_TABLES = {
    env: pd.DataFrame(rows, columns=["learning_time_s", "mean", "std", "p_value"]).astype(float)
    for env, rows in _PAPER_ROWS.items()
}


PAPER_CHOICE_S = {"rn": 20.0, "pl": 30.0, "urban": 50.0}  # the learning times the paper selected


EQUIVALENCE_MARGIN = 0.25
"""Margin of the equivalence (PL: OPI-GA like LAS) and non-inferiority (Urban: no drop from
seed 11 to 15) tests, as a fraction of the reference mean (LAS's; OPI-GA's on seed 11).
At the paper's means (about 2 objects per trial, sd about 1.5, Tables 2-4 and Fig. 4) it is
about 0.5 objects, a third of a standard deviation (Cohen's d about 0.33), less than the
paper's own "very similar" learning times differ (2.06 to 2.40 in Table 3); being relative
it applies to ``time_to_half_s`` as well."""

PREFERENTIAL_P = 0.6  # a PMF whose largest probability is at least this is "preferential"
EVEN_TOLERANCE = 0.1  # a PMF with every probability within this of 1/3 is "even"
BEHAVIOUR_SHARE = 0.8  # the share of robots with a preferential or even PMF the claim asks for
GENERALIZATION_SEEDS = (11, 15)  # the paper's two layout seeds (sweep.generalization_seeds)

HOLDS, FAILS, INCONCLUSIVE = "holds", "fails", "inconclusive"
NO_EFFECT = "no effect measured"  # a claim check that returns only (verdict, evidence)
AGREEMENT_COLUMNS = ["claim", "metric", "verdict", "evidence", "effect", "lo", "hi", "holds"]


class MissingData(Exception):
    """The data a claim needs is not in the run."""


@dataclass(frozen=True)
class ClaimResult:
    """What a claim check finds.

    Attributes:
        verdict: `AGREES` or `DISAGREES`, from the point estimates (the direction of the
            means; "best"/"worst" must be strictly ahead, ties disagree).
        evidence: one line: the measure, the numbers, the tests.
        effect: the claim's effect in the units the check's docstring names (NaN if none).
        lo, hi: its 95 % interval (NaN when it cannot be computed).
        holds: what the interval says: `HOLDS` (it supports the claim), `FAILS` (it
            contradicts it) or `INCONCLUSIVE`.
        rival: the algorithm (or population, seed) the effect is taken against, if any.
    """

    verdict: str
    evidence: str
    effect: float = math.nan
    lo: float = math.nan
    hi: float = math.nan
    holds: str = INCONCLUSIVE
    rival: str = ""


def generations_key(experiment: str) -> str:
    """The key of an experiment's generations table in the tables `agreement` hands to
    the claim checks (beside the trials tables, keyed by experiment name)."""
    return f"{experiment}:generations"


def _select(tables, experiment, **where) -> pd.DataFrame:
    df = tables.get(experiment)
    if df is None:
        raise MissingData(f"no {experiment} experiment")
    for col, val in where.items():
        if col not in df:
            raise MissingData(f"{experiment} has no column {col}")
        df = df[df[col] == val]
    if df.empty:
        raise MissingData(f"no {experiment} trials with {where}")
    return df


def _means(df, by, metric) -> pd.Series:
    return pd.Series({k: metric_values(g, metric).mean() for k, g in df.groupby(by)})


def fmt(x: float) -> str:
    return "nan" if not math.isfinite(x) else f"{x:.2f}"


def fmt_p(p: float) -> str:
    return "n/a" if not math.isfinite(p) else f"{p:.3g}"


def _ci(effect, lo, hi) -> str:
    return f"{effect:+.2f} [{lo:+.2f}, {hi:+.2f}]" if math.isfinite(lo) else f"{effect:+.2f} [n/a]"


def close(a: float, b: float) -> bool:
    return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-9)


def judge(lo: float, hi: float, direction: float) -> str:
    """`HOLDS` when the interval [lo, hi] times `direction` (+1: the claim says the effect
    is above 0, -1: below) lies above 0, `FAILS` when below, else `INCONCLUSIVE` (also
    for NaN bounds)."""
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return INCONCLUSIVE
    a, b = sorted((direction * lo, direction * hi))
    return HOLDS if a > 0 else FAILS if b < 0 else INCONCLUSIVE


def _all_of(judgements) -> str:
    """Several parts that must all hold: holds if each holds, fails if one fails."""
    judgements = list(judgements)
    if judgements and all(j == HOLDS for j in judgements):
        return HOLDS
    return FAILS if FAILS in judgements else INCONCLUSIVE


def _top(score: pd.Series, target) -> tuple[bool, list]:
    """Whether ``target`` has the strictly highest score, and the keys tied with it."""
    rivals = score.drop(target)
    tied = [k for k in rivals.index if close(rivals[k], score[target])]
    return bool(score[target] > rivals.max() and not tied), tied


def _alg_means(means: pd.Series) -> str:
    return ", ".join(f"{title(k)} {fmt(v)}" for k, v in means.items())


def _rival(d, target, metric, want_best: bool) -> tuple[pd.Series, str]:
    """The means by algorithm of ``d`` and the best (or worst) algorithm other than target."""
    means = _means(d, "algorithm", metric)
    if target not in means or len(means) < 2:
        raise MissingData(f"need {title(target)} and another algorithm")
    score = means * METRICS[metric] * (1 if want_best else -1)
    return means, score.drop(target).idxmax()


def _values(d, alg, metric) -> np.ndarray:
    return metric_values(d[d.algorithm == alg], metric)


def _extreme(d, target, metric, want_best: bool) -> ClaimResult:
    """Is ``target`` uniquely the best (or worst) algorithm of ``d`` by mean ``metric``?

    Effect: mean of target minus mean of the best (worst) other algorithm by mean, with the
    Welch 95 % interval (conditional on that pick); holds when it lies on the claim's side.
    """
    means, rival = _rival(d, target, metric, want_best)
    score = means * METRICS[metric] * (1 if want_best else -1)  # higher score = "more extreme"
    ok, tied = _top(score, target)
    tied = [title(k) for k in tied]
    a, b = _values(d, target, metric), _values(d, rival, metric)
    p, note = ttest_p(a, b)
    effect, lo, hi = diff_ci(a, b)
    word = "best" if want_best else "worst"
    ev = f"means: {_alg_means(means)}; {title(target)} vs {title(rival)}"
    ev += f" (the {word} other) p={fmt_p(p)}" + (f" [{note}]" if note else "")
    ev += f"; difference {_ci(effect, lo, hi)} (Welch 95 %)"
    if tied:
        ev += f"; tied with {', '.join(tied)}"
    direction = METRICS[metric] * (1 if want_best else -1)
    return ClaimResult(
        AGREES if ok else DISAGREES, ev, effect, lo, hi, judge(lo, hi, direction), rival
    )


def _claim_opiga_worst_rn5(tables, metric):
    """RN, 5 robots: "The OPI-GA algorithm performs the worst at the lowest population size"
    (section 4.2, Fig. 3). Effect: OPI-GA's mean minus that of the worst other algorithm
    (objects per trial, or s for ``time_to_half_s``), Welch 95 % interval; holds when it
    lies below 0 (above 0 for time to half)."""
    return _extreme(_select(tables, "comparison", env="rn", population=5), "opiga", metric, False)


def _relative_growth(tables, env, metric, low=5, high=15) -> ClaimResult:
    """OPI-GA minus the best other algorithm (by mean, picked at each population), at
    `high` robots minus the same at `low` robots: D = (O_high - B_high) - (O_low - B_low),
    in metric units. Its 95 % interval is Welch-style: the variance is the sum of the four
    means' variances s^2 / n (the rivals held fixed, the four samples independent), with
    Welch-Satterthwaite degrees of freedom (`stats.welch_combination`). Holds when the
    interval lies above 0 (below 0 for ``time_to_half_s``)."""
    d = _select(tables, "comparison", env=env)
    pops = sorted(d["population"].unique())
    if low not in pops or high not in pops:
        raise MissingData(f"{env} needs populations {low} and {high}")
    sign = METRICS[metric]
    gaps, parts, rivals, samples = {}, [], {}, {}
    for pop in pops:
        g = d[d.population == pop]
        if "opiga" not in set(g.algorithm) or g.algorithm.nunique() < 2:
            if pop in (low, high):
                raise MissingData(f"{env} at {pop} robots needs OPI-GA and another algorithm")
            continue
        means, rival = _rival(g, "opiga", metric, True)
        gaps[pop] = means["opiga"] - means[rival]
        rivals[pop] = rival
        samples[pop] = (_values(g, "opiga", metric), _values(g, rival, metric))
        parts.append(f"pop {pop}: {fmt(means['opiga'])} - {fmt(means[rival])} ({title(rival)})")
    (o_hi, r_hi), (o_lo, r_lo) = samples[high], samples[low]
    effect, lo, hi, _se, df = welch_combination([o_hi, r_hi, o_lo, r_lo], [1, -1, -1, 1])
    grows = sign * effect > 0 and not close(effect, 0.0)
    ev = "OPI-GA minus the best other by mean: " + "; ".join(
        f"{p} = {fmt(gaps[k])}" for p, k in zip(parts, gaps, strict=True)
    )
    ev += f"; at {high} minus at {low} robots: {_ci(effect, lo, hi)} (Welch 95 %, rivals fixed"
    ev += f", df {df:.1f})" if math.isfinite(df) else ")"
    if metric == "collected":
        per_robot = (d["collected"] / d["population"])[d.algorithm == "opiga"]
        per_robot = per_robot.groupby(d["population"]).mean()
        ev += "; OPI-GA per robot: " + ", ".join(f"pop {k}: {fmt(v)}" for k, v in per_robot.items())
    rival = f"{rivals[low]} at {low}, {rivals[high]} at {high}"
    return ClaimResult(
        AGREES if grows else DISAGREES, ev, effect, lo, hi, judge(lo, hi, sign), rival
    )


def _claim_opiga_grows_rn(tables, metric):
    """RN: "[OPI-GA] significantly improves as the population size ... increase[s]"
    (section 4.2); section 6: "as the population size increases, the performance of our
    algorithm improves, compared to the other algorithms". Relative, not absolute (every
    algorithm gains with more robots): `_relative_growth` between 5 and 15 robots."""
    return _relative_growth(tables, "rn", metric)


def _claim_opiga_grows_urban(tables, metric):
    """Urban: "As the population increases, the performance of OPI-GA also improves with
    respect to the other algorithms compared" (section 4.2, Fig. 5): `_relative_growth`
    between 5 and 15 robots."""
    return _relative_growth(tables, "urban", metric)


def _claim_levy_best_rn(tables, metric):
    """RN: "The algorithm that performs particularly well in this scenario is the Levy
    flight" (section 4.2). Effect: Levy's mean minus the best other's, every population
    pooled (metric units), Welch 95 % interval; holds above 0 (below for time to half)."""
    d = _select(tables, "comparison", env="rn")
    r = _extreme(d, "levy", metric, True)
    sign = METRICS[metric]
    per_pop = []
    for pop, g in d.groupby("population"):
        m = _means(g, "algorithm", metric) * sign
        per_pop.append(f"pop {pop}: {title(m.idxmax())}")
    ev = f"pooled over populations, {r.evidence}; best per population: {', '.join(per_pop)}"
    return dataclasses.replace(r, evidence=ev)


def _claim_opiga_like_las_pl(tables, metric):
    """PL: "the OPI-GA performance is almost precisely like the LAS algorithm" (section
    4.2, Fig. 4), as an equivalence test. Effect: the mean over populations of OPI-GA's
    mean minus LAS's (metric units), stratified by population; its standard error from the
    per-population variances (Welch-Satterthwaite df). Margin: `EQUIVALENCE_MARGIN` (25 %)
    of LAS's mean over populations. Two one-sided tests at alpha 0.05: holds when both
    reject (the 90 % interval lies inside +-margin), fails when the 90 % interval lies
    wholly outside it, inconclusive otherwise. lo, hi: the 95 % interval. The verdict
    agrees when the point estimate lies inside the margin."""
    d = _select(tables, "comparison", env="pl")
    parts, a_s, b_s = [], [], []
    for pop, g in d.groupby("population"):
        a, b = _values(g, "opiga", metric), _values(g, "las", metric)
        if a.size == 0 or b.size == 0:
            continue
        a_s.append(a)
        b_s.append(b)
        parts.append(f"pop {pop}: {fmt(a.mean())} vs {fmt(b.mean())}")
    if not parts or any(x.size < 2 for x in a_s + b_s):
        raise MissingData("PL needs OPI-GA and LAS with >= 2 trials at a population")
    k = len(a_s)
    w = [1 / k] * k + [-1 / k] * k
    effect, lo, hi, se, df = welch_combination(a_s + b_s, w)
    margin = EQUIVALENCE_MARGIN * abs(float(np.mean([b.mean() for b in b_s])))
    p, lo90, hi90 = tost(effect, se, df, margin)
    if p < ALPHA:
        holds = HOLDS
    elif lo90 >= margin or hi90 <= -margin:
        holds = FAILS
    else:
        holds = INCONCLUSIVE
    ev = "OPI-GA vs LAS: " + "; ".join(parts)
    ev += f"; mean difference {fmt(effect)}, 90 % interval [{fmt(lo90)}, {fmt(hi90)}], "
    ev += f"margin +-{fmt(margin)} ({EQUIVALENCE_MARGIN:.0%} of LAS's mean); TOST p={fmt_p(p)}"
    ok = abs(effect) < margin
    return ClaimResult(AGREES if ok else DISAGREES, ev, effect, lo, hi, holds, "las")


def _claim_opiga_best_urban15(tables, metric):
    """Urban, 15 robots: OPI-GA ahead of every other algorithm (Fig. 5; section 4.2,
    "improves with respect to the other algorithms"). Effect: OPI-GA's mean minus the best
    other's (metric units), Welch 95 % interval; holds above 0 (below for time to half)."""
    d = _select(tables, "comparison", env="urban", population=15)
    return _extreme(d, "opiga", metric, True)


def _by_seed(tables, env, metric) -> dict:
    """Per algorithm in `env`'s generalization trials: (values at the first seed, at the
    second) of `GENERALIZATION_SEEDS`."""
    d = _select(tables, "generalization", env=env)
    first, second = GENERALIZATION_SEEDS
    out = {}
    for alg, g in d.groupby("algorithm"):
        a = metric_values(g[g.env_seed == first], metric)
        b = metric_values(g[g.env_seed == second], metric)
        if a.size and b.size:
            out[alg] = (a, b)
    if not out:
        raise MissingData(f"{env} generalization needs seeds {first} and {second}")
    return out


def _seed_text(by_seed) -> str:
    return "; ".join(
        f"{title(k)} {fmt(a.mean())} -> {fmt(b.mean())} (p={fmt_p(ttest_p(a, b)[0])})"
        for k, (a, b) in by_seed.items()
    )


def _claim_las_improves_most(tables, metric):
    """RN: "The LAS algorithm represents the best improvement between the two scenarios"
    (section 4.3, Fig. 6). Effect: LAS's change from seed 11 to 15 minus the largest change
    of another algorithm (a difference of differences of means, metric units), 95 % Welch
    interval with the rival fixed (the seed-15 trials treated as independent of the seed-11
    ones they start from); holds above 0 (below for time to half)."""
    by = _by_seed(tables, "rn", metric)
    if "las" not in by or len(by) < 2:
        raise MissingData("need LAS and another algorithm at seeds 11 and 15")
    sign = METRICS[metric]
    gain = pd.Series({k: sign * (b.mean() - a.mean()) for k, (a, b) in by.items()})
    ok, tied = _top(gain, "las")
    rival = gain.drop("las").idxmax()
    (l11, l15), (r11, r15) = by["las"], by[rival]
    effect, lo, hi, _se, _df = welch_combination([l15, l11, r15, r11], [1, -1, -1, 1])
    ev = f"RN seed 11 -> 15: {_seed_text(by)}; most: {title(gain.idxmax())}"
    ev += f"; LAS's change minus {title(rival)}'s: {_ci(effect, lo, hi)} (Welch 95 %)"
    if tied:
        ev += f"; LAS tied with {', '.join(title(k) for k in tied)}"
    return ClaimResult(AGREES if ok else DISAGREES, ev, effect, lo, hi, judge(lo, hi, sign), rival)


def _claim_all_improve(tables, metric):
    """RN: "all algorithms (even those that do not use memory) do improve their average
    collection performance in the second trial" (section 4.3). Effect: the smallest change
    of any algorithm from seed 11 to 15 (mean at 15 minus at 11, metric units), Welch 95 %
    interval; holds when every algorithm's interval lies above 0, fails when one lies
    below (the signs swap for time to half)."""
    by = _by_seed(tables, "rn", metric)
    sign = METRICS[metric]
    cis = {k: diff_ci(b, a) for k, (a, b) in by.items()}
    worse = [title(k) for k, (e, _lo, _hi) in cis.items() if sign * e <= 0 or close(e, 0.0)]
    least = min(cis, key=lambda k: sign * cis[k][0])
    effect, lo, hi = cis[least]
    ev = f"RN seed 11 -> 15: {_seed_text(by)}; smallest change: {title(least)} "
    ev += f"{_ci(effect, lo, hi)} (Welch 95 %)"
    if worse:
        ev += f"; not improved: {', '.join(worse)}"
    holds = _all_of(judge(lo_, hi_, sign) for _e, lo_, hi_ in cis.values())
    return ClaimResult(DISAGREES if worse else AGREES, ev, effect, lo, hi, holds, least)


def _ahead_on_both_seeds(tables, env, metric) -> ClaimResult:
    """OPI-GA minus the best other algorithm (by mean) on each generalization seed, Welch
    95 % interval; the effect reported is that of the seed where the lead is smallest.
    Holds when the interval lies above 0 on both seeds (below for time to half), fails when
    it lies below on one; the verdict agrees when OPI-GA's mean is strictly the best on
    both."""
    by = _by_seed(tables, env, metric)
    if "opiga" not in by or len(by) < 2:
        raise MissingData(f"{env} generalization needs OPI-GA and another algorithm")
    sign = METRICS[metric]
    results, parts, ok = {}, [], True
    for k, seed in enumerate(GENERALIZATION_SEEDS):
        means = pd.Series({alg: v[k].mean() for alg, v in by.items()})
        top, tied = _top(means * sign, "opiga")
        ok &= top
        rival = (means * sign).drop("opiga").idxmax()
        results[seed] = (*diff_ci(by["opiga"][k], by[rival][k]), rival)
        e, lo, hi, _r = results[seed]
        parts.append(
            f"seed {seed}: {_alg_means(means)}; OPI-GA minus {title(rival)} {_ci(e, lo, hi)}"
            + (f", tied with {', '.join(title(t) for t in tied)}" if tied else "")
        )
    seed = min(results, key=lambda s: sign * results[s][0])
    effect, lo, hi, rival = results[seed]
    holds = _all_of(judge(r[1], r[2], sign) for r in results.values())
    ev = "; ".join(parts) + f" (Welch 95 %; smallest lead on seed {seed})"
    return ClaimResult(
        AGREES if ok else DISAGREES, ev, effect, lo, hi, holds, f"{rival} on seed {seed}"
    )


def _claim_opiga_ahead_rn(tables, metric):
    """RN, 15 robots: "the GA algorithm performs better with respect to the other
    algorithms for both seed values/alternate object distributions" (section 4.3, Fig. 6):
    `_ahead_on_both_seeds`."""
    return _ahead_on_both_seeds(tables, "rn", metric)


def _claim_opiga_ahead_urban(tables, metric):
    """Urban, 15 robots: "the genetic algorithm outperforms the other algorithms for seed
    10 [sic: 11] (with a randomized starting chromosome) and for seed 15 (with the
    fine-tuned chromosome)" (section 4.3, Fig. 8): `_ahead_on_both_seeds`."""
    return _ahead_on_both_seeds(tables, "urban", metric)


def _claim_opiga_behind_most_pl(tables, metric):
    """PL, 15 robots: "the genetic algorithm does not perform as well across most of the
    other algorithms compared" (section 4.3, Fig. 7). Both seeds pooled. Effect: OPI-GA's
    mean minus that of the other algorithm ranked floor(m / 2) + 1 from the top by mean (m
    others; with 4 others the third best): OPI-GA is below more than half of the others
    exactly when this is below 0. Welch 95 % interval (rival fixed); holds below 0 (above
    for time to half). The verdict agrees when OPI-GA's mean is below that of more than
    half of the others."""
    by = _by_seed(tables, "pl", metric)
    if "opiga" not in by or len(by) < 2:
        raise MissingData("PL generalization needs OPI-GA and another algorithm")
    sign = METRICS[metric]
    pooled = {alg: np.concatenate(v) for alg, v in by.items()}
    means = pd.Series({alg: v.mean() for alg, v in pooled.items()})
    others = (means * sign).drop("opiga").sort_values(ascending=False)
    rival = others.index[len(others) // 2]
    better = [k for k in others.index if others[k] > sign * means["opiga"]]
    better = [k for k in better if not close(means[k], means["opiga"])]
    effect, lo, hi = diff_ci(pooled["opiga"], pooled[rival])
    per_seed = []
    for k, seed in enumerate(GENERALIZATION_SEEDS):
        m = pd.Series({alg: v[k].mean() for alg, v in by.items()}) * sign
        n_above = int((m.drop("opiga") > m["opiga"]).sum())
        per_seed.append(f"seed {seed}: {n_above} of {len(others)} above OPI-GA")
    ev = f"seeds pooled: {_alg_means(means)}; {len(better)} of {len(others)} others ahead of "
    ev += f"OPI-GA; OPI-GA minus {title(rival)} (rank {len(others) // 2 + 1} of the others): "
    ev += f"{_ci(effect, lo, hi)} (Welch 95 %); " + ", ".join(per_seed)
    ok = len(better) > len(others) / 2
    return ClaimResult(AGREES if ok else DISAGREES, ev, effect, lo, hi, judge(lo, hi, -sign), rival)


def _claim_no_drop_urban(tables, metric):
    """Urban, 15 robots: "there is no significant decrease in performance across different
    environmental distributions" (section 4.3, Fig. 8), as non-inferiority. Effect:
    OPI-GA's mean at seed 15 minus at seed 11 (metric units), Welch. Margin:
    `EQUIVALENCE_MARGIN` (25 %) of the seed-11 mean. One-sided test at alpha 0.05: holds
    when the 90 % interval's worse end lies above -margin (no decrease as large as the
    margin), fails when the whole 90 % interval lies beyond it, inconclusive otherwise.
    lo, hi: the 95 % interval; the evidence says whether the change is significant at
    0.05. The verdict agrees when the point estimate lies above -margin."""
    by = _by_seed(tables, "urban", metric)
    if "opiga" not in by:
        raise MissingData("Urban generalization needs OPI-GA at seeds 11 and 15")
    sign = METRICS[metric]
    a, b = by["opiga"]
    effect, lo, hi, se, df = welch_combination([b, a], [1, -1])
    margin = EQUIVALENCE_MARGIN * abs(float(a.mean()))
    _p, lo90, hi90 = tost(effect, se, df, margin)
    worst, best = sorted((sign * lo90, sign * hi90)) if math.isfinite(lo90) else (math.nan,) * 2
    if worst > -margin:
        holds = HOLDS
    elif best < -margin:
        holds = FAILS
    else:
        holds = INCONCLUSIVE
    p, note = ttest_p(a, b)
    ev = f"OPI-GA seed 11 -> 15: {fmt(a.mean())} -> {fmt(b.mean())}; change "
    ev += f"{_ci(effect, lo, hi)} (Welch 95 %), 90 % [{fmt(lo90)}, {fmt(hi90)}]; margin "
    ev += f"{fmt(margin)} ({EQUIVALENCE_MARGIN:.0%} of the seed-11 mean); t-test p={fmt_p(p)}"
    ev += f" [{note}]" if note else ""
    ok = sign * effect > -margin
    return ClaimResult(AGREES if ok else DISAGREES, ev, effect, lo, hi, holds, "seed 11")


def learning_claim(env):
    """Section 3.3: the learning time the paper selected (RN 20 s, PL 30 s, Urban 50 s)
    "had the largest mean of objects collected". Effect: the selected time's mean minus the
    best other tested time's (metric units), Welch 95 % interval; holds above 0 (below for
    time to half). The table's p-values are the paper's Student t-tests."""

    def claim(tables, metric):
        d = _select(tables, "learning-time", env=env)
        table = learning_time_table(d, env)
        choice = PAPER_CHOICE_S[env]
        times = table["learning_time_s"].tolist()
        if choice not in times:
            raise MissingData(
                f"{choice:g} s not among the tested times {[f'{t:g}' for t in times]}"
            )
        if len(times) < 2:
            raise MissingData("need another learning time to compare with")
        col = "mean" if metric == "collected" else "mean_time_to_half_s"
        score = pd.Series(table[col].to_numpy(), index=times) * METRICS[metric]
        best = float(score.index[np.argmax(score.to_numpy())])  # first: ties go to the smaller
        ok, tied = _top(score, choice)
        vals = {lt: metric_values(g, metric) for lt, g in d.groupby("learning_time_s")}
        p, note = ttest_p(vals[choice], vals[best])
        at = dict(zip(times, table[col], strict=True))
        other = float(score.drop(choice).idxmax())
        effect, lo, hi = diff_ci(vals[choice], vals[other])
        ev = f"best {best:g} s (mean {fmt(at[best])}); {choice:g} s mean {fmt(at[choice])}"
        if best != choice:
            ev += f", p vs best={fmt_p(p)}" + (f" [{note}]" if note else "")
        if tied:
            ev += f"; {choice:g} s tied with {', '.join(f'{t:g} s' for t in tied)}"
        ev += f"; {choice:g} s minus {other:g} s (best other): {_ci(effect, lo, hi)} (Welch 95 %)"
        holds = judge(lo, hi, METRICS[metric])
        return ClaimResult(AGREES if ok else DISAGREES, ev, effect, lo, hi, holds, f"{other:g} s")

    claim.__doc__ = learning_claim.__doc__
    return claim


_LABELS = ["phase", "env", "env_seed", "algorithm", "population", "learning_time_s", "trial"]


def _trial_keys(df) -> list[str]:
    keys = [k for k in _LABELS if k in df]
    return keys + (["seed"] if "seed" in df and "trial" in df else [])


def _last_generation(g: pd.DataFrame) -> pd.DataFrame:
    keys = _trial_keys(g)
    last = g.groupby(keys, dropna=False)["generation"].transform("max")
    return g[g["generation"] == last]


def pmf_kinds(g: pd.DataFrame) -> pd.Series:
    """Each generations row's strategy PMF as "preferential" (largest probability >=
    `PREFERENTIAL_P`), "even" (every probability within `EVEN_TOLERANCE` of 1/3) or
    "mixed"."""
    p = g[["pmf_forward", "pmf_circular", "pmf_correlated"]].to_numpy(float)
    p = p / p.sum(axis=1, keepdims=True)
    kind = np.where(p.max(axis=1) >= PREFERENTIAL_P, "preferential", "mixed")
    kind = np.where(np.abs(p - 1 / 3).max(axis=1) <= EVEN_TOLERANCE, "even", kind)
    return pd.Series(kind, index=g.index)


def _claim_pmf_shapes(tables, metric):
    """Fig. 9 (section 5): "agents either have one search strategy which is chosen
    preferentially or an equi-partitioned distribution". Measure: at each behaviour trial's
    last generation, the share of robots (all trials and populations pooled) whose strategy
    PMF is preferential (largest probability >= 0.6) or even (every probability within
    0.1 of 1/3), with its Wilson 95 % interval (robots counted as independent, which
    understates the interval when robots of a trial are alike). Holds when the interval
    lies above `BEHAVIOUR_SHARE` (0.8), fails when below, else inconclusive; the verdict
    agrees when the share is at least 0.8. Does not depend on the metric."""
    g = _select(tables, generations_key("behaviour"))
    if "pmf_forward" not in g or "generation" not in g:
        raise MissingData("behaviour generations have no strategy PMF columns")
    last = _last_generation(g)
    kinds = pmf_kinds(last)
    n = len(kinds)
    k = int((kinds != "mixed").sum())
    share = k / n
    lo, hi = wilson_interval(k, n)
    counts = kinds.value_counts()
    ev = f"last generation, {n} robots: " + ", ".join(
        f"{name} {int(counts.get(name, 0))}" for name in ("preferential", "even", "mixed")
    )
    dominant = last[["pmf_forward", "pmf_circular", "pmf_correlated"]].to_numpy(float)
    names = np.array(["forward", "circular", "correlated"])[dominant.argmax(axis=1)]
    top = pd.Series(names[(kinds == "preferential").to_numpy()]).value_counts()
    if not top.empty:
        ev += " (preferred: " + ", ".join(f"{s} {c}" for s, c in top.items()) + ")"
    ev += f"; preferential or even {share:.2f} [{lo:.2f}, {hi:.2f}] (Wilson 95 %), "
    ev += f"threshold {BEHAVIOUR_SHARE:g}; metric-independent"
    holds = judge(lo - BEHAVIOUR_SHARE, hi - BEHAVIOUR_SHARE, +1)
    ok = share >= BEHAVIOUR_SHARE
    return ClaimResult(AGREES if ok else DISAGREES, ev, share, lo, hi, holds)


def gene_spread_change(g: pd.DataFrame) -> pd.DataFrame:
    """Per trial and gene, the relative change of the across-robot spread of the gene from
    the first to the last third of the trial's generations.

    s_first (s_last): the across-robot standard deviation (ddof=1) of the gene at each
    generation, averaged over the generations with index < G / 3 (>= 2 G / 3), G the
    trial's generations. Change (s_last - s_first) / (s_last + s_first), in [-1, 1]: -1 all
    robots end on one value, 0 no change, 0 too when both are 0.

    Returns:
        One row per trial with G >= 3, one column per ``gene_*`` column of `g`.
    """
    genes = [c for c in g.columns if c.startswith("gene_")]
    keys = _trial_keys(g)
    rows = []
    for _, t in g.groupby(keys, dropna=False):
        n_gen = int(t["generation"].max()) + 1
        if n_gen < 3:
            continue
        sd = t.groupby("generation")[genes].std(ddof=1)
        first = sd[sd.index < n_gen / 3].mean()
        last = sd[sd.index >= 2 * n_gen / 3].mean()
        total = (first + last).replace(0.0, np.nan)
        rows.append(((last - first) / total).fillna(0.0))
    return pd.DataFrame(rows, columns=genes)


def _claim_genes_stabilise(tables, metric):
    """Fig. 9 (section 5): "The parameters also appear to stabilize towards similar
    corresponding values as the agents continue to explore the environment" (and section
    3.4: variability "flattens towards generally the same value"). Measure: per gene, the
    trials' mean `gene_spread_change` (relative change of the across-robot spread from the
    first to the last third of the generations; dimensionless, -1 to 1) with a one-sample
    t 95 % interval over trials. Holds when every gene's interval lies below 0, fails when
    one lies above 0; effect, lo, hi are those of the gene least sure to shrink (highest
    upper bound). The verdict agrees when every gene's mean change is below 0. Does not
    depend on the metric."""
    g = _select(tables, generations_key("behaviour"))
    change = gene_spread_change(g)
    if len(change) < 2 or change.shape[1] == 0:
        raise MissingData("need >= 2 behaviour trials with >= 3 generations and gene columns")
    cis = {}
    for gene in change.columns:
        v = change[gene].to_numpy(float)
        m = float(v.mean())
        if np.ptp(v) == 0:
            cis[gene] = (m, m, m)
        else:
            half = float(stats.t.ppf(0.975, v.size - 1)) * v.std(ddof=1) / math.sqrt(v.size)
            cis[gene] = (m, m - half, m + half)
    worst = max(cis, key=lambda k: cis[k][2])
    effect, lo, hi = cis[worst]
    holds = _all_of(judge(c[1], c[2], -1) for c in cis.values())
    ok = all(c[0] < 0 and not close(c[0], 0.0) for c in cis.values())
    ev = f"across-robot spread, last vs first third of generations ({len(change)} trials): "
    ev += ", ".join(f"{k.removeprefix('gene_')} {_ci(*c)}" for k, c in cis.items())
    ev += " (relative change, t 95 %); metric-independent"
    return ClaimResult(AGREES if ok else DISAGREES, ev, effect, lo, hi, holds, worst)


def _claim_encounters_go_with_collection(tables, metric):
    """Figs. 11-13 (section 5, 1.4 m arena, RN, 15 robots): "for certain trials that
    performed well, the number of interactions was markedly greater". Measure: across
    trials, Spearman's rho between the metric (sign-adjusted: minus the time for
    ``time_to_half_s``) and the trial's encounters with fitter robots (the sum of the
    generations table's ``encounters_fitter`` over robots and generations; the trials'
    ``encounters``, all LED encounters, when there are no generations), with a Fisher-z
    95 % interval (`stats.spearman_ci`). Holds when the interval lies above 0, fails below;
    the verdict agrees when rho > 0."""
    t = _select(tables, "encounters")
    g = tables.get(generations_key("encounters"))
    if g is not None and "encounters_fitter" in g and not g.empty:
        keys = [k for k in _trial_keys(t) if k in g]
        fit = g.groupby(keys, dropna=False)["encounters_fitter"].sum().rename("_enc")
        t = t.join(fit, on=keys, how="inner")
        what = "encounters with fitter robots (generations)"
    elif "encounters" in t:
        t = t.assign(_enc=t["encounters"])
        what = "all encounters (trials; no generations table)"
    else:
        raise MissingData("encounters has neither generations nor an encounters column")
    x = METRICS[metric] * metric_values(t, metric)
    rho, lo, hi, n = spearman_ci(x, t["_enc"].to_numpy(float))
    if not math.isfinite(rho):
        raise MissingData(f"{metric} or the encounters do not vary across the {n} trials")
    enc = t["_enc"].to_numpy(float)[np.argsort(-x, kind="stable")]  # best trial first
    ev = f"{n} trials; Spearman rho of {metric} and {what}: {_ci(rho, lo, hi)} (Fisher z 95 %)"
    ev += f"; mean encounters in the better half {fmt(enc[: n // 2].mean())}, "
    ev += f"in the worse half {fmt(enc[n - n // 2 :].mean())}"
    return ClaimResult(AGREES if rho > 0 else DISAGREES, ev, rho, lo, hi, judge(lo, hi, +1))


COMPARISON_CLAIMS = (
    ("RN: OPI-GA is the worst algorithm at population 5", _claim_opiga_worst_rn5),
    ("RN: OPI-GA gains on the best other algorithm from 5 to 15 robots", _claim_opiga_grows_rn),
    ("RN: Levy is the best algorithm", _claim_levy_best_rn),
    ("PL: OPI-GA is equivalent to LAS (TOST)", _claim_opiga_like_las_pl),
    ("Urban: OPI-GA is the best algorithm at population 15", _claim_opiga_best_urban15),
    (
        "Urban: OPI-GA gains on the best other algorithm from 5 to 15 robots",
        _claim_opiga_grows_urban,
    ),
)
GENERALIZATION_CLAIMS = (
    ("Generalization (RN): LAS improves the most from seed 11 to 15", _claim_las_improves_most),
    ("Generalization (RN): every algorithm improves from seed 11 to 15", _claim_all_improve),
    ("Generalization (RN): OPI-GA is the best algorithm on both seeds", _claim_opiga_ahead_rn),
    (
        "Generalization (PL): OPI-GA is behind most other algorithms",
        _claim_opiga_behind_most_pl,
    ),
    (
        "Generalization (Urban): OPI-GA is the best algorithm on both seeds",
        _claim_opiga_ahead_urban,
    ),
    ("Generalization (Urban): OPI-GA does not drop from seed 11 to 15", _claim_no_drop_urban),
)
BEHAVIOUR_CLAIMS = (
    ("Behaviour (Fig. 9): strategy PMFs are preferential or even", _claim_pmf_shapes),
    ("Behaviour (Fig. 9): genes converge across robots", _claim_genes_stabilise),
)
ENCOUNTER_CLAIMS = (
    (
        "Encounters (Figs. 11-13): better trials have more fitter encounters",
        _claim_encounters_go_with_collection,
    ),
)


def _run(check, tables, metric) -> ClaimResult:
    result = check(tables, metric)
    if isinstance(result, ClaimResult):
        return result
    verdict, evidence = result  # a check of (verdict, evidence) only: a plugin's
    return ClaimResult(verdict, evidence, holds=NO_EFFECT)


def agreement(tables: dict[str, pd.DataFrame], claims, generations=None) -> pd.DataFrame:
    """Verdict, effect and interval of each of the paper's findings, per metric.

    Verdicts follow the point estimates (for "best"/"worst" the algorithm must be strictly
    ahead of every other; ties disagree; the equivalence and non-inferiority claims agree
    when the estimate lies inside the margin); ``holds`` says what the 95 % interval (90 %
    for the equivalence tests) says. Each claim's check docstring names its measure.

    Args:
        tables: experiment name -> its trials table (missing experiments may be left out).
        claims: ``(claim, check)`` pairs, as the experiments declare them
            (`opiga_ti.analysis.claims.all_claims`); ``check(tables, metric)`` returns a
            `ClaimResult` (or a ``(verdict, evidence)`` pair) or raises `MissingData`.
        generations: experiment name -> its generations table, handed to the checks under
            `generations_key` (the behaviour and encounters claims need them).

    Returns:
        DataFrame with columns `AGREEMENT_COLUMNS`: ``claim``, ``metric``, ``verdict``
        (``agrees``, ``disagrees`` or ``not tested (missing data)``), ``evidence``,
        ``effect``, ``lo``, ``hi`` (its 95 % interval; NaN when not tested) and ``holds``
        (``holds``, ``fails``, ``inconclusive``, or the verdict when not tested); one row per
        claim and metric. Claims that do not use the metric give the same row for both.
    """
    view = dict(tables)
    for name, df in (generations or {}).items():
        view[generations_key(name)] = df
    rows = []
    for claim, check in claims:
        for metric in METRICS:
            try:
                r = _run(check, view, metric)
            except MissingData as e:
                r = ClaimResult(NOT_TESTED, str(e), holds=NOT_TESTED)
            rows.append(
                dict(
                    claim=claim,
                    metric=metric,
                    verdict=r.verdict,
                    evidence=r.evidence,
                    effect=r.effect,
                    lo=r.lo,
                    hi=r.hi,
                    holds=r.holds,
                )
            )
    return pd.DataFrame(rows, columns=AGREEMENT_COLUMNS)


def claim_effects(comparison: pd.DataFrame, metric: str = "collected") -> pd.DataFrame:
    """The effect of each comparison-grid claim (`COMPARISON_CLAIMS`) with its 95 %
    interval and what the interval says: the same `ClaimResult` that `agreement` reports
    (each check's docstring gives its measure): differences of means with Welch intervals,
    the relative population claims as differences of differences, the PL claim as a TOST
    equivalence test at `EQUIVALENCE_MARGIN`.

    Returns:
        One row per claim: claim, effect, lo, hi, rival, holds ("holds", "fails" or
        "inconclusive").

    Raises:
        MissingData: the grid lacks an algorithm, environment or population a claim needs.
    """
    rows = []
    for claim, check in COMPARISON_CLAIMS:
        try:
            r = check({"comparison": comparison}, metric)
        except MissingData as e:
            raise MissingData(f"the comparison grid lacks what a claim needs ({e})") from None
        rows.append(dict(claim=claim, effect=r.effect, lo=r.lo, hi=r.hi, rival=r.rival,
                         holds=r.holds))  # fmt: skip
    return pd.DataFrame(rows, columns=["claim", "effect", "lo", "hi", "rival", "holds"])


def sensitivity_effects(trials: pd.DataFrame, metric: str = "collected") -> pd.DataFrame:
    """`claim_effects` at every value of the detection knob of a `sensitivity` run (its
    column ``recognition``; ``recognition_per_s`` in runs written before the knob), column
    ``recognition`` added, from "always" on: probabilities and rates from the highest down,
    a dwell (``detection == "dwell"``) from the lowest up."""
    if "recognition" not in trials and "recognition_per_s" in trials:
        trials = trials.rename(columns={"recognition_per_s": "recognition"})
    if "recognition" not in trials:
        raise MissingData("the sensitivity trials have no recognition column")
    dwell = "detection" in trials and (trials["detection"] == "dwell").any()
    parts = []
    for value, g in sorted(
        trials.groupby("recognition"), key=lambda kv: kv[0] if dwell else -kv[0]
    ):
        parts.append(claim_effects(g, metric).assign(recognition=value))
    return pd.concat(parts, ignore_index=True)
