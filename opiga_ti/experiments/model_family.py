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

from ..analysis.stats import ALPHA, diff_ci, metric_values
from ..config.regimes import IDEAL, PROFILES
from ..config.sim import SimConfig, to_dict
from ..core.detection import DETECTIONS, KNOBS
from ..core.errors import ConfigError
from ..core.values import read_toml
from .spec import Cell, Grid, apply_settings, setting_column

EXPERIMENT = "model-family"
STAGE1_FACTORS = ("robot.detection", "robot.collision_stop_s")
STAGE2_FACTORS = (
    "opiga.crossover_first",
    "opiga.energy_out",
    "opiga.zero_collision_fitness",
    "robot.baseline_speed_mps",
)
FACTORS = STAGE1_FACTORS + STAGE2_FACTORS
SHORT = {
    "robot.detection": "detection",
    "robot.collision_stop_s": "collision stop",
    "opiga.crossover_first": "crossover first",
    "opiga.energy_out": "energy out",
    "opiga.zero_collision_fitness": "fitness at 0 collisions",
    "robot.baseline_speed_mps": "baseline speed",
}
FIRST_VERSION = PROFILES / "paper-per-second.toml"  # the second level of stage 2
DEFAULT_STORE = Path("runs") / "calibration" / "model-family"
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


def _text(value) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def base_values(base: SimConfig) -> dict:
    """Every factor's value in `base` (factor key -> value)."""
    out = {}
    for key in FACTORS:
        section, name = key.split(".")
        out[key] = getattr(getattr(base, section), name)
    return out


def variant_name(values: dict, base: dict) -> str:
    """The name of the variant with factor values `values` in a study whose base config
    has the factor values `base`."""
    stop = float(values["robot.collision_stop_s"])
    name = f"{values['robot.detection']}-stop{stop:g}s"
    for key in STAGE2_FACTORS:
        if values[key] != base[key]:
            name += f"+{key.split('.')[1]}={_text(values[key])}"
    return name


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
    from .chunks import compute_chunk, plan_chunks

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
    from ..tools.calibrate import BRACKETS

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
    from ..tools.calibrate import BRACKETS, TARGET
    from ..tools.sweep import GRID_SET_KEYS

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
    from ..core.version import __version__
    from ..results.folder import git_revision
    from ..tools.calibrate import PAPER_STDEV, TARGET, profile_text, toml_tables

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
        "code_revision": f"{__version__}+{git_revision()}",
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


def run_profiles(run_dir: Path) -> Path:
    """Where a run keeps its variants' profiles."""
    return Path(run_dir) / EXPERIMENT / "profiles"


def variant_profile(g: Grid, variant: Variant, context) -> dict:
    """`variant`'s fitted profile (``profile`` and ``screen`` tables): read from the run
    folder or the store, else fitted (only inside a sweep: `context` is its (run folder,
    arch), from `Grid.run`) and written to both.

    Raises:
        ConfigError: no profile and no sweep to fit one in; or an unreadable profile.
    """
    from ..results.folder import write_atomic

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
            write_atomic(path, lambda p, t=text: p.write_text(t))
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
    from .builtin import _comparison_cells, _encounter_cells, _generalization_cells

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

FACTOR_COLUMNS = [setting_column(k) for k in FACTORS]


def _base_of(manifest: dict) -> dict:
    sim = manifest.get("resolved_config", {}).get("sim", {})
    out = {}
    for key in FACTORS:
        section, name = key.split(".")
        default = getattr(getattr(SimConfig(), section), name)
        out[key] = sim.get(section, {}).get(name, default)
    return out


