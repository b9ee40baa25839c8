"""`python -m opiga_ti.calibrate`: fit the paper regime's detection knob on Table 2.

One knob, the active detection model's (`robot.recognition_per_s`,
`robot.recognition_per_sighting` or `robot.recognition_dwell_s`; `regimes.KNOBS`), is
fitted so that OPI-GA with 10 robots in RN at 20 s learning time, with compass
headings, collects the paper's 1.90 objects per 600 s trial on average (Table 2), for
the model a config file (`--config`) describes (default: the package's defaults). The
fit is Brent's method (scipy) on the knob (on its log10 for the probabilities and the
rate) over the mean of `--trials` trials whose seeds stay the same for every candidate
value (common random numbers, so the mean is a monotone step function of the knob).
The fitted value is then checked on `--check-trials` trials with fresh seeds, and the
profile (TOML) is written: the knob and its value, every setting of the variant, the
target, the achieved mean +- s.e. and stdev (beside the paper's 1.348), trials, date
and code revision. PL (Table 3) and Urban (Table 4) are never used: they are
out-of-sample checks of the fitted model.
"""

from __future__ import annotations

import copy
import math
import sys
from datetime import date
from pathlib import Path

from scipy.optimize import brentq
from tqdm import tqdm

from ..analysis.paper import PAPER_STDEV, TARGET
from ..config.regimes import PROFILES, REGIMES, profile_text
from ..config.sim import SimConfig
from ..core.cli import (
    add_arch_option,
    add_progress_option,
    check_arch,
    check_output,
    fail,
    make_parser,
    run_cli,
)
from ..core.detection import BRACKETS, KNOBS
from ..core.rng import string_key, trial_seeds
from ..core.values import merge, read_toml
from ..core.version import __version__
from ..results.folder import git_revision
from ..sim.simulator import simulate

HEADINGS_OF = {"paper": "compass4", "ideal": "continuous"}
DEFAULT_OUT = Path("runs") / "calibration" / "profile.toml"


def target_config(regime: str, n_trials: int, duration_s: float, value: float,
                  settings: dict | None = None) -> SimConfig:  # fmt: skip
    """The calibration cell: OPI-GA, RN, 10 robots, 20 s learning time, with the variant's
    `settings` (nested config overrides) and its detection knob at `value`."""
    base = merge(SimConfig(), settings or {})
    robot = {"headings": HEADINGS_OF[regime], KNOBS[base.robot.detection]: value}
    cell = dict(env="rn", algorithm="opiga", n_robots=10, n_trials=n_trials, duration_s=duration_s)
    return merge(base, {**cell, "robot": robot, "opiga": {"learning_time_s": 20.0}})


def mean_collected(regime, seeds, duration_s, value, arch, settings=None):
    """(mean objects delivered, per-trial deliveries) over the trials of `seeds` at one
    knob value."""
    config = target_config(regime, len(seeds), duration_s, value, settings)
    collected = simulate(config, seeds=seeds, arch=arch).trials["collected"].to_numpy()
    return float(collected.mean()), collected


def fit_knob(regime, seeds, duration_s, target, bracket, log, arch, on_eval, settings=None):
    """The knob value whose mean equals `target`, by Brent's method on the knob (its
    log10 where `log`) within `bracket`."""
    means = {}  # brentq asks for the bracket's ends again; each value runs once
    to_value = (lambda x: 10.0**x) if log else (lambda x: x)
    lo, hi = (math.log10(b) for b in bracket) if log else bracket

    def gap(x):
        value = to_value(x)
        if value not in means:
            means[value], _ = mean_collected(regime, seeds, duration_s, value, arch, settings)
            on_eval(value, means[value])
        return means[value] - target

    g_lo, g_hi = gap(lo), gap(hi)
    if g_lo * g_hi > 0:
        fail(
            f"the target {target} is not bracketed: mean {target + g_lo:.2f} at "
            f"{bracket[0]:g}, {target + g_hi:.2f} at {bracket[1]:g}; widen --bracket"
        )
    if g_lo == 0 or g_hi == 0:
        return to_value(lo) if g_lo == 0 else to_value(hi)
    return to_value(brentq(gap, lo, hi, xtol=1e-3, maxiter=40))


def variant_settings(config_path) -> dict:
    """The simulation settings (nested dict) of a config file, checked; {} for None."""
    if config_path is None:
        return {}
    data = read_toml(config_path, "config file")
    data.pop("sweep", None)
    merge(SimConfig(), data)  # every key and value, checked
    return data


