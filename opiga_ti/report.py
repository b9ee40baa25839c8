"""Tables 2-4, the paper-agreement checks and the markdown report of a sweep run.

Pure functions on the tidy ``trials.parquet`` tables of a run (one row per trial):

- :func:`learning_time_table` rebuilds the paper's Tables 2-4 (section 3.3): per learning time the
  mean and standard deviation of objects collected and a two-sample t-test against the best one.
- :func:`agreement` checks the paper's qualitative findings (sections 3.3, 4.2, 4.3) against the
  numbers, on ``collected`` (the paper's metric) and on ``time_to_half_s`` (lower is better),
  because in this simulator ``collected`` saturates at the number of objects.
- :func:`render_report` writes ``report.md`` from what ``opiga_ti.figures`` built.

``time_to_half_s`` is NaN when a trial never delivered half of its objects; every statistic here
counts such a trial at its duration (:func:`metric_values`), a lower bound on its true value.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pandas as pd
from scipy import stats

from . import environments
from .controllers import names, title
from .environments import title as env_title

EXPERIMENTS = ("learning-time", "comparison", "generalization", "behaviour", "encounters")

METRICS = {"collected": 1, "time_to_half_s": -1}  # +1: higher is better, -1: lower is better
METRIC_TITLES = {"collected": "objects collected", "time_to_half_s": "time to half (s)"}
AGREES, DISAGREES, NOT_TESTED = "agrees", "disagrees", "not tested (missing data)"
ALPHA = 0.05

# Paper Tables 2-4, transcribed: learning time (s), mean, stdev, p-value (NaN: the "-" best row).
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
LEARNING_COLUMNS = ["learning_time_s", "n", "mean", "std", "p_value", "best", "mean_time_to_half_s"]


def metric_values(df: pd.DataFrame, metric: str) -> np.ndarray:
    """One float per trial; ``time_to_half_s`` NaN (never reached) is set to ``duration_s``."""
    v = df[metric].to_numpy(dtype=float)
    if metric == "time_to_half_s":
        v = np.where(np.isnan(v), df["duration_s"].to_numpy(dtype=float), v)
    return v


def ttest_p(a, b) -> tuple[float, str | None]:
    """Two-sample t-test (equal variances, as the paper's) p-value and a note when it is special.

    Returns:
        ``(p, note)``: ``p = 1.0`` with a note when both samples are constant and equal (scipy
        gives NaN), NaN with a note when a sample has fewer than two values.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.size < 2 or b.size < 2:
        return math.nan, "fewer than 2 trials: no t-test"
    if np.ptp(a) == 0 and np.ptp(b) == 0 and a[0] == b[0]:
        return 1.0, "both samples constant and equal: p set to 1"
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)
        p = float(stats.ttest_ind(a, b, equal_var=True).pvalue)
    return p, None if math.isfinite(p) else "t-test undefined"