def run_variants(trials: pd.DataFrame, base: dict) -> pd.DataFrame:
    """One row per variant of a model-family trials table: variant (its name), stage,
    parent, every factor (its column name), knob (the detection knob's name) and value
    (the fitted knob); stage 1 first (detections in `config.DETECTIONS` order, stops
    ascending), then each stage-2 design."""
    missing = [c for c in FACTOR_COLUMNS if c not in trials]
    if missing:
        raise ConfigError(f"the model-family trials have no column {missing[0]}")
    rows = []
    for _, r in trials.drop_duplicates(FACTOR_COLUMNS).iterrows():
        values = {k: r[setting_column(k)] for k in FACTORS}
        values = {k: float(v) if isinstance(v, float | np.floating) else v
                  for k, v in values.items()}  # fmt: skip
        high = [k for k in STAGE2_FACTORS if values[k] != base[k]]
        parent = {**values, **{k: base[k] for k in STAGE2_FACTORS}}
        rows.append(
            {
                "variant": variant_name(values, base),
                "stage": 2 if high else 1,
                "parent": variant_name(parent, base) if high else "",
                **{setting_column(k): values[k] for k in FACTORS},
                "knob": KNOBS[values["robot.detection"]],
                "value": float(r["recognition"]),
                "high": ", ".join(f"{SHORT[k]} {_text(values[k])}" for k in high),
            }
        )

    def order(row):
        detection = DETECTIONS.index(row[setting_column("robot.detection")])
        stop = row[setting_column("robot.collision_stop_s")]
        return (row["stage"], detection, stop, row["high"].count(",") + bool(row["high"]),
                row["variant"])  # fmt: skip

    return pd.DataFrame(sorted(rows, key=order))


def _of_variant(df: pd.DataFrame, row) -> pd.DataFrame:
    mask = np.ones(len(df), bool)
    for col in FACTOR_COLUMNS:
        mask &= (df[col] == row[col]).to_numpy()
    return df[mask]


def variant_claims(trials: pd.DataFrame, generations, base: dict, claims=None) -> pd.DataFrame:
    """Every claim in every variant, by `paper.agreement` on the variant's tables (its
    trials split by experiment into comparison, generalization and encounters).

    Args:
        trials, generations: the model-family experiment's tables (generations or None).
        base: factor key -> value of the study's base config (`base_values`).
        claims: (claim, check) pairs; default every registered experiment's.

    Returns:
        `paper.AGREEMENT_COLUMNS` with variant, stage and parent in front: one row per
        variant, claim and metric.
    """
    from ..analysis.paper import agreement
    from .spec import all_claims

    claims = all_claims() if claims is None else claims
    parts = []
    for _, v in run_variants(trials, base).iterrows():
        t = _of_variant(trials, v)
        tables = {name: d for name, d in t.groupby("experiment")}
        gens = {}
        if generations is not None and not generations.empty:
            gens = {name: d for name, d in _of_variant(generations, v).groupby("experiment")}
        a = agreement(tables, claims, gens)
        a.insert(0, "parent", v["parent"])
        a.insert(0, "stage", v["stage"])
        a.insert(0, "variant", v["variant"])
        parts.append(a)
    return pd.concat(parts, ignore_index=True)


def _shares(rows: pd.DataFrame, column: str) -> dict:
    """Level -> (variants where the claim holds, variants tested) over `rows`."""
    return {
        level: (int((g["holds"] == "holds").sum()), len(g))
        for level, g in sorted(rows.groupby(column), key=lambda kv: str(kv[0]))
    }


def deciding_readings(rows: pd.DataFrame, variants: pd.DataFrame) -> str:
    """The readings that decide a claim: a factor whose levels hold the claim in
    different shares of the variants tested at them, over stage 1 (detection x stop)
    and over each stage-2 design (its parent and its runs); both designs are balanced,
    so every other factor's levels weigh alike at each level. `rows`: one claim's
    tested rows on one metric."""
    rows = rows.merge(variants, on=["variant", "stage", "parent"])
    parts = []
    designs = [("", rows[rows["stage"] == 1], STAGE1_FACTORS)]
    for parent in dict.fromkeys(rows.loc[rows["stage"] == 2, "parent"]):
        design = rows[(rows["parent"] == parent) | (rows["variant"] == parent)]
        designs.append((f" (in {parent})", design, STAGE2_FACTORS))
    for where, design, factors in designs:
        for key in factors:
            shares = _shares(design, setting_column(key))
            if len(shares) > 1 and len({h / n for h, n in shares.values()}) > 1:
                levels = ", ".join(f"{_text(k)} {h}/{n}" for k, (h, n) in shares.items())
                parts.append(f"{SHORT[key]}{where}: {levels}")
    return "; ".join(parts) or "none"


