"""The paper's own numbers and findings, transcribed, and the checks of ours against them.

- `PAPER_TABLES`: its Tables 2-4 (mean, standard deviation, p-value per learning time);
- `COMPARISON_CLAIMS`, `GENERALIZATION_CLAIMS`, `learning_claim` and `agreement`: its
  qualitative findings (sections 3.3, 4.2, 4.3) checked
  on ``collected`` (the paper's metric) and on ``time_to_half_s`` (lower is better);
- `claim_effects` and `sensitivity_effects`: each comparison claim's effect with its 95 %
  interval, and how it moves with the recognition rate.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pandas as pd
from scipy import stats

from .controllers import title
from .stats import ALPHA, METRICS, diff_ci, learning_time_table, metric_values, ttest_p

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


PAPER_TABLES = {
    env: pd.DataFrame(rows, columns=["learning_time_s", "mean", "std", "p_value"]).astype(float)
    for env, rows in _PAPER_ROWS.items()
}


PAPER_CHOICE_S = {"rn": 20.0, "pl": 30.0, "urban": 50.0}  # the learning times the paper selected


class MissingData(Exception):
    """The data a claim needs is not in the run."""


def _select(tables, experiment, **where) -> pd.DataFrame:
    df = tables.get(experiment)
    if df is None:
        raise MissingData(f"no {experiment} experiment")
    for col, val in where.items():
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


def close(a: float, b: float) -> bool:
    return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-9)


def _top(score: pd.Series, target) -> tuple[bool, list]:
    """Whether ``target`` has the strictly highest score, and the keys tied with it."""
    rivals = score.drop(target)
    tied = [k for k in rivals.index if close(rivals[k], score[target])]
    return bool(score[target] > rivals.max() and not tied), tied


def _alg_means(means: pd.Series) -> str:
    return ", ".join(f"{title(k)} {fmt(v)}" for k, v in means.items())


def _extreme(d, target, metric, want_best: bool) -> tuple[str, str]:
    """Is ``target`` uniquely the best (or worst) algorithm of ``d`` by mean ``metric``?"""
    means = _means(d, "algorithm", metric)
    if target not in means or len(means) < 2:
        raise MissingData(f"need {title(target)} and another algorithm")
    score = means * METRICS[metric] * (1 if want_best else -1)  # higher score = "more extreme"
    rival = score.drop(target).idxmax()
    ok, tied = _top(score, target)
    tied = [title(k) for k in tied]
    p, note = ttest_p(
        metric_values(d[d.algorithm == target], metric),
        metric_values(d[d.algorithm == rival], metric),
    )
    word = "best" if want_best else "worst"
    ev = f"means: {_alg_means(means)}; {title(target)} vs {title(rival)}"
    ev += f" (the {word} other) p={fmt_p(p)}" + (f" [{note}]" if note else "")
    if tied:
        ev += f"; tied with {', '.join(tied)}"
    return (AGREES if ok else DISAGREES), ev


def _claim_opiga_worst_rn5(tables, metric):
    return _extreme(_select(tables, "comparison", env="rn", population=5), "opiga", metric, False)


def _claim_opiga_grows_rn(tables, metric):
    d = _select(tables, "comparison", env="rn", algorithm="opiga")
    means = _means(d, "population", metric)
    if 5 not in means or 15 not in means:
        raise MissingData("OPI-GA in RN needs populations 5 and 15")
    sign = METRICS[metric]
    grows = sign * (means[15] - means[5]) > 0 and not close(means[15], means[5])
    p, note = ttest_p(
        metric_values(d[d.population == 5], metric), metric_values(d[d.population == 15], metric)
    )
    steps = np.diff(sign * means.to_numpy())
    monotone = bool(np.all(steps > 0))
    vals = metric_values(d, metric)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rho = stats.spearmanr(d["population"], vals).statistic if np.ptp(vals) > 0 else math.nan
    ev = ", ".join(f"pop {k}: {fmt(v)}" for k, v in means.items())
    ev += f"; 5 vs 15 p={fmt_p(p)}" + (f" [{note}]" if note else "")
    ev += f"; Spearman rho={fmt(rho)}; {'monotone' if monotone else 'not monotone'}"
    if metric == "collected":
        per_robot = (d["collected"] / d["population"]).groupby(d["population"]).mean()
        ev += "; per robot: " + ", ".join(f"pop {k}: {fmt(v)}" for k, v in per_robot.items())
    return (AGREES if grows else DISAGREES), ev


def _claim_levy_best_rn(tables, metric):
    d = _select(tables, "comparison", env="rn")
    verdict, ev = _extreme(d, "levy", metric, True)
    sign = METRICS[metric]
    per_pop = []
    for pop, g in d.groupby("population"):
        m = _means(g, "algorithm", metric) * sign
        per_pop.append(f"pop {pop}: {title(m.idxmax())}")
    return verdict, f"pooled over populations, {ev}; best per population: {', '.join(per_pop)}"


def _claim_opiga_like_las_pl(tables, metric):
    d = _select(tables, "comparison", env="pl")
    parts, ok, undefined = [], True, False
    for pop, g in d.groupby("population"):
        a = metric_values(g[g.algorithm == "opiga"], metric)
        b = metric_values(g[g.algorithm == "las"], metric)
        if a.size == 0 or b.size == 0:
            continue
        p, note = ttest_p(a, b)
        undefined |= not math.isfinite(p)
        ok &= math.isfinite(p) and p > ALPHA
        parts.append(
            f"pop {pop}: {fmt(a.mean())} vs {fmt(b.mean())}, p={fmt_p(p)}"
            + (f" [{note}]" if note else "")
        )
    if not parts or undefined:
        raise MissingData("PL needs OPI-GA and LAS with >= 2 trials at a population")
    return (AGREES if ok else DISAGREES), f"OPI-GA vs LAS (agrees if every p > {ALPHA}): " + (
        "; ".join(parts)
    )


def _claim_opiga_best_urban15(tables, metric):
    d = _select(tables, "comparison", env="urban", population=15)
    return _extreme(d, "opiga", metric, True)


def _seed_change(tables, metric):
    """Per algorithm (mean at seed 15, mean at seed 11, signed improvement, p) in RN."""
    d = _select(tables, "generalization", env="rn")
    out = {}
    for alg, g in d.groupby("algorithm"):
        a = metric_values(g[g.env_seed == 11], metric)
        b = metric_values(g[g.env_seed == 15], metric)
        if a.size and b.size:
            out[alg] = (b.mean(), a.mean(), METRICS[metric] * (b.mean() - a.mean()), ttest_p(a, b))
    if not out:
        raise MissingData("RN generalization needs seeds 11 and 15")
    return out


def _seed_text(change) -> str:
    return "; ".join(
        f"{title(k)} {fmt(m11)} -> {fmt(m15)} (p={fmt_p(p)})"
        for k, (m15, m11, _, (p, _n)) in change.items()
    )


def _claim_las_improves_most(tables, metric):
    change = _seed_change(tables, metric)
    if "las" not in change or len(change) < 2:
        raise MissingData("need LAS and another algorithm at seeds 11 and 15")
    gain = pd.Series({k: v[2] for k, v in change.items()})
    ok, tied = _top(gain, "las")
    top = title(gain.idxmax())
    ev = f"RN seed 11 -> 15: {_seed_text(change)}; most: {top}"
    if tied:
        ev += f"; LAS tied with {', '.join(title(k) for k in tied)}"
    return (AGREES if ok else DISAGREES), ev


def _claim_all_improve(tables, metric):
    change = _seed_change(tables, metric)
    worse = [title(k) for k, v in change.items() if v[2] <= 0 or close(v[0], v[1])]
    ev = f"RN seed 11 -> 15: {_seed_text(change)}"
    if worse:
        ev += f"; not improved: {', '.join(worse)}"
    return (DISAGREES if worse else AGREES), ev


def learning_claim(env):
    def claim(tables, metric):
        d = _select(tables, "learning-time", env=env)
        table = learning_time_table(d, env)
        choice = PAPER_CHOICE_S[env]
        times = table["learning_time_s"].tolist()
        if choice not in times:
            raise MissingData(
                f"{choice:g} s not among the tested times {[f'{t:g}' for t in times]}"
            )
        col = "mean" if metric == "collected" else "mean_time_to_half_s"
        score = pd.Series(table[col].to_numpy(), index=times) * METRICS[metric]
        best = float(score.index[np.argmax(score.to_numpy())])  # first: ties go to the smaller
        ok, tied = _top(score, choice)
        vals = {lt: metric_values(g, metric) for lt, g in d.groupby("learning_time_s")}
        p, note = ttest_p(vals[choice], vals[best])
        at = dict(zip(times, table[col], strict=True))
        ev = f"best {best:g} s (mean {fmt(at[best])}); {choice:g} s mean {fmt(at[choice])}"
        if best != choice:
            ev += f", p vs best={fmt_p(p)}" + (f" [{note}]" if note else "")
        if tied:
            ev += f"; {choice:g} s tied with {', '.join(f'{t:g} s' for t in tied)}"
        return (AGREES if ok else DISAGREES), ev

    return claim


COMPARISON_CLAIMS = (
    ("RN: OPI-GA is the worst algorithm at population 5", _claim_opiga_worst_rn5),
    ("RN: OPI-GA improves with population (5 -> 15)", _claim_opiga_grows_rn),
    ("RN: Levy is the best algorithm", _claim_levy_best_rn),
    ("PL: OPI-GA is close to LAS (no significant difference)", _claim_opiga_like_las_pl),
    ("Urban: OPI-GA is the best algorithm at population 15", _claim_opiga_best_urban15),
)
GENERALIZATION_CLAIMS = (
    ("Generalization (RN): LAS improves the most from seed 11 to 15", _claim_las_improves_most),
    ("Generalization (RN): every algorithm improves from seed 11 to 15", _claim_all_improve),
)


def agreement(tables: dict[str, pd.DataFrame], claims) -> pd.DataFrame:
    """Verdict on each of the paper's findings, per metric.

    Verdicts follow the direction of the means (for "best"/"worst" the algorithm must be strictly
    ahead of every other; ties disagree); p-values in the evidence give the strength. The PL claim
    is the exception: it agrees when no population shows a significant OPI-GA/LAS difference.

    Args:
        tables: experiment name -> its trials table (missing experiments may be left out).
        claims: ``(claim, check)`` pairs, as the experiments declare them
            (`opiga_ti.experiments.all_claims`).

    Returns:
        DataFrame with columns ``claim``, ``metric``, ``verdict`` (``agrees``, ``disagrees`` or
        ``not tested (missing data)``) and ``evidence``; one row per claim and metric.
    """
    rows = []
    for claim, check in claims:
        for metric in METRICS:
            try:
                verdict, evidence = check(tables, metric)
            except MissingData as e:
                verdict, evidence = NOT_TESTED, str(e)
            rows.append(
                {"claim": claim, "metric": metric, "verdict": verdict, "evidence": evidence}
            )
    return pd.DataFrame(rows, columns=["claim", "metric", "verdict", "evidence"])


def _vs_extreme(d, target, metric, want_best: bool) -> tuple[np.ndarray, np.ndarray, str]:
    """The target's values and those of the best (or worst) other algorithm by mean."""
    means = _means(d, "algorithm", metric).drop(target)
    rival = means.idxmax() if want_best == (METRICS[metric] > 0) else means.idxmin()
    a = metric_values(d[d.algorithm == target], metric)
    return a, metric_values(d[d.algorithm == rival], metric), rival


