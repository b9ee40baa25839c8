"""The model-family study (`--experiment model-family`, beyond the paper): which of the
paper's claims hold in which readings of the paper, and which in none
(docs/model-family.md).

The paper leaves mechanisms open; each reading is an option (docs/model.md). The study
varies them in two stages:

- Stage 1: the detection model (`robot.detection`, ``[sweep] model_family_detections``)
  x the collision stop (`robot.collision_stop_s`, ``model_family_stops_s``): 3 x 3.
- Stage 2: in at most ``model_family_parents`` stage-1 variants where the algorithms
  separate (below), a two-level design over ``model_family_factors`` (of
  `STAGE2_FACTORS`: crossover order, energy out, fitness at zero collisions, baseline
  speed). Low level: the base config's reading; high: the model's first version's
  (`profiles/paper-per-second.toml`). Up to three factors the full 2^k factorial;
  beyond, the half fraction 2^(k-1) whose last factor is the product of the others
  (resolution IV for four: no main effect aliased with a two-factor interaction). Its
  all-low run is the parent itself.

Every variant is recalibrated: its detection knob (`regimes.KNOBS`) is fitted so that
OPI-GA in Table 2's cell (RN, 10 robots, 20 s learning time, the base's duration and
headings) collects the paper's 1.90 (`calibrate.TARGET`) on average over
``model_family_fit_trials`` trials, by Brent's method as in `opiga_ti.tools.calibrate`, with
the same fit seeds for every variant and knob value; its other two knobs are "always".
A target the bracket cannot reach takes the nearer end (``bracketed = false``). The
default variant (the base config's own readings) keeps the base's knob instead: in the
paper regime the shipped profile's, fitted by `opiga_ti.tools.calibrate` on more trials, in
the ideal regime "always"; so the default variant is the base config itself.

Where the algorithms separate: the screen runs every algorithm of ``[sweep] algorithms``
(and OPI-GA) in Table 2's cell at the variant's fitted knob on
``model_family_check_trials`` fresh trials; the algorithms separate when a one-way
ANOVA of objects collected rejects equal means at alpha 0.05 (`separation`). Of the
separating stage-1 variants, the default readings' comes first, then the smallest
p-values (stage-1 order breaks ties).

How it fits the chunk framework: the study's cells depend on the fits and the screens,
so they are made when the experiment's cells are built, in the sweep's process, before
any chunk runs. Each variant's profile (`opiga_ti.tools.calibrate`'s format plus
``[screen]``, readable by `regimes.load_profile`) is written under the run folder,
``<run>/model-family/profiles/``, and to a shared store (``[sweep]
model_family_store``, default ``runs/calibration/model-family/``), named by a hash of
everything the fit depends on; a build with the same inputs reads it back, so a
resumed, sharded or merged study never refits. Fits run only in a build made by
`opiga_ti.tools.sweep.run` (`Grid.run` set); ``--list`` and other builds read the profiles
and refuse with one line when one is missing. The cells are each variant's comparison,
generalization and encounters grids (opiga_ti.experiments.builtin) with at most
``model_family_trials`` trials per cell (the default variant: every trial of the
experiments' cells) and the variant's settings (every factor and the three knobs) as
cell settings: table columns, in the manifest, and left out of the trial seeds, so every
variant runs the same trials (common random numbers), the very trials of those
experiments. The default variant's cells are thus the experiments' own cells, and its
verdicts the agreement table's for the same sizes. Chunks then run, resume and go to
Dask like every experiment's.

Analysis: every claim is checked in every variant by `paper.agreement`, the code of the
agreement table (`variant_claims`); `family_summary` says per claim in how many variants
it holds, fails or is inconclusive on objects collected, whether it holds in some
readings or in none ("not reproducible in this model family"), and which readings decide
it; `fig_model_family` draws claims x variants, `report_section` writes the report's
section and its tables.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import sys
import time
from dataclasses import dataclass
from datetime import date
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats
from scipy.optimize import brentq

from ..analysis.model_family import (
    DEFAULT_STORE,
    EXPERIMENT,
    FACTORS,
    STAGE2_FACTORS,
    run_profiles,
    variant_name,
)
from ..analysis.paper import PAPER_STDEV, TARGET
from ..analysis.stats import ALPHA, diff_ci, metric_values
from ..config.regimes import IDEAL, PROFILES, profile_text, toml_tables
from ..config.sim import SimConfig, to_dict
from ..core.detection import BRACKETS, DETECTIONS, KNOBS
from ..core.errors import ConfigError
from ..core.values import read_toml
from ..core.version import __version__
from ..results import folder as run_folder
from .builtin import _comparison_cells, _encounter_cells, _generalization_cells
from .chunks import compute_chunk, plan_chunks
from .spec import (
    GRID_SET_KEYS,
    Cell,
    ExperimentSpec,
    Grid,
    apply_settings,
    register_experiment,
)

FIRST_VERSION = PROFILES / "paper-per-second.toml"  # the second level of stage 2
CALIBRATION_POPULATION = 10  # Table 2's cell: OPI-GA, RN, 10 robots, 20 s learning time
CALIBRATION_LEARNING_S = 20.0
FIT_XTOL = 0.01  # Brent's tolerance: on log10 of a probability or rate, in s of a dwell
CALIBRATION_BUDGET_MB = 1024.0  # a fit's batch is never split finer than this


@dataclass(frozen=True)
class Variant:
    """One reading of the paper's open mechanisms.

    Attributes:
        name: a file-safe label: "per_sighting-stop1s", or for stage 2 the parent's
            name with each factor at its high level, "...+energy_out=reset_resample".
        stage: 1 or 2.
        settings: ("section.key", value) of every entry of `FACTORS`, in that order.
        parent: the name of the stage-1 variant a stage-2 one varies, else None.
    """

    name: str
    stage: int
    settings: tuple
    parent: str | None = None

    @property
    def values(self) -> dict:
        return dict(self.settings)

    @property
    def detection(self) -> str:
        return self.values["robot.detection"]

    @property
    def knob(self) -> str:
        """The `[robot]` key its calibration fits."""
        return KNOBS[self.detection]


def base_values(base: SimConfig) -> dict:
    """Every factor's value in `base` (factor key -> value)."""
    out = {}
    for key in FACTORS:
        section, name = key.split(".")
        out[key] = getattr(getattr(base, section), name)
    return out


