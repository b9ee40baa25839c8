"""The paper's learning-time, behaviour and encounter findings (sections 3.3 and 5, Tables
2-4, Figs. 9 and 11-13), each a check that returns a `verdicts.ClaimResult`.

- learning time: an omnibus test over the tested times (one-way ANOVA, Kruskal-Wallis in
  the evidence), then the selected time against the best other with a selection-aware
  (max-t) interval on the log ratio;
- strategy PMFs: a share with its Wilson interval and the score test it inverts;
- gene convergence: an equivalence (one-sided) test of the across-robot spread against a
  stated margin;
- encounters: Spearman's rho of the metric and the fitter encounters, minus the same for
  a control in which fitness is shuffled across robots, with a bootstrap interval.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from scipy import stats

from .comparison_claims import pick_extreme
from .intervals import log_contrasts, omnibus, selection_aware
from .stats import ALPHA, METRICS, learning_time_table, spearman_ci, spearman_rows, wilson_interval
from .verdicts import (
    AGREES,
    DISAGREES,
    FAILS,
    HOLDS,
    INCONCLUSIVE,
    ClaimResult,
    MissingData,
    all_of,
    all_of_p,
    ci_text,
    fmt,
    fmt_p,
    generations_key,
    judge,
    last_generation,
    observed,
    select,
    top,
    trial_keys,
)

PAPER_CHOICE_S = {"rn": 20.0, "pl": 30.0, "urban": 50.0}  # the learning times the paper selected
PREFERENTIAL_P = 0.6  # a PMF whose largest probability is at least this is "preferential"
EVEN_TOLERANCE = 0.1  # a PMF with every probability within this of 1/3 is "even"
BEHAVIOUR_SHARE = 0.8  # the share of robots with a preferential or even PMF the claim asks for
CONVERGENCE_MARGIN = 0.5
"""Genes "converge" when their across-robot spread in the last third of the generations is
under this fraction of the first generation's (the spread at least halved)."""
CONVERGENCE_MARGINS = (0.25, 0.5, 0.75)  # the convergence test is shown at each of these too
BOOTSTRAP = 2000  # resamples of the trials for the encounters claim's interval
BOOTSTRAP_SEED = 20261222


def learning_claim(env):
    """Section 3.3: the learning time the paper selected (RN 20 s, PL 30 s, Urban 50 s)
    "had the largest mean of objects collected". First an omnibus test (one-way ANOVA)
    of equal means over the tested times; then the effect: log(the selected time's mean /
    the best other time's), with a max-t simultaneous interval over its contrasts with
    every other time (selection-aware). Holds when the omnibus test rejects at 0.05 and
    the interval lies above 0 (below for time to half); fails when the interval lies on
    the other side; else inconclusive. p: the larger of the two tests' when it holds, the
    interval's when it fails. The table's p-values are the paper's Student t-tests."""

    def claim(tables, metric):
        d = select(tables, "learning-time", env=env)
        table = learning_time_table(d, env)
        choice = PAPER_CHOICE_S[env]
        times = table["learning_time_s"].tolist()
        if choice not in times:
            raise MissingData(
                f"{choice:g} s not among the tested times {[f'{t:g}' for t in times]}"
            )
        if len(times) < 2:
            raise MissingData("need another learning time to compare with")
        vals = {lt: observed(g, metric) for lt, g in d.groupby("learning_time_s")}
        side = METRICS[metric]
        score = pd.Series({lt: v.mean() for lt, v in vals.items()}) * side
        best = float(score.idxmax())
        ok, tied = top(score, choice)
        others = [t for t in vals if t != choice]
        other = float(score.drop(choice).idxmax())
        c = log_contrasts(vals[choice], [vals[t] for t in others])
        effect, lo, hi, p_sel = selection_aware(c, pick_extreme(side))[:4] if c else (math.nan,) * 4
        p_f, p_kw = omnibus(vals.values())
        holds = judge(lo, hi, side)
        if holds == HOLDS and not p_f < ALPHA:
            holds = INCONCLUSIVE
        p = p_sel if holds == FAILS else max(p_sel, p_f)
        ev = f"omnibus: ANOVA p={fmt_p(p_f)}, Kruskal-Wallis p={fmt_p(p_kw)} over "
        ev += f"{len(vals)} times; best {best:g} s (mean {fmt(score[best] * side)}); "
        ev += f"{choice:g} s mean {fmt(score[choice] * side)}"
        if tied:
            ev += f"; {choice:g} s tied with {', '.join(f'{t:g} s' for t in tied)}"
        ev += f"; log({choice:g} s / {other:g} s, the best other) {ci_text(effect, lo, hi)} "
        ev += f"(max-t 95 %, selection-aware), p={fmt_p(p_sel)}"
        return ClaimResult(
            AGREES if ok else DISAGREES,
            ev,
            effect,
            lo,
            hi,
            holds,
            f"{other:g} s",
            p,
            side,
            scale="log ratio",
        )

    claim.__doc__ = learning_claim.__doc__
    return claim