def learning_time_table(trials_df: pd.DataFrame, env: str) -> pd.DataFrame:
    """Paper Table 2/3/4 for one environment from OPI-GA learning-time trials.

    Args:
        trials_df: trials table with columns ``env``, ``learning_time_s``, ``collected``,
            ``time_to_half_s``, ``duration_s`` (and ``algorithm``; only ``opiga`` rows are used).
        env: ``rn``, ``pl`` or ``urban``.

    Returns:
        One row per learning time, ascending, columns ``LEARNING_COLUMNS``: ``n`` trials, ``mean``
        and ``std`` (ddof=1) of ``collected``, ``p_value`` of :func:`ttest_p` against the best
        learning time (highest mean, ties to the smaller time; its own ``p_value`` is NaN and
        ``best`` True) and ``mean_time_to_half_s``. ``attrs["notes"]`` lists special p-values.
    """
    d = trials_df[trials_df["env"] == env]
    if "algorithm" in d:
        d = d[d["algorithm"] == "opiga"]
    rows = []
    for lt, g in d.groupby("learning_time_s", sort=True):
        v = g["collected"].to_numpy(dtype=float)
        rows.append(
            {
                "learning_time_s": float(lt),
                "n": len(v),
                "mean": v.mean(),
                "std": v.std(ddof=1) if len(v) > 1 else math.nan,
                "mean_time_to_half_s": metric_values(g, "time_to_half_s").mean(),
                "values": v,
            }
        )
    table = pd.DataFrame(rows, columns=[*LEARNING_COLUMNS, "values"])
    table.attrs["notes"] = []
    if table.empty:
        return table[LEARNING_COLUMNS]
    order = sorted(range(len(table)), key=lambda i: (-round(table["mean"][i], 12), i))
    best = order[0]
    table["best"] = [i == best for i in range(len(table))]
    p_values = []
    for i in range(len(table)):
        if i == best:
            p_values.append(math.nan)
            continue
        p, note = ttest_p(table["values"][i], table["values"][best])
        p_values.append(p)
        if note:
            table.attrs["notes"].append(f"{table['learning_time_s'][i]:g} s: {note}")
    table["p_value"] = p_values
    notes = table.attrs["notes"]
    table = table[LEARNING_COLUMNS].astype({"n": int, "best": bool})
    table.attrs["notes"] = notes
    return table


# ----------------------------------------------------------------------------- agreement checks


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


def _fmt(x: float) -> str:
    return "nan" if not math.isfinite(x) else f"{x:.2f}"


def _fmt_p(p: float) -> str:
    return "n/a" if not math.isfinite(p) else f"{p:.3g}"


def _close(a: float, b: float) -> bool:
    return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-9)


def _top(score: pd.Series, target) -> tuple[bool, list]:
    """Whether ``target`` has the strictly highest score, and the keys tied with it."""
    rivals = score.drop(target)
    tied = [k for k in rivals.index if _close(rivals[k], score[target])]
    return bool(score[target] > rivals.max() and not tied), tied


def _alg_means(means: pd.Series) -> str:
    return ", ".join(f"{title(k)} {_fmt(v)}" for k, v in means.items())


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
    ev += f" (the {word} other) p={_fmt_p(p)}" + (f" [{note}]" if note else "")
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
    grows = sign * (means[15] - means[5]) > 0 and not _close(means[15], means[5])
    p, note = ttest_p(
        metric_values(d[d.population == 5], metric), metric_values(d[d.population == 15], metric)
    )
    steps = np.diff(sign * means.to_numpy())
    monotone = bool(np.all(steps > 0))
    vals = metric_values(d, metric)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rho = stats.spearmanr(d["population"], vals).statistic if np.ptp(vals) > 0 else math.nan
    ev = ", ".join(f"pop {k}: {_fmt(v)}" for k, v in means.items())
    ev += f"; 5 vs 15 p={_fmt_p(p)}" + (f" [{note}]" if note else "")
    ev += f"; Spearman rho={_fmt(rho)}; {'monotone' if monotone else 'not monotone'}"
    if metric == "collected":
        per_robot = (d["collected"] / d["population"]).groupby(d["population"]).mean()
        ev += "; per robot: " + ", ".join(f"pop {k}: {_fmt(v)}" for k, v in per_robot.items())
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
            f"pop {pop}: {_fmt(a.mean())} vs {_fmt(b.mean())}, p={_fmt_p(p)}"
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
        f"{title(k)} {_fmt(m11)} -> {_fmt(m15)} (p={_fmt_p(p)})"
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
    worse = [title(k) for k, v in change.items() if v[2] <= 0 or _close(v[0], v[1])]
    ev = f"RN seed 11 -> 15: {_seed_text(change)}"
    if worse:
        ev += f"; not improved: {', '.join(worse)}"
    return (DISAGREES if worse else AGREES), ev