HOLDS_IN_ALL = "holds in every variant"
HOLDS_IN_SOME = "holds in some readings"
IN_NONE = "not reproducible in this model family"
UNTESTED = "not tested in this study"


def family_summary(claims: pd.DataFrame, variants: pd.DataFrame, default: str | None,
                   metric: str = "collected") -> pd.DataFrame:  # fmt: skip
    """Per claim on `metric`: variants where it holds / fails / is inconclusive (of those
    tested), its status (`HOLDS_IN_ALL`, `HOLDS_IN_SOME`, `IN_NONE` or `UNTESTED`), what
    the `default` variant's interval says, and the readings that decide it."""
    from ..analysis.paper import FAILS, HOLDS, INCONCLUSIVE

    rows = []
    on = claims[claims["metric"] == metric]
    for claim in dict.fromkeys(on["claim"]):
        c = on[on["claim"] == claim]
        tested = c[c["holds"].isin([HOLDS, FAILS, INCONCLUSIVE])]
        n_holds = int((tested["holds"] == HOLDS).sum())
        status = UNTESTED if tested.empty else IN_NONE if n_holds == 0 else HOLDS_IN_SOME
        if n_holds and n_holds == len(tested):
            status = HOLDS_IN_ALL
        at_default = c.loc[c["variant"] == default, "holds"]
        rows.append(
            {
                "claim": claim,
                "holds": n_holds,
                "fails": int((tested["holds"] == FAILS).sum()),
                "inconclusive": int((tested["holds"] == INCONCLUSIVE).sum()),
                "tested": len(tested),
                "status": status,
                "default variant": at_default.iloc[0] if len(at_default) else "not in the study",
                "decided by": deciding_readings(tested, variants) if len(tested) else "",
            }
        )
    return pd.DataFrame(rows)


def _data(run):
    """(trials, generations, base factor values, default variant name) of a run's study."""
    from ..figures.plots import Skip

    if EXPERIMENT not in run.trials:
        raise Skip("no complete model-family experiment")
    base = _base_of(run.manifests.get(EXPERIMENT, {}))
    trials = run.trials[EXPERIMENT]
    return trials, run.generations.get(EXPERIMENT), base, variant_name(base, base)


def labels(variants: pd.DataFrame) -> list[str]:
    """Short labels of `run_variants`' rows for a figure: "per_sighting, 1 s" and, for
    stage 2, each factor at its high level on a line of its own."""
    out = []
    for _, v in variants.iterrows():
        stop = _text(v[setting_column("robot.collision_stop_s")])
        text = f"{v[setting_column('robot.detection')]}, {stop} s"
        out.append(text + "".join(f"\n{h}" for h in v["high"].split(", ") if h))
    return out


COLOURS = {"holds": "#2ca02c", "fails": "#d62728", "inconclusive": "#bdbdbd"}