def check_sweep(sweep) -> None:
    """ConfigError (one line) for a `[sweep] model_family_*` value the study cannot use."""
    bad = [d for d in sweep.model_family_detections if d not in DETECTIONS]
    if bad:
        raise ConfigError(
            f"sweep.model_family_detections: unknown {bad[0]!r}; choose from {DETECTIONS}"
        )
    if any(not (math.isfinite(s) and s >= 0) for s in sweep.model_family_stops_s):
        raise ConfigError("sweep.model_family_stops_s must be seconds >= 0")
    factors = sweep.model_family_factors
    bad = [f for f in factors if f not in STAGE2_FACTORS]
    if bad or len(set(factors)) != len(factors):
        raise ConfigError(
            f"sweep.model_family_factors: distinct names from {STAGE2_FACTORS}, got {factors!r}"
        )
    if sweep.model_family_parents < 0:
        raise ConfigError(
            f"sweep.model_family_parents must be >= 0, got {sweep.model_family_parents}"
        )
    for name in ("model_family_detections", "model_family_stops_s"):
        values = getattr(sweep, name)
        if len(set(values)) != len(values):
            raise ConfigError(f"sweep.{name} must not repeat a value, got {values!r}")


def second_levels(base: dict, factors) -> dict:
    """The high level of each stage-2 factor: the model's first version's reading
    (`FIRST_VERSION`'s settings); ConfigError where it equals the base's."""
    first = read_toml(FIRST_VERSION, "profile")["settings"]
    out = {}
    for key in factors:
        section, name = key.split(".")
        value = first[section][name]
        if value == base[key]:
            raise ConfigError(
                f"sweep.model_family_factors: {key} is {value!r} in the base config and in "
                f"the first version's ({FIRST_VERSION.name}): no second level"
            )
        out[key] = float(value) if isinstance(base[key], float) else value
    return out