def _learning_claim(env):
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
        ev = f"best {best:g} s (mean {_fmt(at[best])}); {choice:g} s mean {_fmt(at[choice])}"
        if best != choice:
            ev += f", p vs best={_fmt_p(p)}" + (f" [{note}]" if note else "")
        if tied:
            ev += f"; {choice:g} s tied with {', '.join(f'{t:g} s' for t in tied)}"
        return (AGREES if ok else DISAGREES), ev

    return claim


CLAIMS = [
    ("RN: OPI-GA is the worst algorithm at population 5", _claim_opiga_worst_rn5),
    ("RN: OPI-GA improves with population (5 -> 15)", _claim_opiga_grows_rn),
    ("RN: Levy is the best algorithm", _claim_levy_best_rn),
    ("PL: OPI-GA is close to LAS (no significant difference)", _claim_opiga_like_las_pl),
    ("Urban: OPI-GA is the best algorithm at population 15", _claim_opiga_best_urban15),
    ("Generalization (RN): LAS improves the most from seed 11 to 15", _claim_las_improves_most),
    ("RN learning time: 20 s has the best mean", _learning_claim("rn")),
    ("PL learning time: 30 s has the best mean", _learning_claim("pl")),
    ("Urban learning time: 50 s has the best mean", _learning_claim("urban")),
    ("Generalization (RN): every algorithm improves from seed 11 to 15", _claim_all_improve),
]


