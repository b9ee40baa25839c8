"""OPI-GA's learning channels measured from a generations table (one row per trial, robot
and generation end; opiga_ti.controllers.opiga), per robot-generation and summed up.

Per row (`with_mechanisms`):
- ``met_fitter``: the robot met a robot fitter than itself this generation
  (``encounters_fitter`` > 0);
- ``has_mate``: it adopted a mate (``mate`` >= 0; -1 means it crossed with itself);
- ``pmf_entropy_bits``: the entropy of its strategy PMF, -sum p log2 p (0: one strategy,
  log2 3 = 1.585: even);
- ``gene_<g>_parent``: the gene's value at the robot's previous generation end (NaN at
  its first), so that the parent-child correlation can be read per generation.

Summaries: `mate_share` (the share of robot-generations with a mate and with a fitter
encounter, per experiment, environment and population) and `parent_child_correlation`
(the across-robot Pearson correlation of each gene between consecutive generations, per
generation, averaged over trials).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..world import environments
from .verdicts import trial_keys

PMF_COLUMNS = ["pmf_forward", "pmf_circular", "pmf_correlated"]


def with_mechanisms(g: pd.DataFrame) -> pd.DataFrame:
    """`g` with the columns of the module docstring (each only where its inputs are)."""
    out = g.copy()
    if "encounters_fitter" in out:
        out["met_fitter"] = out["encounters_fitter"] > 0
    if "mate" in out:
        out["has_mate"] = out["mate"] >= 0
    if set(PMF_COLUMNS) <= set(out.columns):
        p = out[PMF_COLUMNS].to_numpy(float)
        p = p / p.sum(axis=1, keepdims=True)
        with np.errstate(divide="ignore", invalid="ignore"):
            out["pmf_entropy_bits"] = -np.where(p > 0, p * np.log2(p), 0.0).sum(axis=1)
    genes = [c for c in out.columns if c.startswith("gene_") and not c.endswith("_parent")]
    if genes and "robot" in out and "generation" in out:
        keys = [*trial_keys(out), "robot"]
        out = out.sort_values([*keys, "generation"])
        shifted = out.groupby(keys, dropna=False)[genes].shift(1)
        for gene in genes:
            out[f"{gene}_parent"] = shifted[gene]
        out = out.sort_index()
    return out


MATE_COLUMNS = ["experiment", "env", "population", "robot_generations", "with_mate",
                "met_fitter", "mean_entropy_bits"]  # fmt: skip


def mate_share(generations: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """Per experiment, environment and population: the robot-generations, the share of them
    with a mate and with a fitter encounter, and the mean PMF entropy (bits).

    Args:
        generations: experiment name -> its generations table (OPI-GA's rows are used).
    """
    rows = []
    for name, g in generations.items():
        if g is None or g.empty or "mate" not in g:
            continue
        if "algorithm" in g:
            g = g[g["algorithm"] == "opiga"]
        m = with_mechanisms(g)
        by = [c for c in ("env", "population") if c in m]
        for key, part in m.groupby(by) if by else [((), m)]:
            key = key if isinstance(key, tuple) else (key,)
            labels = dict(zip(by, key, strict=True))
            rows.append(
                dict(
                    experiment=name,
                    env=labels.get("env", ""),
                    population=labels.get("population", np.nan),
                    robot_generations=len(part),
                    with_mate=float(part["has_mate"].mean()),
                    met_fitter=float(part["met_fitter"].mean()) if "met_fitter" in part else np.nan,
                    mean_entropy_bits=float(part["pmf_entropy_bits"].mean())
                    if "pmf_entropy_bits" in part
                    else np.nan,
                )
            )
    rank = {e: k for k, e in enumerate(environments.names())}
    table = pd.DataFrame(rows, columns=MATE_COLUMNS)
    return table.sort_values(
        ["experiment", "env", "population"],
        key=lambda c: c.map(rank) if c.name == "env" else c,
        kind="stable",
    ).reset_index(drop=True)


def parent_child_correlation(g: pd.DataFrame) -> pd.DataFrame:
    """Per gene: the across-robot Pearson correlation between each robot's gene at one
    generation end and at the next, computed within each trial and generation (robots
    with a previous generation; skipped where either side is constant), then averaged.

    Returns:
        One row per gene: ``gene``, ``mean_r`` (the mean correlation), ``n`` (the number of
        trial-generations it averages).
    """
    m = with_mechanisms(g)
    genes = [c for c in m.columns if c.startswith("gene_") and not c.endswith("_parent")]
    keys = [*trial_keys(m), "generation"]
    rows = []
    for gene in genes:
        r = _group_correlations(m.dropna(subset=[f"{gene}_parent"]), keys, f"{gene}_parent", gene)
        rows.append(dict(gene=gene, mean_r=float(r.mean()) if len(r) else np.nan, n=len(r)))
    return pd.DataFrame(rows, columns=["gene", "mean_r", "n"])


def _group_correlations(d: pd.DataFrame, keys: list, x: str, y: str) -> np.ndarray:
    """Pearson's r of columns x and y within each group of `keys` that has at least 3
    rows and neither side constant, in group order (one groupby for all groups: the
    same r as `np.corrcoef` per group, to rounding)."""
    a, b = d[x].to_numpy(float), d[y].to_numpy(float)
    groups = d.groupby(keys, dropna=False, sort=True).ngroup().to_numpy()
    n = np.bincount(groups)
    da = a - (np.bincount(groups, a) / n)[groups]
    db = b - (np.bincount(groups, b) / n)[groups]
    sab, saa, sbb = (np.bincount(groups, v) for v in (da * db, da * da, db * db))
    spread = pd.DataFrame({"g": groups, "a": a, "b": b}).groupby("g").agg(["min", "max"])
    varies_a = (spread["a", "max"] > spread["a", "min"]).to_numpy()
    varies_b = (spread["b", "max"] > spread["b", "min"]).to_numpy()
    ok = (n >= 3) & varies_a & varies_b
    with np.errstate(invalid="ignore", divide="ignore"):
        r = sab / np.sqrt(saa * sbb)
    return np.clip(r[ok], -1.0, 1.0)