def pmf_kinds(g: pd.DataFrame) -> pd.Series:
    """Each generations row's strategy PMF as "preferential" (largest probability >=
    `PREFERENTIAL_P`), "even" (every probability within `EVEN_TOLERANCE` of 1/3) or
    "mixed"."""
    p = g[["pmf_forward", "pmf_circular", "pmf_correlated"]].to_numpy(float)
    p = p / p.sum(axis=1, keepdims=True)
    kind = np.where(p.max(axis=1) >= PREFERENTIAL_P, "preferential", "mixed")
    kind = np.where(np.abs(p - 1 / 3).max(axis=1) <= EVEN_TOLERANCE, "even", kind)
    return pd.Series(kind, index=g.index)


def score_test_p(k: int, n: int, p0: float) -> float:
    """Two-sided p of the score test of a binomial share k / n = p0 (the test the Wilson
    interval inverts: the interval excludes p0 exactly when p < 0.05)."""
    if n <= 0 or not 0 < p0 < 1:
        return math.nan
    z = (k / n - p0) / math.sqrt(p0 * (1 - p0) / n)
    return float(2 * stats.norm.sf(abs(z)))


def _claim_pmf_shapes(tables, metric):
    """Fig. 9 (section 5): "agents either have one search strategy which is chosen
    preferentially or an equi-partitioned distribution". Measure: at each behaviour trial's
    last generation, the share of robots (all trials and populations pooled) whose strategy
    PMF is preferential (largest probability >= 0.6) or even (every probability within
    0.1 of 1/3), with its Wilson 95 % interval (robots counted as independent, which
    understates the interval when robots of a trial are alike). Holds when the interval
    lies above `BEHAVIOUR_SHARE` (0.8), fails when below, else inconclusive; the verdict
    agrees when the share is at least 0.8. Does not depend on the metric."""
    g = select(tables, generations_key("behaviour"))
    if "pmf_forward" not in g or "generation" not in g:
        raise MissingData("behaviour generations have no strategy PMF columns")
    last = last_generation(g)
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
    top_kinds = pd.Series(names[(kinds == "preferential").to_numpy()]).value_counts()
    if not top_kinds.empty:
        ev += " (preferred: " + ", ".join(f"{s} {c}" for s, c in top_kinds.items()) + ")"
    ev += f"; preferential or even {share:.2f} [{lo:.2f}, {hi:.2f}] (Wilson 95 %), "
    ev += f"threshold {BEHAVIOUR_SHARE:g}; metric-independent"
    holds = judge(lo - BEHAVIOUR_SHARE, hi - BEHAVIOUR_SHARE, +1)
    ok = share >= BEHAVIOUR_SHARE
    p = score_test_p(k, n, BEHAVIOUR_SHARE)
    return ClaimResult(
        AGREES if ok else DISAGREES,
        ev,
        share,
        lo,
        hi,
        holds,
        "",
        p,
        1,
        BEHAVIOUR_SHARE,
        scale="share",
    )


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
    return _per_trial_spread(g, "change")


def gene_relative_spread(g: pd.DataFrame) -> pd.DataFrame:
    """Per trial and gene, s_last / s_0: the across-robot standard deviation (ddof=1)
    averaged over the last third of the generations (index >= 2 G / 3), over that of the
    first generation (1: unchanged, 0: every robot on one value; NaN when s_0 is 0).

    Returns:
        One row per trial with G >= 3, one column per ``gene_*`` column of `g`.
    """
    return _per_trial_spread(g, "ratio")