def agreement(tables: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """Verdict on each of the paper's findings, per metric.

    Verdicts follow the direction of the means (for "best"/"worst" the algorithm must be strictly
    ahead of every other; ties disagree); p-values in the evidence give the strength. The PL claim
    is the exception: it agrees when no population shows a significant OPI-GA/LAS difference.

    Args:
        tables: experiment name -> its trials table (missing experiments may be left out).

    Returns:
        DataFrame with columns ``claim``, ``metric``, ``verdict`` (``agrees``, ``disagrees`` or
        ``not tested (missing data)``) and ``evidence``; one row per claim and metric.
    """
    rows = []
    for claim, check in CLAIMS:
        for metric in METRICS:
            try:
                verdict, evidence = check(tables, metric)
            except MissingData as e:
                verdict, evidence = NOT_TESTED, str(e)
            rows.append(
                {"claim": claim, "metric": metric, "verdict": verdict, "evidence": evidence}
            )
    return pd.DataFrame(rows, columns=["claim", "metric", "verdict", "evidence"])


def _diff_ci(a, b, level: float = 0.95) -> tuple[float, float, float]:
    """mean(a) - mean(b) and its Welch t-interval (NaN bounds with under 2 trials a side;
    the point itself when neither sample varies)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    diff = float(a.mean() - b.mean())
    if a.size < 2 or b.size < 2:
        return diff, math.nan, math.nan
    if np.ptp(a) == 0 and np.ptp(b) == 0:
        return diff, diff, diff
    with warnings.catch_warnings():  # one constant sample: scipy warns, the interval holds
        warnings.simplefilter("ignore", RuntimeWarning)
        ci = stats.ttest_ind(a, b, equal_var=False).confidence_interval(level)
    return diff, float(ci.low), float(ci.high)


def _vs_extreme(d, target, metric, want_best: bool) -> tuple[np.ndarray, np.ndarray, str]:
    """The target's values and those of the best (or worst) other algorithm by mean."""
    means = _means(d, "algorithm", metric).drop(target)
    rival = means.idxmax() if want_best == (METRICS[metric] > 0) else means.idxmin()
    a = metric_values(d[d.algorithm == target], metric)
    return a, metric_values(d[d.algorithm == rival], metric), rival


def claim_effects(comparison: pd.DataFrame, metric: str = "collected") -> pd.DataFrame:
    """The size of each comparison-grid claim (the first five of `CLAIMS`) as a difference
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
        effect, lo, hi = _diff_ci(a, b)
        if want == 0:
            holds = "holds" if lo <= 0 <= hi else "fails"
        elif not math.isfinite(lo):
            holds = "inconclusive"
        else:
            lo_s, hi_s = sorted((want * sign * lo, want * sign * hi))
            holds = "holds" if lo_s > 0 else "fails" if hi_s < 0 else "inconclusive"
        rows.append(dict(claim=CLAIMS[k][0], effect=effect, lo=lo, hi=hi, rival=rival, holds=holds))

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


def ordered(algorithms) -> list[str]:
    """The distinct algorithms among `algorithms`, in registry order (unknown ones last)."""
    present = list(dict.fromkeys(algorithms))
    known = [a for a in names() if a in present]
    return known + [a for a in present if a not in known]


def comparison_markdown(comparison: pd.DataFrame, metric: str = "collected") -> str:
    """Environments x populations (rows) by algorithm (columns): mean [95 % t-interval]."""
    rows = []
    for (env, n), g in comparison.groupby(["env", "population"]):
        row = {"environment": env_title(env), "robots": n}
        for alg in ordered(g.algorithm):
            v = metric_values(g[g.algorithm == alg], metric)
            if v.size >= 2:
                half = float(stats.t.ppf(0.975, v.size - 1)) * v.std(ddof=1) / math.sqrt(v.size)
                row[title(alg)] = f"{v.mean():.2f} [{v.mean() - half:.2f}, {v.mean() + half:.2f}]"
        rows.append(row)
    order = {env_title(e): k for k, e in enumerate(environments.names())}
    table = pd.DataFrame(rows).sort_values(
        ["environment", "robots"], key=lambda c: c.map(order) if c.name == "environment" else c
    )
    return md_table(table)


def sensitivity_markdown(effects: pd.DataFrame) -> str:
    """Claims x recognition rates: effect [95 % interval] and what the interval says."""
    cell = effects.assign(
        text=[
            f"{r.effect:+.2f} [{r.lo:+.2f}, {r.hi:+.2f}] {r.holds}"
            for r in effects.itertuples(index=False)
        ]
    )
    wide = cell.pivot(index="claim", columns="recognition_per_s", values="text")
    wide = wide[sorted(wide.columns, reverse=True)]
    wide = wide.reindex([c for c, _ in CLAIMS if c in wide.index])
    wide.columns = [f"{c:.3g} /s" for c in wide.columns]
    return md_table(wide.reset_index())


_SAT_TITLES = {
    "all_collected": "share with all objects collected",
    "reached_half": "share that reached half",
    "collected_share": "mean collected / objects",
    "duration_s": "duration (s)",
}


def saturation(tables: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """Per experiment: trials, share with every object delivered, share that reached half."""
    rows = []
    for name, df in tables.items():
        if df.empty:
            continue
        rows.append(
            {
                "experiment": name,
                "trials": len(df),
                "all_collected": float((df["collected"] >= df["objects"]).mean()),
                "reached_half": float(df["time_to_half_s"].notna().mean()),
                "collected_share": float((df["collected"] / df["objects"]).mean()),
                "duration_s": float(df["duration_s"].max()),
            }
        )
    return pd.DataFrame(rows)


# ----------------------------------------------------------------------------- markdown


def md_table(df: pd.DataFrame) -> str:
    """A GitHub markdown table of ``df``'s values as they print (strings are kept)."""

    def cell(v):
        if isinstance(v, float | np.floating):
            return "" if math.isnan(v) else f"{v:.3g}" if abs(v) < 1e-2 and v else f"{v:.3f}"
        return str(v).replace("|", "\\|")

    lines = ["| " + " | ".join(map(str, df.columns)) + " |", "|" + "---|" * len(df.columns)]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in df.itertuples(index=False)]
    return "\n".join(lines)