def fig_model_family(run):
    """Claims (rows) x variants (columns): what each claim's 95 % interval says on
    objects collected in each variant (holds / fails / inconclusive; white: not tested)."""
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    from ..figures.plots import new_figure

    trials, generations, base, default = _data(run)
    variants = run_variants(trials, base)
    claims = variant_claims(trials, generations, base)
    on = claims[claims["metric"] == "collected"]
    names = list(dict.fromkeys(on["claim"]))
    codes = {"holds": 0, "fails": 1, "inconclusive": 2}
    grid = np.full((len(names), len(variants)), 3)
    for i, claim in enumerate(names):
        c = on[on["claim"] == claim].set_index("variant")["holds"]
        for j, v in enumerate(variants["variant"]):
            grid[i, j] = codes.get(c.get(v), 3)
    fig = new_figure(4.5 + 0.55 * len(variants), 1.8 + 0.32 * len(names))
    ax = fig.subplots()
    cmap = ListedColormap([COLOURS["holds"], COLOURS["fails"], COLOURS["inconclusive"], "white"])
    ax.imshow(grid, cmap=cmap, vmin=0, vmax=3, aspect="auto")
    ax.set_yticks(range(len(names)), names, fontsize=7)
    marks = [
        text + (" *" if name == default else "")
        for text, name in zip(labels(variants), variants["variant"], strict=True)
    ]
    ax.set_xticks(range(len(variants)), marks, fontsize=6, rotation=90)
    ax.set_xticks(np.arange(-0.5, len(variants)), minor=True)
    ax.set_yticks(np.arange(-0.5, len(names)), minor=True)
    ax.grid(which="minor", color="0.85", lw=0.5)
    ax.tick_params(which="minor", length=0)
    n1 = int((variants["stage"] == 1).sum())
    if n1 < len(variants):
        ax.axvline(n1 - 0.5, color="black", lw=1.2)
    ax.legend(handles=[Patch(color=c, label=k) for k, c in COLOURS.items()]
              + [Patch(facecolor="white", edgecolor="0.6", label="not tested")],
              fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))  # fmt: skip
    ax.set_title("Model family: each claim's 95 % interval on objects collected, per variant")
    trials_per_cell = int(trials.groupby(["experiment", "phase", "env", "algorithm", "population",
                                          *FACTOR_COLUMNS]).size().min())  # fmt: skip
    caption = (
        f"The paper's claims (rows) in each variant of the model family (columns; * the "
        f"default readings; left of the black line stage 1, detection model x collision "
        f"stop, right of it the stage-2 designs), each recalibrated to Table 2's cell; "
        f"green: the claim's interval supports it, red: contradicts it, grey: "
        f"inconclusive, white: its grid is not in the study. At least {trials_per_cell} "
        f"trials per cell, the same trial seeds in every variant."
    )
    return fig, caption


def _effect_text(r) -> str:
    if not math.isfinite(r.effect):
        return r.holds
    if not math.isfinite(r.lo):
        return f"{r.effect:+.2f} [n/a] {r.holds}"
    return f"{r.effect:+.2f} [{r.lo:+.2f}, {r.hi:+.2f}] {r.holds}"


def variant_table(run, variants: pd.DataFrame, default: str) -> pd.DataFrame:
    """Each variant's fitted knob, its calibration check and its screen, from its profile
    under the run folder (else in the store): the one whose knob value the trials ran at.
    The `default` variant's name is marked " *"."""
    sweep = run.manifests.get(EXPERIMENT, {}).get("resolved_config", {}).get("sweep", {})
    store = Path(sweep.get("model_family_store") or DEFAULT_STORE)
    found = {}
    paths = [p for folder in (store, run_profiles(run.root)) for p in sorted(folder.glob("*.toml"))]
    for path in paths:  # the run folder's last: its profiles win
        try:
            data = read_toml(path, "model-family profile")
        except ConfigError:
            continue
        p = data.get("profile", {})
        found[(p.get("variant"), p.get("value"))] = data
    rows = []
    for _, v in variants.iterrows():
        data = found.get((v["variant"], v["value"]), {})
        p, s = data.get("profile", {}), data.get("screen", {})
        rows.append(
            {
                "variant": v["variant"] + (" *" if v["variant"] == default else ""),
                "stage": int(v["stage"]),
                "knob": f"{v['knob']} = {v['value']:.4g}",
                "bracketed": p.get("bracketed", ""),
                "OPI-GA at Table 2's cell": (
                    f"{p['achieved_mean']:.2f} +- {p['achieved_se']:.2f}" if p else "no profile"
                ),
                "screen: best - worst": (
                    f"{s['best']} - {s['worst']} {s['spread']:+.2f} "
                    f"[{s['spread_lo']:+.2f}, {s['spread_hi']:+.2f}]"
                    if s
                    else ""
                ),
                "ANOVA p": s.get("anova_p", math.nan),
                "separate": s.get("separates", ""),
            }
        )
    return pd.DataFrame(rows)