def two_level_design(k: int) -> list[tuple[bool, ...]]:
    """The runs of a two-level design in `k` factors (True: the high level), the all-low
    run first: the full 2^k factorial for k <= 3, else the half fraction 2^(k-1) whose
    last factor is the product of the others in +-1 coding (high exactly when an even
    number of the others is low)."""
    if k <= 3:
        return list(itertools.product((False, True), repeat=k))
    return [
        (*head, head.count(False) % 2 == 0)
        for head in itertools.product((False, True), repeat=k - 1)
    ]


def stage1_variants(g: Grid) -> list[Variant]:
    """Detection model x collision stop, the base's other readings."""
    base = base_values(g.base)
    out = []
    for detection in g.sweep.model_family_detections:
        for stop in g.sweep.model_family_stops_s:
            values = {**base, "robot.detection": detection, "robot.collision_stop_s": float(stop)}
            settings = tuple((k, values[k]) for k in FACTORS)
            out.append(Variant(variant_name(values, base), 1, settings))
    return out


def stage2_variants(parent: Variant, g: Grid) -> list[Variant]:
    """The runs of `two_level_design` over ``model_family_factors`` at `parent`'s
    detection and stop, the all-low run (the parent) left out."""
    base = base_values(g.base)
    factors = g.sweep.model_family_factors
    high = second_levels(base, factors)
    out = []
    for run in two_level_design(len(factors))[1:]:
        values = {**parent.values, **{f: high[f] for f, h in zip(factors, run, strict=True) if h}}
        settings = tuple((k, values[k]) for k in FACTORS)
        out.append(Variant(variant_name(values, base), 2, settings, parent.name))
    return out


def knob_settings(detection: str, value: float) -> tuple:
    """The three detection knobs as cell settings: `detection`'s at `value`, the other
    two at "always" (`regimes.IDEAL`)."""
    active = KNOBS[detection]
    return tuple(
        (f"robot.{k}", float(value) if k == active else float(IDEAL["robot"][k]))
        for k in KNOBS.values()
    )


def _always(variant: Variant) -> float:
    return float(IDEAL["robot"][variant.knob])


# ----------------------------------------------------------------------------- calibration


def calibration_cell(g: Grid, variant: Variant, value: float, kind: str, algorithm: str,
                     n_trials: int) -> Cell:  # fmt: skip
    """Table 2's cell in `variant` at knob `value`: `kind` "fit" (seeds shared by every
    variant and value) or "screen" (fresh seeds, every algorithm)."""
    return Cell(
        f"{EXPERIMENT}-{kind}",
        algorithm,
        "rn",
        CALIBRATION_POPULATION,
        CALIBRATION_LEARNING_S,
        env_seed=g.base.env_seed,
        arena_side_m=g.base.layout.side_m,
        n_trials=n_trials,
        phase=kind,
        settings=variant.settings + knob_settings(variant.detection, value),
    )


def simulate_cells(cells, g: Grid, arch: str) -> pd.DataFrame:
    """The trials table of `cells`, computed here as a sweep's chunks would compute them."""

    budget = max(g.sweep.memory_budget_mb, CALIBRATION_BUDGET_MB)
    parts = [
        compute_chunk(chunk, None, arch, 0).tables["trials"]
        for chunk in plan_chunks(cells, g.base, budget)
    ]
    return pd.concat(parts, ignore_index=True)


