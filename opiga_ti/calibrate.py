"""`python -m opiga_ti.calibrate`: fit the recognition rate of the paper regime on Table 2.

One knob, `robot.recognition_per_s`, is fitted so that OPI-GA with 10 robots in RN at
20 s learning time, with compass headings, collects the paper's 1.90 objects per 600 s
trial on average (Table 2). The fit is Brent's method (scipy) on log10 of the rate over
the mean of `--trials` trials whose seeds stay the same for every candidate value
(common random numbers, so the mean is a monotone step function of the rate). The
fitted value is then checked on `--check-trials` trials with fresh seeds, and the
profile (TOML) is written: the value, the target, the achieved mean +- s.e. and stdev
(beside the paper's 1.348), trials, date and code revision. PL (Table 3) and Urban
(Table 4) are never used: they are out-of-sample checks of the fitted model.
"""

from __future__ import annotations

import argparse
import math
import sys
from datetime import date
from pathlib import Path

import numpy as np
from scipy.optimize import brentq
from tqdm import tqdm

from . import __version__
from .cli import add_arch_option, check_arch, check_output, fail, run_cli
from .config import SimConfig
from .regimes import PROFILE_PATH, check_regime
from .rng import string_key, trial_seeds
from .simulator import simulate
from .sweep import git_revision

TARGET = 1.90  # Table 2: OPI-GA, RN, 10 robots, learning time 20 s, mean collected
PAPER_STDEV = 1.348  # Table 2, the same cell
HEADINGS_OF = {"paper": "compass4", "ideal": "continuous"}


def target_config(regime: str, n_trials: int, duration_s: float, rate: float) -> SimConfig:
    """The calibration cell: OPI-GA, RN, 10 robots, 20 s learning time."""
    robot = {"headings": HEADINGS_OF[regime], "recognition_per_s": rate}
    return SimConfig(
        env="rn",
        algorithm="opiga",
        n_robots=10,
        n_trials=n_trials,
        duration_s=duration_s,
        robot=robot,
        opiga={"learning_time_s": 20.0},
    )


def mean_collected(regime, seeds, duration_s, rate, arch) -> tuple[float, np.ndarray]:
    """Mean objects delivered over the trials of `seeds` at one recognition rate."""
    config = target_config(regime, len(seeds), duration_s, rate)
    collected = simulate(config, seeds=seeds, arch=arch).trials["collected"].to_numpy()
    return float(collected.mean()), collected


def fit_rate(regime, seeds, duration_s, target, lo, hi, arch, on_eval) -> float:
    """The rate (per s) whose mean equals `target`, by Brent's method on log10(rate)."""
    means = {}  # brentq asks for the bracket's ends again; each rate runs once

    def gap(log_rate):
        rate = 10.0**log_rate
        if rate not in means:
            means[rate], _ = mean_collected(regime, seeds, duration_s, rate, arch)
            on_eval(rate, means[rate])
        return means[rate] - target

    g_lo, g_hi = gap(math.log10(lo)), gap(math.log10(hi))
    if g_lo > 0 or g_hi < 0:
        fail(
            f"the target {target} is not bracketed: mean {target + g_lo:.2f} at rate {lo:g}/s, "
            f"{target + g_hi:.2f} at {hi:g}/s; widen --bracket"
        )
    if g_lo == 0 or g_hi == 0:
        return lo if g_lo == 0 else hi
    return 10.0 ** brentq(gap, math.log10(lo), math.log10(hi), xtol=1e-3, maxiter=40)


def profile_text(values: dict, evaluations: list) -> str:
    """The profile as TOML (`regimes.load_profile` reads it)."""

    def toml(v):
        return f'"{v}"' if isinstance(v, str) else repr(v)

    lines = [
        "# The paper regime's calibrated knob; written by python -m opiga_ti.calibrate.",
        "# Fitted on Table 2 only (OPI-GA, RN, 10 robots, 20 s learning time).",
        "[profile]",
        *(f"{k} = {toml(v)}" for k, v in values.items()),
        "",
        "[fit]",
        "# (recognition_per_s, mean collected) of every rate tried, on the fit seeds",
        "evaluations = [",
        *(f"  [{rate!r}, {mean!r}]," for rate, mean in evaluations),
        "]",
    ]
    return "\n".join(lines) + "\n"


def parse_args(argv):
    p = argparse.ArgumentParser(
        prog="python -m opiga_ti.calibrate", description=__doc__.split("\n")[0]
    )
    p.error = fail
    p.add_argument("--regime", default="paper", help="paper (compass headings) or ideal")
    p.add_argument("--trials", type=int, default=400, help="fit trials per candidate (>= 1)")
    p.add_argument("--check-trials", type=int, default=100, help="fresh-seed trials (>= 1)")
    p.add_argument("--target", type=float, default=TARGET, help="mean collected to fit")
    p.add_argument("--duration", type=float, default=600.0, help="simulated seconds per trial")
    p.add_argument(
        "--bracket",
        type=float,
        nargs=2,
        default=(1e-5, 0.1),
        metavar=("LO", "HI"),
        help="recognition rates (per s) that bracket the target",
    )
    p.add_argument("--seed", type=int, default=0, help="root seed of the fit and check trials")
    p.add_argument("--out", default=str(PROFILE_PATH), help="profile to write (default: shipped)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_arch_option(p)
    return p.parse_args(argv)


def main(argv=None) -> int:
    args = parse_args(argv)
    check_regime(args.regime)
    check_arch(args.arch)
    for name in ("trials", "check_trials"):
        if getattr(args, name) < 1:
            fail(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")
    lo, hi = args.bracket
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi <= 1):
        fail(f"--bracket needs 0 < LO < HI <= 1, got {lo:g} {hi:g}")
    if not (math.isfinite(args.target) and args.target > 0):
        fail(f"--target must be positive, got {args.target}")
    if not (math.isfinite(args.duration) and args.duration > 0):
        fail(f"--duration must be positive, got {args.duration}")
    out = check_output(args.out)
    target_config(args.regime, 1, args.duration, 1.0)  # the seed and every value, checked
    fit_seeds = trial_seeds(args.seed, (string_key("calibrate-fit"),), args.trials)
    check_seeds = trial_seeds(args.seed, (string_key("calibrate-check"),), args.check_trials)
    evaluations = []
    with tqdm(desc="calibrate", unit="run", disable=args.no_progress, dynamic_ncols=True) as bar:

        def on_eval(rate, mean):
            evaluations.append((rate, mean))
            bar.update()
            bar.set_postfix_str(f"rate {rate:.3g}/s -> {mean:.2f}")

        rate = fit_rate(
            args.regime, fit_seeds, args.duration, args.target, lo, hi, args.arch, on_eval
        )
        mean, collected = mean_collected(args.regime, check_seeds, args.duration, rate, args.arch)
        bar.update()
    stdev = float(collected.std(ddof=1)) if len(collected) > 1 else 0.0
    values = {
        "recognition_per_s": float(rate),
        "headings": HEADINGS_OF[args.regime],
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
    out.parent.mkdir(parents=True, exist_ok=True)
    Path(out).write_text(profile_text(values, evaluations))
    print(
        f"recognition_per_s = {rate:.4g} per s: mean collected {mean:.2f} +- "
        f"{values['achieved_se']:.2f} (stdev {stdev:.2f}, paper {PAPER_STDEV}) over "
        f"{args.check_trials} fresh trials, target {args.target}; {len(evaluations)} fit runs "
        f"of {args.trials} trials -> {out}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(run_cli(main))