def build_parser():
    """The argument parser of `python -m opiga_ti.calibrate` (docs/cli.md lists its flags)."""
    p = make_parser("python -m opiga_ti.calibrate", __doc__.split("\n")[0])
    p.add_argument(
        "--regime",
        default="paper",
        choices=REGIMES,
        help="headings of the fit: compass (paper) or continuous (ideal)",
    )
    p.add_argument(
        "--config", metavar="FILE.toml", help="the model variant to fit (default: the defaults)"
    )
    p.add_argument(
        "--trials", type=int, default=400, metavar="N", help="fit trials per candidate (>= 1)"
    )
    p.add_argument(
        "--check-trials", type=int, default=100, metavar="N", help="fresh-seed trials (>= 1)"
    )
    p.add_argument(
        "--target",
        type=float,
        default=TARGET,
        metavar="MEAN",
        help="mean objects collected per trial to fit (Table 2)",
    )
    p.add_argument(
        "--duration", type=float, default=600.0, metavar="S", help="simulated seconds per trial"
    )
    p.add_argument(
        "--bracket",
        type=float,
        nargs=2,
        metavar=("LO", "HI"),
        help="knob values that bracket the target (default: by detection model, "
        + "; ".join(f"{k} {lo:g} {hi:g}" for k, ((lo, hi), _) in BRACKETS.items())
        + ")",
    )
    p.add_argument(
        "--seed", type=int, default=0, metavar="S", help="root seed of the fit and check trials"
    )
    p.add_argument("--out", default=str(DEFAULT_OUT), metavar="FILE.toml", help="profile to write")
    p.add_argument(
        "--force",
        action="store_true",
        help="allow --out to replace a profile shipped in opiga_ti/profiles/ (every later "
        "paper-regime run reads the shipped paper.toml)",
    )
    add_progress_option(p)
    add_arch_option(p)
    return p


def parse_args(argv):
    return build_parser().parse_args(argv)


def check_bracket(knob: str, bracket) -> tuple[float, float]:
    """The bracket of `knob`'s fit: `bracket` (from --bracket) or its default, checked."""
    lo, hi = BRACKETS[knob][0] if bracket is None else bracket
    if BRACKETS[knob][1]:  # a probability or a rate, searched on its log
        ok, need = 0 < lo < hi <= 1, "0 < LO < HI <= 1"
    else:
        ok, need = 0 <= lo < hi, "0 <= LO < HI"
    if not (math.isfinite(lo) and math.isfinite(hi) and ok):
        fail(f"--bracket for {knob} needs {need}, got {lo:g} {hi:g}")
    return lo, hi


def main(argv=None) -> int:
    args = parse_args(argv)
    check_arch(args.arch)
    for name in ("trials", "check_trials"):
        if getattr(args, name) < 1:
            fail(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")
    if not (math.isfinite(args.target) and args.target > 0):
        fail(f"--target must be positive, got {args.target}")
    if not (math.isfinite(args.duration) and args.duration > 0):
        fail(f"--duration must be positive, got {args.duration}")
    settings = variant_settings(args.config)
    probe = target_config(args.regime, 1, args.duration, 1.0, settings)  # every value, checked
    knob = KNOBS[probe.robot.detection]
    bracket = check_bracket(knob, args.bracket)
    out = check_output(args.out)
    if out.resolve().parent == PROFILES.resolve() and not args.force:
        fail(f"{out} is a profile shipped with the package; add --force to replace it")
    fit_seeds = trial_seeds(args.seed, (string_key("calibrate-fit"),), args.trials)
    check_seeds = trial_seeds(args.seed, (string_key("calibrate-check"),), args.check_trials)
    evaluations = []
    with tqdm(desc="calibrate", unit="run", disable=args.no_progress, dynamic_ncols=True) as bar:

        def on_eval(value, mean):
            evaluations.append((value, mean))
            bar.update()
            bar.set_postfix_str(f"{knob} {value:.3g} -> {mean:.2f}")

        value = fit_knob(
            args.regime, fit_seeds, args.duration, args.target, bracket, BRACKETS[knob][1],
            args.arch, on_eval, settings,
        )  # fmt: skip
        mean, collected = mean_collected(
            args.regime, check_seeds, args.duration, value, args.arch, settings
        )
        bar.update()
    stdev = float(collected.std(ddof=1)) if len(collected) > 1 else 0.0
    values = {
        "knob": f"robot.{knob}",
        "value": float(value),
        "target_collected": float(args.target),
        "achieved_mean": round(mean, 4),
        "achieved_se": round(stdev / math.sqrt(len(collected)), 4),
        "achieved_stdev": round(stdev, 4),
        "paper_stdev": PAPER_STDEV,
        "fit_trials": args.trials,
        "check_trials": args.check_trials,
        "duration_s": float(args.duration),
        "date": date.today().isoformat(),
        "code_revision": f"{__version__}+{git_revision()}",
    }
    profile_settings = copy.deepcopy(settings)
    robot = profile_settings.setdefault("robot", {})
    robot.update(headings=HEADINGS_OF[args.regime], detection=probe.robot.detection)
    robot[knob] = float(value)
    out.parent.mkdir(parents=True, exist_ok=True)
    Path(out).write_text(profile_text(values, profile_settings, evaluations))
    print(
        f"{knob} = {value:.4g}: mean collected {mean:.2f} +- "
        f"{values['achieved_se']:.2f} (stdev {stdev:.2f}, paper {PAPER_STDEV}) over "
        f"{args.check_trials} fresh trials, target {args.target}; {len(evaluations)} fit runs "
        f"of {args.trials} trials -> {out}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(run_cli(main))