def report_section(run) -> str:
    """The report's model-family section; also writes ``figures/tables/model_family_*.csv``
    (every claim's evidence in every variant, the summary, the variants)."""
    from ..analysis.paper import EQUIVALENCE_MARGIN
    from ..analysis.report import md_table
    from ..tools.calibrate import TARGET

    trials, generations, base, default = _data(run)
    variants = run_variants(trials, base)
    claims = variant_claims(trials, generations, base)
    summary = family_summary(claims, variants, default)
    table = variant_table(run, variants, default)
    tables = run.root / "figures" / "tables"
    tables.mkdir(parents=True, exist_ok=True)
    claims.to_csv(tables / "model_family_claims.csv", index=False)
    summary.to_csv(tables / "model_family_summary.csv", index=False)
    table.to_csv(tables / "model_family_variants.csv", index=False)
    on = claims[claims["metric"] == "collected"]
    wide = on.assign(text=[_effect_text(r) for r in on.itertuples(index=False)])
    wide = wide.pivot(index="claim", columns="variant", values="text")
    wide = wide.reindex(index=list(dict.fromkeys(on["claim"])), columns=list(variants["variant"]))
    wide.columns = [v + (" *" if v == default else "") for v in wide.columns]
    n_cell = trials.groupby(["experiment", "phase", "env", "algorithm", "population",
                             *FACTOR_COLUMNS]).size()  # fmt: skip
    parents = sorted(set(variants.loc[variants["stage"] == 2, "parent"]))

    def listed(status):
        names = summary.loc[summary["status"] == status, "claim"]
        return "\n".join(f"- {c}" for c in names) or "- none"

    default_rows = on[on["variant"] == default][["claim", "verdict", "holds", "evidence"]]
    out = [
        "## Model family: which claims hold in which readings\n",
        f"{len(variants)} variants of the model (`--experiment model-family`, "
        "docs/model-family.md): stage 1 crosses the detection model with the collision "
        "stop; stage 2 is a two-level design over further readings (low: the defaults, high: "
        "the first version's) in the stage-1 variants where the algorithms separate (a "
        "one-way ANOVA of objects collected across the algorithms in Table 2's cell rejects "
        f"equal means at alpha {ALPHA}). Stage-2 parents: {', '.join(parents) or 'none'}. "
        "Every variant's detection knob is refitted so that OPI-GA collects the paper's "
        f"{TARGET:.2f} in Table 2's cell (RN, 10 robots, 20 s), but the default variant's, "
        "which keeps the base config's (so its cells and verdicts are the paper "
        "experiments' own); then the comparison, "
        f"generalization and encounters grids run with {n_cell.min()}-{n_cell.max()} trials "
        "per cell, the same trial seeds in every variant. Each claim is checked as in the "
        "agreement table (the same code): 'holds' means its 95 % interval supports it (90 % "
        f"for the TOST equivalence, margin {EQUIVALENCE_MARGIN:.0%}), 'fails' that it "
        "contradicts it. The default variant is marked *; the knob's value, the calibration "
        "check on fresh trials and the screen are per variant below.\n",
        md_table(table) + "\n",
        "### Claims across the family (objects collected)\n",
        md_table(summary) + "\n",
        "**Hold in some readings (not in all):**\n\n" + listed(HOLDS_IN_SOME) + "\n",
        "**Hold in every variant:**\n\n" + listed(HOLDS_IN_ALL) + "\n",
        "**Not reproducible in this model family** (tested, holding in no variant):\n\n"
        + listed(IN_NONE)
        + "\n",
        "**Not tested** (their grids are not run per variant):\n\n" + listed(UNTESTED) + "\n",
        "### Each claim's effect [95 % interval] per variant\n",
        md_table(wide.reset_index()) + "\n",
        f"### Evidence in the default variant ({default})\n",
        md_table(default_rows) + "\n",
        "Every variant's evidence on both metrics: `figures/tables/model_family_claims.csv`.\n",
    ]
    return "\n".join(out)
