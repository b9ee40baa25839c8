"""Statistics on a run's trials tables: the metrics, their values per trial (a trial that
never delivered half of its objects counts at its duration), Welch and Student t-tests,
and the paper's Tables 2-4 rebuilt (per learning time: mean, standard deviation and a
two-sample t-test against the best one), and the intervals the paper's claims are judged
by (opiga_ti.analysis.paper): Welch intervals of differences and of differences of differences,
two one-sided tests (equivalence), Wilson intervals of shares and Fisher-z intervals of
Spearman correlations."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pandas as pd
from scipy import stats

METRICS = {"collected": 1, "time_to_half_s": -1}  # +1: higher is better, -1: lower is better


METRIC_TITLES = {
    "collected": "objects collected",
    "time_to_half_s": "time to half (s)",
    "collisions": "collisions",
}


ALPHA = 0.05

# Paper Tables 2-4, transcribed: learning time (s), mean, stdev, p-value (NaN: the "-" best row).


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


def diff_ci(a, b, level: float = 0.95) -> tuple[float, float, float]:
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


def welch_combination(samples, weights, level: float = 0.95):
    """A linear combination of sample means and its Welch-Satterthwaite t-interval.

    effect = sum_i w_i mean(x_i); its variance sum_i w_i^2 s_i^2 / n_i (s_i: ddof=1; the
    samples independent); degrees of freedom (sum_i v_i)^2 / sum_i v_i^2 / (n_i - 1) with
    v_i = w_i^2 s_i^2 / n_i. Two samples with weights (1, -1) give `diff_ci`'s Welch
    interval; (1, -1, -1, 1) a difference of differences.

    Args:
        samples: sequence of 1-D arrays (one value per trial).
        weights: one float per sample.
        level: the interval's coverage.

    Returns:
        ``(effect, lo, hi, se, df)``: NaN bounds, se and df when a sample has under 2
        values; ``lo = hi = effect``, se 0 and df inf when no sample varies.
    """
    xs = [np.asarray(x, float) for x in samples]
    w = np.asarray(weights, float)
    effect = float(sum(wi * x.mean() for wi, x in zip(w, xs, strict=True)))
    if any(x.size < 2 for x in xs):
        return effect, math.nan, math.nan, math.nan, math.nan
    v = np.array([wi * wi * x.var(ddof=1) / x.size for wi, x in zip(w, xs, strict=True)])
    var = float(v.sum())
    if var == 0.0:
        return effect, effect, effect, 0.0, math.inf
    df = var**2 / float(sum(vi * vi / (x.size - 1) for vi, x in zip(v, xs, strict=True)))
    half = float(stats.t.ppf(0.5 + level / 2, df)) * math.sqrt(var)
    return effect, effect - half, effect + half, math.sqrt(var), df


def tost(effect: float, se: float, df: float, margin: float) -> tuple[float, float, float]:
    """Two one-sided t-tests of ``-margin < true effect < margin`` (equivalence).

    Returns:
        ``(p, lo90, hi90)``: the larger of the two one-sided p-values (equivalence is shown
        at level alpha when p < alpha) and the 90 % interval (the one TOST at 0.05 reads:
        p < 0.05 exactly when it lies inside (-margin, margin)). With se 0 the p-value is 0
        inside the margin and 1 outside; NaN with NaN se.
    """
    if not math.isfinite(se):
        return math.nan, math.nan, math.nan
    if se == 0.0:
        return (0.0 if abs(effect) < margin else 1.0), effect, effect
    p_low = float(stats.t.sf((effect + margin) / se, df))  # H0: effect <= -margin
    p_high = float(stats.t.cdf((effect - margin) / se, df))  # H0: effect >= margin
    half = float(stats.t.ppf(0.95, df)) * se
    return max(p_low, p_high), effect - half, effect + half


def wilson_interval(k: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion k / n (NaN for n = 0)."""
    if n <= 0:
        return math.nan, math.nan
    z = float(stats.norm.ppf(0.5 + level / 2))
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)


def spearman_rows(x, y) -> np.ndarray:
    """Spearman's rho of each row of x with the same row of y, (B, n) arrays: (B,) rho,
    NaN for a row where x or y is constant (`spearman_ci`'s rho for every row at once,
    the same to rounding)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    rx, ry = stats.rankdata(x, axis=1), stats.rankdata(y, axis=1)
    dx = rx - rx.mean(axis=1, keepdims=True)
    dy = ry - ry.mean(axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        rho = (dx * dy).sum(axis=1) / np.sqrt((dx * dx).sum(axis=1) * (dy * dy).sum(axis=1))
    constant = (np.ptp(x, axis=1) == 0) | (np.ptp(y, axis=1) == 0) | (x.shape[1] < 2)
    return np.where(constant, np.nan, np.clip(rho, -1.0, 1.0))


def spearman_ci(x, y, level: float = 0.95) -> tuple[float, float, float, int]:
    """Spearman's rho of x and y with a Fisher-z interval.

    rho is the Pearson correlation of the ranks (average ranks for ties); the interval is
    tanh(atanh(rho) +- z / sqrt(n - 3)), the Fisher interval of a Pearson correlation applied
    to the ranks (scipy's ``pearsonr(ranks).confidence_interval()``). It is slightly narrow
    for Spearman's rho (Bonett and Wright's variance is (1 + rho^2 / 2) / (n - 3)).

    Returns:
        ``(rho, lo, hi, n)``: NaN rho when x or y is constant; NaN bounds for n < 4;
        lo = hi = rho when |rho| = 1.
    """
    x, y = np.asarray(x, float), np.asarray(y, float)
    n = int(x.size)
    if n < 2 or np.ptp(x) == 0 or np.ptp(y) == 0:
        return math.nan, math.nan, math.nan, n
    rho = float(np.corrcoef(stats.rankdata(x), stats.rankdata(y))[0, 1])
    if n < 4:
        return rho, math.nan, math.nan, n
    if abs(rho) >= 1.0:
        return rho, rho, rho, n
    z = float(stats.norm.ppf(0.5 + level / 2)) / math.sqrt(n - 3)
    return rho, math.tanh(math.atanh(rho) - z), math.tanh(math.atanh(rho) + z), n