def fit_knob(mean_at, knob: str, target: float, xtol: float = FIT_XTOL):
    """The value of `knob` at which ``mean_at(value)`` (mean objects collected) equals
    `target`: Brent's method on the knob (its log10 for a probability or a rate) within
    `calibrate.BRACKETS`' bracket; each value evaluated once.

    Returns:
        ``(value, evaluations, bracketed)``: evaluations a list of (value, mean) in the
        order tried; bracketed False when the bracket's ends lie on one side of the
        target, the value then the end nearer to it.
    """

    (lo, hi), log = BRACKETS[knob]
    to_value = (lambda x: float(10.0**x)) if log else float
    a, b = (math.log10(lo), math.log10(hi)) if log else (lo, hi)
    means: dict = {}
    evaluations = []

    def gap(x):
        value = to_value(x)
        if value not in means:
            means[value] = float(mean_at(value))
            evaluations.append((value, means[value]))
        return means[value] - target

    g_a, g_b = gap(a), gap(b)
    if g_a == 0 or g_b == 0:
        return to_value(a if g_a == 0 else b), evaluations, True
    if g_a * g_b > 0:
        return to_value(a if abs(g_a) <= abs(g_b) else b), evaluations, False
    return to_value(brentq(gap, a, b, xtol=xtol, maxiter=60)), evaluations, True


def anova_p(samples) -> float:
    """One-way ANOVA p-value of equal means across `samples` (1-D arrays); NaN with fewer
    than two samples or one of under two values; with no variation at all, 0 if the
    means differ, else 1."""
    xs = [np.asarray(x, float) for x in samples]
    if len(xs) < 2 or any(x.size < 2 for x in xs):
        return math.nan
    if all(np.ptp(x) == 0 for x in xs):
        return 1.0 if len({float(x[0]) for x in xs}) == 1 else 0.0
    return float(stats.f_oneway(*xs).pvalue)


def separation(trials: pd.DataFrame, metric: str = "collected") -> dict:
    """Whether the algorithms of a screen's trials separate on `metric`: a one-way ANOVA
    across algorithms rejects equal means at `stats.ALPHA`.

    Returns:
        best, worst (algorithms by mean), spread (best minus worst mean, metric units)
        with its Welch 95 % interval spread_lo, spread_hi (conditional on the pick),
        anova_p and separates (bool; False for a NaN p).
    """
    groups = {a: metric_values(d, metric) for a, d in sorted(trials.groupby("algorithm"))}
    means = {a: float(v.mean()) for a, v in groups.items()}
    best, worst = max(means, key=means.get), min(means, key=means.get)
    spread, lo, hi = diff_ci(groups[best], groups[worst])
    p = anova_p(list(groups.values()))
    return {
        "algorithms": list(groups),
        "means": [means[a] for a in groups],
        "best": best,
        "worst": worst,
        "spread": spread,
        "spread_lo": lo,
        "spread_hi": hi,
        "anova_p": p,
        "separates": bool(p < ALPHA),
    }


def screen_algorithms(sweep) -> list[str]:
    return list(dict.fromkeys(["opiga", *sweep.algorithms]))


def is_default(g: Grid, variant: Variant) -> bool:
    """Whether `variant` holds the base config's own readings (the default variant)."""
    base = base_values(g.base)
    return variant.name == variant_name(base, base)


def base_knob(g: Grid) -> float:
    """The base config's value of its detection model's knob: the paper regime's
    calibrated value (``opiga_ti/profiles/paper.toml`` or the sweep's ``--profile``), or
    "always" in the ideal regime."""
    return float(getattr(g.base.robot, KNOBS[g.base.robot.detection]))