def _per_trial_spread(g: pd.DataFrame, kind: str) -> pd.DataFrame:
    genes = [c for c in g.columns if c.startswith("gene_")]
    rows = []
    for _, t in g.groupby(trial_keys(g), dropna=False):
        n_gen = int(t["generation"].max()) + 1
        if n_gen < 3:
            continue
        sd = t.groupby("generation")[genes].std(ddof=1)
        last = sd[sd.index >= 2 * n_gen / 3].mean()
        if kind == "ratio":
            rows.append(last / sd.iloc[0].replace(0.0, np.nan))
            continue
        first = sd[sd.index < n_gen / 3].mean()
        total = (first + last).replace(0.0, np.nan)
        rows.append(((last - first) / total).fillna(0.0))
    return pd.DataFrame(rows, columns=genes)


def convergence_test(v, margin: float):
    """One-sided t-test over trials of "mean relative spread < margin" at alpha 0.05.

    Returns:
        ``(mean, lo90, hi90, holds, p)``: holds when the 90 % interval lies below the
        margin, fails when above; p of the one-sided test of the side it reads.
    """
    v = np.asarray(v, float)
    v = v[np.isfinite(v)]
    m = float(v.mean()) if v.size else math.nan
    if v.size < 2:
        return m, math.nan, math.nan, INCONCLUSIVE, math.nan
    se = float(v.std(ddof=1) / math.sqrt(v.size))
    if se == 0:
        holds = judge(margin - m, margin - m, +1)
        return m, m, m, holds, (1.0 if holds == INCONCLUSIVE else 0.0)
    half = float(stats.t.ppf(0.95, v.size - 1)) * se
    holds = judge(m - half - margin, m + half - margin, -1)
    t = (m - margin) / se
    p = stats.t.sf(t, v.size - 1) if holds == FAILS else stats.t.cdf(t, v.size - 1)
    return m, m - half, m + half, holds, float(p)


def _claim_genes_stabilise(tables, metric):
    """Fig. 9 (section 5): "The parameters also appear to stabilize towards similar
    corresponding values as the agents continue to explore the environment" (and section
    3.4: variability "flattens towards generally the same value"), as an equivalence test.
    Measure: per gene, the trials' mean `gene_relative_spread` (the across-robot spread in
    the last third of the generations over that of the first generation), with a 90 %
    t-interval over trials (a one-sided test at 0.05). Margin `CONVERGENCE_MARGIN` (0.5:
    the spread at least halved). Holds when every gene's interval lies below the margin,
    fails when one lies above; effect, lo, hi are those of a failing gene if any, else
    of the gene least sure to converge. The evidence gives the outcome at every margin of
    `CONVERGENCE_MARGINS` and the older spread change (`gene_spread_change`). Does not
    depend on the metric."""
    g = select(tables, generations_key("behaviour"))
    ratio = gene_relative_spread(g)
    if len(ratio) < 2 or ratio.shape[1] == 0:
        raise MissingData("need >= 2 behaviour trials with >= 3 generations and gene columns")
    tests = {gene: convergence_test(ratio[gene], CONVERGENCE_MARGIN) for gene in ratio.columns}
    failing = [k for k, t in tests.items() if t[3] == FAILS]
    shown = failing[0] if failing else max(tests, key=lambda k: tests[k][2])
    effect, lo, hi, _h, _p = tests[shown]
    holds = all_of(t[3] for t in tests.values())
    p = all_of_p((t[3], t[4]) for t in tests.values())
    ok = all(t[0] < CONVERGENCE_MARGIN for t in tests.values())
    change = gene_spread_change(g).mean()
    ev = f"across-robot spread, last third over first generation ({len(ratio)} trials): "
    ev += ", ".join(f"{k.removeprefix('gene_')} {ci_text(*t[:3])}" for k, t in tests.items())
    ev += f" (t 90 %); margin {CONVERGENCE_MARGIN:g}; by margin: " + ", ".join(
        f"{m:g}: {all_of(convergence_test(ratio[k], m)[3] for k in ratio.columns)}"
        for m in CONVERGENCE_MARGINS
    )
    ev += "; spread change last vs first third: "
    ev += ", ".join(f"{k.removeprefix('gene_')} {v:+.2f}" for k, v in change.items())
    ev += "; metric-independent"
    return ClaimResult(
        AGREES if ok else DISAGREES,
        ev,
        effect,
        lo,
        hi,
        holds,
        shown,
        p,
        -1,
        CONVERGENCE_MARGIN,
        scale="relative spread (90 %)",
    )