def learning_markdown(ours: pd.DataFrame, env: str) -> str:
    """Our Table 2/3/4 beside the paper's (outer join on learning time)."""
    o = ours.copy()
    o["p"] = [("-" if b else _fmt_p(p)) for b, p in zip(o["best"], o["p_value"], strict=True)]
    paper = PAPER_TABLES[env].copy()
    paper["p"] = ["-" if math.isnan(p) else f"{p:.3f}" for p in paper["p_value"]]
    m = o.merge(paper, on="learning_time_s", how="outer", suffixes=("", "_paper"))
    out = pd.DataFrame(
        {
            "learning time (s)": m["learning_time_s"].map(lambda v: f"{v:g}"),
            "n": m["n"].map(lambda v: "" if pd.isna(v) else f"{int(v)}"),
            "mean": m["mean"].map(_opt),
            "std": m["std"].map(_opt),
            "p-val": m["p"].fillna(""),
            "mean t_half (s)": m["mean_time_to_half_s"].map(_opt),
            "paper mean": m["mean_paper"].map(_opt),
            "paper std": m["std_paper"].map(lambda v: "" if pd.isna(v) else f"{v:.3f}"),
            "paper p-val": m["p_paper"].fillna(""),
        }
    )
    text = md_table(out)
    groups: dict[str, list[str]] = {}
    for note in ours.attrs.get("notes", []):
        when, what = note.split(": ", 1)
        groups.setdefault(what, []).append(when)
    for what, when in groups.items():
        text += f"\n\nNote: {what} (p-value of {', '.join(when)} against the best)."
    return text


def _opt(v) -> str:
    return "" if pd.isna(v) else f"{v:.2f}"


def _intro_rows(manifests: dict[str, dict], tables: dict[str, pd.DataFrame]) -> pd.DataFrame:
    rows = []
    for name, m in manifests.items():
        rc = m.get("resolved_config", {}) if isinstance(m, dict) else {}
        sim = rc.get("sim", {})
        df = tables.get(name)
        per_cell = ""
        if df is not None and not df.empty:
            keys = ["phase", "env", "env_seed", "algorithm", "population", "learning_time_s"]
            sizes = df.groupby(keys).size()
            per_cell = (
                f"{sizes.min()}" if sizes.min() == sizes.max() else f"{sizes.min()}-{sizes.max()}"
            )
        rows.append(
            {
                "experiment": name,
                "paper": m.get("paper", ""),
                "status": m.get("status", "?"),
                "preset": m.get("preset", rc.get("preset", "")),
                "regime": m.get("regime", ""),
                "recognition (1/s)": f"{sim.get('robot', {}).get('recognition_per_s', 1.0):.3g}",
                "headings": sim.get("robot", {}).get("headings", "continuous"),
                "trials": m.get("trials", ""),
                "trials per cell": per_cell,
                "duration (s)": sim.get("duration_s", ""),
                "git revision": m.get("git_revision", ""),
                "started": m.get("started", ""),
            }
        )
    return pd.DataFrame(rows)