def fit_key(g: Grid, variant: Variant) -> str:
    """A hash of everything a variant's fit and screen depend on: the base config with the
    variant's settings (its knob at "always"; the keys the grids set left out), the
    target, the trial counts, the screen's algorithms, the bracket and tolerance; for the
    default variant, the base's knob value, which it keeps instead of a fit."""

    config = apply_settings(
        g.base, variant.settings + knob_settings(variant.detection, _always(variant))
    )
    inputs = {
        "sim": {k: v for k, v in to_dict(config).items() if k not in GRID_SET_KEYS},
        "target": TARGET,
        "fit_trials": g.sweep.model_family_fit_trials,
        "check_trials": g.sweep.model_family_check_trials,
        "screen": screen_algorithms(g.sweep),
        "bracket": BRACKETS[variant.knob],
        "xtol": FIT_XTOL,
    }
    if is_default(g, variant):
        inputs["kept_value"] = base_knob(g)
    text = json.dumps(inputs, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def _nested(settings) -> dict:
    out: dict = {}
    for key, value in settings:
        section, name = key.split(".")
        out.setdefault(section, {})[name] = value
    return out


def fit_variant(g: Grid, variant: Variant, arch: str, key: str) -> str:
    """Fit `variant`'s knob and screen it; its profile as TOML text. The default variant
    keeps the base config's knob (`base_knob`: its profile was fitted by
    `opiga_ti.tools.calibrate`), so its cells are the paper experiments' own; it is only
    screened (``fitted = false``, no evaluations)."""

    s = g.sweep
    t0 = time.perf_counter()

    def mean_at(value):
        cell = calibration_cell(g, variant, value, "fit", "opiga", s.model_family_fit_trials)
        return simulate_cells([cell], g, arch)["collected"].mean()

    fitted = not is_default(g, variant)
    if fitted:
        value, evaluations, bracketed = fit_knob(mean_at, variant.knob, TARGET)
    else:
        value, evaluations, bracketed = base_knob(g), [], True
    n = s.model_family_check_trials
    screen = simulate_cells(
        [calibration_cell(g, variant, value, "screen", a, n) for a in screen_algorithms(s)],
        g,
        arch,
    )
    sep = separation(screen)
    opiga = screen.loc[screen["algorithm"] == "opiga", "collected"].to_numpy(float)
    stdev = float(opiga.std(ddof=1)) if opiga.size > 1 else 0.0
    values = {
        "knob": f"robot.{variant.knob}",
        "value": float(value),
        "target_collected": float(TARGET),
        "achieved_mean": round(float(opiga.mean()), 4),
        "achieved_se": round(stdev / math.sqrt(opiga.size), 4),
        "achieved_stdev": round(stdev, 4),
        "paper_stdev": PAPER_STDEV,
        "fit_trials": s.model_family_fit_trials,
        "check_trials": n,
        "duration_s": float(g.base.duration_s),
        "date": date.today().isoformat(),
        "code_revision": f"{__version__}+{run_folder.git_revision()}",
        "variant": variant.name,
        "stage": variant.stage,
        "parent": variant.parent or "",
        "key": key,
        "bracketed": bracketed,
        "fitted": fitted,
    }
    settings = variant.settings + knob_settings(variant.detection, value)
    nested = _nested((("robot.headings", g.base.robot.headings), *settings))
    print(
        f"{EXPERIMENT}: {variant.name}: robot.{variant.knob} = {value:.4g}"
        f"{'' if bracketed else ' (target not bracketed)'}, "
        f"{f'{len(evaluations)} fit runs' if fitted else 'kept from the base config'}; "
        f"OPI-GA {values['achieved_mean']:.2f} on {n} fresh trials; algorithms "
        f"{'separate' if sep['separates'] else 'do not separate'} (ANOVA p "
        f"{sep['anova_p']:.3g}); {time.perf_counter() - t0:.1f} s",
        file=sys.stderr,
    )
    text = profile_text(values, nested, evaluations)
    return text + "\n" + "\n".join(toml_tables(sep, "screen")) + "\n"


def store_folder(sweep) -> Path:
    """The shared store of fitted profiles: ``[sweep] model_family_store`` or
    `DEFAULT_STORE` (relative to the working folder)."""
    return Path(sweep.model_family_store) if sweep.model_family_store else DEFAULT_STORE


def variant_profile(g: Grid, variant: Variant, context) -> dict:
    """`variant`'s fitted profile (``profile`` and ``screen`` tables): read from the run
    folder or the store, else fitted (only inside a sweep: `context` is its (run folder,
    arch), from `Grid.run`) and written to both.

    Raises:
        ConfigError: no profile and no sweep to fit one in; or an unreadable profile.
    """

    key = fit_key(g, variant)
    file = f"{variant.name}-{key}.toml"
    places = [store_folder(g.sweep) / file]
    if context is not None:
        places.insert(0, run_profiles(context[0]) / file)
    text = next((p.read_text() for p in places if p.is_file()), None)
    if text is None:
        if context is None:
            raise ConfigError(
                f"calibrated when a sweep runs it: {variant.name} has no profile in "
                f"{store_folder(g.sweep)} yet"
            )
        text = fit_variant(g, variant, context[1], key)
    for path in places:
        if not path.is_file():
            run_folder.write_atomic(path, lambda p, t=text: p.write_text(t))
    data = read_toml(places[0], "model-family profile", "; delete it to refit")
    if not isinstance(data.get("profile"), dict) or not isinstance(data.get("screen"), dict):
        raise ConfigError(f"model-family profile {places[0]} lacks [profile] or [screen]")
    return data


def stage2_parents(stage1: list[Variant], profiles: dict, n: int, first=None) -> list[Variant]:
    """At most `n` of the stage-1 variants whose algorithms separate: the one named
    `first` (the default readings) if it does, then the smallest screen p-values
    (stage-1 order breaks ties)."""
    separating = [v for v in stage1 if profiles[v.name]["screen"]["separates"]]
    ranked = sorted(
        separating, key=lambda v: (v.name != first, profiles[v.name]["screen"]["anova_p"])
    )
    return ranked[:n]


def variant_cells(g: Grid, variant: Variant, value: float) -> list[Cell]:
    """`variant`'s comparison, generalization and encounters cells at knob `value`: the
    grids' cells with the variant's settings, at most ``model_family_trials`` trials each
    except in the default variant, whose cells are the experiments' own (all their
    trials), so its verdicts are the agreement table's."""

    settings = variant.settings + knob_settings(variant.detection, value)
    cap = None if is_default(g, variant) else g.sweep.model_family_trials
    return [
        dataclasses.replace(
            cell,
            n_trials=cell.n_trials if cap is None else min(cell.n_trials, cap),
            settings=settings,
        )
        for make in (_comparison_cells, _generalization_cells, _encounter_cells)
        for cell in make(g)
    ]


def plan(g: Grid) -> list[tuple[Variant, dict]]:
    """Every variant of the study with its profile, stage 1 then stage 2."""
    check_sweep(g.sweep)
    context = (Path(g.run[0]), g.run[1]) if g.run is not None else None
    stage1 = stage1_variants(g)
    profiles = {v.name: variant_profile(g, v, context) for v in stage1}
    base = base_values(g.base)
    parents = stage2_parents(
        stage1, profiles, g.sweep.model_family_parents, variant_name(base, base)
    )
    stage2 = [w for p in parents for w in stage2_variants(p, g)]
    profiles.update({v.name: variant_profile(g, v, context) for v in stage2})
    return [(v, profiles[v.name]) for v in stage1 + stage2]


def cells(g: Grid) -> list[Cell]:
    """The study's cells (`ExperimentSpec.cells`): every variant's grids at its fitted knob."""
    return [
        cell
        for variant, profile in plan(g)
        for cell in variant_cells(g, variant, profile["profile"]["value"])
    ]


# -------------------------------------------------------------------------------- analysis


register_experiment(
    ExperimentSpec(
        EXPERIMENT, "beyond paper", "the claims in every reading of the paper, recalibrated",
        cells, default=False,
    )
)  # fmt: skip