def claim_effects(comparison: pd.DataFrame, metric: str = "collected") -> pd.DataFrame:
    """The size of each comparison-grid claim (`COMPARISON_CLAIMS`) as a difference
    of means with its 95 % Welch interval, and whether the interval supports it.

    Effects, in `metric` units: OPI-GA minus the worst other (RN, 5 robots; holds when
    below 0); OPI-GA at 15 minus at 5 robots (RN; above 0); Levy minus the best other (RN,
    every population; above 0); OPI-GA minus LAS (PL, every population; holds when the
    interval holds 0); OPI-GA minus the best other (Urban, 15 robots; above 0). The rival
    is picked by its mean, so its interval is conditional on that pick.

    Returns:
        One row per claim: claim, effect, lo, hi, rival, holds ("holds", "fails" or
        "inconclusive"; the PL claim is "holds" or "fails").
    """
    sign = METRICS[metric]
    rn, pl, urban = (comparison[comparison.env == e] for e in ("rn", "pl", "urban"))
    rows = []

    def add(k, a, b, rival, want):
        effect, lo, hi = diff_ci(a, b)
        if want == 0:
            holds = "holds" if lo <= 0 <= hi else "fails"
        elif not math.isfinite(lo):
            holds = "inconclusive"
        else:
            lo_s, hi_s = sorted((want * sign * lo, want * sign * hi))
            holds = "holds" if lo_s > 0 else "fails" if hi_s < 0 else "inconclusive"
        rows.append(
            dict(
                claim=COMPARISON_CLAIMS[k][0], effect=effect, lo=lo, hi=hi, rival=rival, holds=holds
            )
        )

    try:
        add(0, *_vs_extreme(rn[rn.population == 5], "opiga", metric, False), -1)
        o = rn[rn.algorithm == "opiga"]
        by_pop = [metric_values(o[o.population == n], metric) for n in (15, 5)]
        add(1, *by_pop, "OPI-GA at 5", +1)
        add(2, *_vs_extreme(rn, "levy", metric, True), +1)
        las = [metric_values(pl[pl.algorithm == a], metric) for a in ("opiga", "las")]
        add(3, *las, "las", 0)
        add(4, *_vs_extreme(urban[urban.population == 15], "opiga", metric, True), +1)
    except (KeyError, ValueError) as e:  # an algorithm, environment or population missing
        raise MissingData(f"the comparison grid lacks what a claim needs ({e})") from None
    return pd.DataFrame(rows)


def sensitivity_effects(trials: pd.DataFrame, metric: str = "collected") -> pd.DataFrame:
    """`claim_effects` at every recognition rate of a `sensitivity` run (column
    `recognition_per_s` added), rates from the highest down."""
    parts = []
    for rate, g in sorted(trials.groupby("recognition_per_s"), key=lambda kv: -kv[0]):
        parts.append(claim_effects(g, metric).assign(recognition_per_s=rate))
    return pd.concat(parts, ignore_index=True)