def render_report(
    run_dir, manifests, tables, figures, learning, agree, skipped, sensitivity=None
) -> str:
    """The text of ``report.md``.

    Args:
        run_dir: the run directory (shown in the intro).
        manifests: experiment -> manifest dict, for every experiment with a manifest.
        tables: experiment -> trials table, complete experiments only.
        figures: list of ``(relative_path, caption)`` in order.
        learning: env -> :func:`learning_time_table` result.
        agree: :func:`agreement` result.
        skipped: experiment or figure -> reason, for what could not be built.
        sensitivity: :func:`sensitivity_effects` of a sensitivity run, or None.
    """
    out = [f"# OPI-GA reproduction report\n\nRun directory: `{run_dir}`\n"]
    if manifests:
        intro = _intro_rows(manifests, tables)
        if not intro["preset"].astype(bool).any():
            intro = intro.drop(columns="preset")
            out.append("The manifests do not record a preset name; trials and duration show it.\n")
        out.append(md_table(intro) + "\n")
    sat = saturation(tables)
    if not sat.empty:
        all_share = (sat["all_collected"] * sat["trials"]).sum() / sat["trials"].sum()
        per = ", ".join(
            f"{r.experiment} {100 * r.all_collected:.0f} %" for r in sat.itertuples(index=False)
        )
        found = (
            f"In {100 * all_share:.1f} % of all {int(sat['trials'].sum())} trials every object "
            f"was delivered to the nest before the trial ended ({per}); the paper's Webots robots "
            "delivered about 2 of 20 objects in 600 s. "
        )
        if all_share >= 0.5:
            found += (
                "`collected` (the paper's metric) therefore saturates and hardly separates "
                "algorithms; every comparison also shows `time_to_half_s`, the time until half "
                "of the objects were delivered (lower is better; a trial that never got there "
                "is counted at its duration)."
            )
        else:
            found += (
                "`collected` (the paper's metric) does not saturate here and is the verdict to "
                "read; `time_to_half_s` is shown too (a trial that never delivered half of its "
                "objects is counted at its duration, so it ties where few do)."
            )
        out.append(
            "## Saturation of the paper's metric\n\n"
            + found
            + "\n\n"
            + md_table(sat.rename(columns=_SAT_TITLES))
            + "\n"
        )
    if skipped:
        out.append("## Not built\n")
        out += [f"- **{k}**: {v}" for k, v in skipped.items()]
        out.append("")
    out.append("## Figures\n")
    for path, caption in figures:
        out.append(f"![{path}]({path})\n\n*{caption}*\n")
    if learning:
        out.append("## Tables 2-4: OPI-GA learning time (ours beside the paper's)\n")
        out.append(
            "Mean and std (ddof=1) of objects collected; p-value of a two-sample t-test (equal "
            "variances) against the best learning time (highest mean, '-'); paper columns "
            "transcribed from its Tables 2-4.\n"
        )
        for env, table in learning.items():
            number = environments.get(env).paper_table
            out.append(f"### {env_title(env)} (paper Table {number})\n")
            out.append(learning_markdown(table, env) + "\n")
    if "comparison" in tables:
        out.append("## Comparison: each algorithm's mean with its 95 % interval\n")
        out.append(
            "Objects collected per trial (mean [95 % t-interval]) in the comparison experiment, "
            "so one sees whether the strategies still differ.\n"
        )
        out.append(comparison_markdown(tables["comparison"]) + "\n")
    out.append("## Agreement with the paper's findings\n")
    out.append(
        "Verdicts follow the direction of the means ('best'/'worst' must be strictly ahead of "
        f"every other algorithm; ties disagree); p-values are two-sample t-tests. The PL claim "
        f"agrees when no population has p <= {ALPHA}. `time_to_half_s` comparisons are inverted "
        "(lower is better).\n"
    )
    wide = agree.pivot(index="claim", columns="metric", values="verdict")
    wide = wide.reindex([c for c, _ in CLAIMS])[list(METRICS)].reset_index()
    wide.columns = ["claim", "verdict on collected", "verdict on time_to_half_s"]
    out.append(md_table(wide) + "\n")
    out.append("### Evidence\n")
    out.append(md_table(agree) + "\n")
    if sensitivity is not None and not sensitivity.empty:
        out.append("## Sensitivity: which findings depend on how often robots find things\n")
        out.append(
            "The comparison grid at each recognition rate (per s) of the `sensitivity` "
            "experiment, with the same trial seeds at every rate. Each cell: the claim's "
            "effect on objects collected (a difference of means; see `claim_effects`), its "
            "95 % Welch interval, and whether the interval lies on the claim's side of 0 "
            "(holds), on the other side (fails) or across it (inconclusive); the PL claim "
            "holds while its interval contains 0.\n"
        )
        out.append(sensitivity_markdown(sensitivity) + "\n")
    return "\n".join(out)