def shuffled_fitter_encounters(g: pd.DataFrame) -> pd.Series:
    """Per robot-generation, the fitter encounters expected if fitness were shuffled across
    the robots of its trial and generation: encounters x q, q the share of ordered pairs
    (a, b), a != b, of that trial's robots with fitness(b) > fitness(a) (the chance that a
    random other robot is fitter than a random robot). The control keeps how often robots
    meet and how fitness varies, and breaks who meets whom."""
    keys = [*trial_keys(g), "generation"]

    def share(f: pd.Series) -> float:
        v = f.to_numpy(float)
        n = v.size
        if n < 2:
            return 0.0
        return float((v[None, :] > v[:, None]).sum() / (n * (n - 1)))

    q = g.groupby(keys, dropna=False)["fitness"].transform(share)
    return g["encounters"] * q


def _claim_encounters_go_with_collection(tables, metric):
    """Figs. 11-13 (section 5, 1.4 m arena, RN, 15 robots): "for certain trials that
    performed well, the number of interactions was markedly greater". Measure: across
    trials, Spearman's rho between the metric (sign-adjusted: minus the time for
    ``time_to_half_s``) and the trial's encounters with fitter robots (``encounters_fitter``
    summed over robots and generations), minus the same rho for the control
    (`shuffled_fitter_encounters` summed the same way): a fitter encounter mostly needs a
    delivery, so better trials have more of them by construction. Effect: rho - rho
    control, with a percentile bootstrap 95 % interval over trials (`BOOTSTRAP` resamples,
    a fixed seed); holds above 0, fails below; the verdict agrees when it is above 0. The
    evidence gives rho itself with its Fisher-z interval."""
    t = select(tables, "encounters")
    g = tables.get(generations_key("encounters"))
    need = {"encounters_fitter", "encounters", "fitness", "generation"}
    if g is None or g.empty or not need <= set(g.columns):
        raise MissingData("encounters needs a generations table with fitness and encounters")
    g = g.assign(_control=shuffled_fitter_encounters(g))
    keys = [k for k in trial_keys(t) if k in g]
    per = g.groupby(keys, dropna=False)[["encounters_fitter", "_control"]].sum()
    t = t.join(per, on=keys, how="inner")
    x = METRICS[metric] * observed(t, metric)
    enc, ctl = t["encounters_fitter"].to_numpy(float), t["_control"].to_numpy(float)
    rho, lo_r, hi_r, n = spearman_ci(x, enc)
    rho_c = spearman_ci(x, ctl)[0]
    if not (math.isfinite(rho) and math.isfinite(rho_c)):
        raise MissingData(f"{metric} or the encounters do not vary across the {n} trials")
    effect = rho - rho_c
    # All resamples at once: the same draws as one resample after another.
    k = np.random.default_rng(BOOTSTRAP_SEED).integers(0, n, (BOOTSTRAP, n))
    boot = spearman_rows(x[k], enc[k]) - spearman_rows(x[k], ctl[k])
    boot = boot[np.isfinite(boot)]
    lo, hi = (float(q) for q in np.quantile(boot, [0.025, 0.975]))
    p = float(min(1.0, 2 * min((boot <= 0).mean(), (boot >= 0).mean()) + 1 / (boot.size + 1)))
    holds = judge(lo, hi, +1)
    if holds == INCONCLUSIVE:
        p = max(p, ALPHA)
    ev = f"{n} trials; Spearman rho of {metric} and encounters with fitter robots "
    ev += f"{ci_text(rho, lo_r, hi_r)} (Fisher z 95 %); control (fitness shuffled across "
    ev += f"robots) rho {fmt(rho_c)}; rho minus control {ci_text(effect, lo, hi)} "
    ev += f"(bootstrap 95 %, {boot.size} resamples)"
    return ClaimResult(
        AGREES if effect > 0 else DISAGREES,
        ev,
        effect,
        lo,
        hi,
        holds,
        "control",
        p,
        1,
        scale="rho minus control",
    )


BEHAVIOUR_CLAIMS = (
    ("Behaviour (Fig. 9): strategy PMFs are preferential or even", _claim_pmf_shapes),
    ("Behaviour (Fig. 9): genes converge across robots", _claim_genes_stabilise),
)
ENCOUNTER_CLAIMS = (
    (
        "Encounters (Figs. 11-13): better trials have more fitter encounters than a control",
        _claim_encounters_go_with_collection,
    ),
)
