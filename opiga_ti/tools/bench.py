"""Throughput benchmarks: `python -m opiga_ti.bench [--out FILE.json] [--quick]`.

Cases (all on one machine, one run, so ratios compare):
- paper regime: 1000 trials x 15 robots, Urban, full physics, every controller, in each
  regime of `--regime` (paper: compass headings and the calibrated recognition rate;
  ideal: the model as built; see opiga_ti.config.regimes);
- breakdown (in the first regime): the same CRW case with one physics phase compiled out at a time
  (static rays, robot-robot checks, object scan); a phase's share is the CPU time per
  robot-step it removes (`phase_share`; "n/a" where the run without it was not cheaper,
  which on a shared machine is noise). Controller sync and Python are timed directly;
- scaling (in the first regime): one trial of 10^4, 10^5, 10^6 robots (CRW, spread over an arena at
  the paper's density, RN and Urban), per-step schedule with cell lists:
  robot-steps per second, bytes per robot (and of them, the state the detection
  models and the collision stop add), and the CPU time per robot-step with
  the cores it kept busy (CPU time over wall time: on a shared machine the wall
  time drifts with what the host gives, the CPU time much less);
- traffic (in the first regime): the paper-regime case with `--cars` cars per trial
  (opiga_ti.world.lanes), every controller, alternating with the same case without cars;
  and each Urban scaling case again with `--scaling-cars` cars.

Each case is timed `--repeat` times after a warm-up run (which compiles; `warmup_s`);
the median is reported. Each paper-regime row of the first regime also gives its work
per robot-step (`work_per_robot_step`: proximity-ray and line-of-sight traces and their
steps, object visits, draws, pair tests; kernels/work.py) from a counting build of its
first `WORK_TRIALS` trials: counts that do not depend on the machine (`--no-work` skips
them). Scaling cases under 10^5 robots are timed more often (up to 10x; `repeats` in the
JSON record). After every case the frozen reference kernel (`bench_reference`) is
timed, and the row is also given as a ratio to it (`vs_reference`). The JSON holds
`run` (machine, threads, versions, commit, steal time and involuntary context switches
over the run), `reference` (its figures over the run) and `records` (one per row, each
with the result hash of its timed runs).
"""

from __future__ import annotations

import json
import sys

from tqdm import tqdm

from .. import controllers, kernels
from ..config.regimes import REGIMES, in_regime
from ..controllers import load_plugins
from ..core.cli import (
    CommaSeparated,
    add_alias,
    add_arch_option,
    add_plugin_option,
    add_profile_option,
    add_progress_option,
    check_arch,
    check_output,
    fail,
    make_parser,
    run_cli,
)
from ..core.version import __version__
from ..kernels import codes
from . import bench_cases as cases
from . import bench_reference
from .bench_record import RunWatch, with_reference

PHASES = {
    "static rays": codes.ABLATE_RAYS,
    "robot-robot checks": codes.ABLATE_PAIRS,
    "object scan (pickup, camera)": codes.ABLATE_OBJECTS,
}


def scaling_populations(text: str) -> list[int]:
    """The populations of a `--scaling` value ("10000,100000"; "" for none)."""
    values = [v.strip() for v in text.split(",") if v.strip()]
    if not all(v.isdigit() and int(v) > 0 for v in values):
        fail(f"--scaling takes positive integers separated by commas, got {text!r}")
    return [int(v) for v in values]


def build_parser():
    """The argument parser of `python -m opiga_ti.bench` (docs/cli.md lists its flags)."""
    p = make_parser("python -m opiga_ti.bench", __doc__.split("\n")[0])
    p.add_argument(
        "--out",
        metavar="FILE.json",
        help="write the records as a JSON list (its folder must exist)",
    )
    add_alias(p, "--json", "out", metavar="FILE.json")
    add_arch_option(p)
    p.add_argument(
        "--trials",
        type=int,
        default=1000,
        metavar="N",
        help="trials of the paper-regime and traffic rows",
    )
    p.add_argument(
        "--duration", type=float, default=60.0, metavar="S", help="simulated seconds per case"
    )
    p.add_argument(
        "--repeat",
        type=int,
        default=3,
        metavar="K",
        help="timed runs per case, after a warm-up (the median)",
    )
    p.add_argument(
        "--reference-runs",
        type=int,
        default=3,
        metavar="K",
        help="timed runs of the reference kernel after each row (the median)",
    )
    p.add_argument("--quick", action="store_true", help="50 trials, 10 s, 1 repeat (a smoke test)")
    p.add_argument(
        "--scaling",
        default="10000,100000,1000000",
        metavar="N,N,...",
        help="robots of the scaling rows, one trial each (comma-separated; '' skips them)",
    )
    p.add_argument(
        "--scaling-steps", type=int, default=100, metavar="N", help="steps per scaling case"
    )
    p.add_argument(
        "--cars",
        type=int,
        default=10,
        metavar="N",
        help="cars per trial of the traffic rows (0: none)",
    )
    p.add_argument(
        "--scaling-cars",
        type=int,
        default=1000,
        metavar="N",
        help="cars of the Urban scaling rows' traffic twins (0: none)",
    )
    p.add_argument(
        "--regime",
        default=",".join(REGIMES),
        choices=CommaSeparated(REGIMES),
        metavar="REGIME[,REGIME]",
        help="regimes of the paper-regime rows, comma-separated; the traffic, breakdown and "
        "scaling rows run in the first",
    )
    p.add_argument(
        "--no-work",
        action="store_true",
        help="skip the paper-regime rows' work counts (their counting builds compile apart)",
    )
    add_profile_option(p)
    add_plugin_option(p)
    add_progress_option(p)
    return p


def n_rows(regimes, populations, cars: int, scaling_cars: int) -> int:
    """Rows (timed cases) a bench run prints: its progress bar's total."""
    per_population = 2 + (1 if scaling_cars else 0)
    n = len(controllers.names())
    return n * len(regimes) + (n if cars else 0) + len(PHASES) + per_population * len(populations)


def phase_share(full: dict, ablated: dict) -> float | None:
    """The share of `full`'s CPU time per robot-step that compiling a phase out saved
    (`ablated`), or None where it saved nothing: on a shared machine a run can come out
    slower by chance, and a share of 0 would then be a wrong reading, not a measure.
    CPU time rather than wall time, so that time the process waited for a core is left
    out."""
    saved = 1.0 - ablated["cpu_ns_per_robot_step"] / full["cpu_ns_per_robot_step"]
    return saved if saved > 0 else None


def _checked_args(argv):
    """The parsed flags, each checked (one-line errors) before any case runs."""
    args = build_parser().parse_args(argv)
    check_arch(args.arch)
    load_plugins(args.plugin)
    if args.out:
        check_output(args.out, make_parents=False)  # before the cases, not after them
    if args.quick:
        args.trials, args.duration, args.repeat = 50, 10.0, 1
    if min(args.trials, args.duration, args.repeat, args.reference_runs) <= 0:
        fail("--trials, --duration, --repeat and --reference-runs must be positive")
    args.regimes = [r.strip() for r in args.regime.split(",")]  # each checked by choices=
    args.populations = scaling_populations(args.scaling)
    if args.populations and args.scaling_steps <= 0:
        fail("--scaling-steps must be positive")
    if args.cars < 0 or args.scaling_cars < 0:
        fail("--cars and --scaling-cars must be >= 0")
    return args


def _paper_rows(args, regime_of, records, row) -> None:
    """Every controller in the paper-regime case, in each regime."""
    for regime in args.regimes:
        for alg in controllers.names():
            config = regime_of(cases.paper_regime(args.duration, args.trials), regime)
            rec = cases.time_case(config.replace(algorithm=alg), args.arch, args.repeat)
            rec.update(case="paper regime", regime=regime)
            if regime == args.regimes[0] and not args.no_work:  # compiled apart
                rec["work_per_robot_step"] = cases.work_case(
                    config.replace(algorithm=alg), args.arch
                )
                rec["work_trials"] = min(config.n_trials, cases.WORK_TRIALS)
            row(
                rec,
                f"{rec['case']:<24} {regime:<9} {alg:<8} "
                f"{rec['robot_steps_per_s'] / 1e6:>14.1f} {100 * rec['python_share']:>8.1f}%",
            )


def _work_table(records, say) -> None:
    """The paper-regime rows' work per robot-step (counting build), one line a row."""
    rows = [r for r in records if "work_per_robot_step" in r]
    if not rows:
        return
    names = list(rows[0]["work_per_robot_step"])
    say(
        f"\nwork per robot-step (counting build, first {rows[0]['work_trials']} trials; "
        "the same on any machine)"
    )
    say(f"{'regime':<9} {'controller':<10} " + " ".join(f"{n:>13}" for n in names))
    for r in rows:
        values = " ".join(f"{r['work_per_robot_step'][n]:>13.3f}" for n in names)
        say(f"{r['regime']:<9} {r['controller']:<10} {values}")


def _traffic_rows(args, base, row, say) -> None:
    """Every controller in the paper-regime case with `--cars` cars, against none."""
    regime = args.regimes[0]
    say(
        f"\ntraffic ({regime}): the paper-regime case with {args.cars} cars per trial, "
        "alternating with the same case without cars; medians of the pairs' ratios"
    )
    for alg in controllers.names():
        rec = cases.traffic_case(base.replace(algorithm=alg), args.cars, args.arch, args.repeat)
        rec["regime"] = regime
        row(
            rec,
            f"{'traffic':<24} {regime:<9} {alg:<8} "
            f"{rec['robot_steps_per_s'] / 1e6:>14.1f}   {rec['vs_no_cars']:.2f} x without "
            f"cars (CPU time per robot-step {rec['cpu_vs_no_cars']:.2f} x)",
        )


def _breakdown_rows(args, base, full, row, say) -> None:
    """CRW's paper-regime case with each physics phase compiled out in turn."""
    say(f"\nbreakdown (CRW, paper regime, {args.regimes[0]}): share of CPU time")
    for phase, bit in PHASES.items():
        rec = cases.time_case(base, args.arch, args.repeat, ablate=bit)
        rec.update(case=f"without {phase}", regime=args.regimes[0])
        rec["phase_share"] = phase_share(full, rec)
        share = rec["phase_share"]
        row(rec, f"  {phase:<32} " + (
            f"{100 * share:5.1f}%" if share is not None
            else "  n/a (the run without it was not cheaper: noise)"
        ))  # fmt: skip
    say(f"  {'controller sync + Python':<32} {100 * full['python_share']:5.1f}%")


def _scaling_rows(args, regime_of, row, say) -> None:
    """One trial of each `--scaling` population in RN and Urban (and with cars)."""
    say(
        f"\nscaling ({args.regimes[0]}): one trial, CRW, robots spread at the paper's density, "
        "per-step schedule"
    )
    head = f"{'robots':>9} {'env':<6} {'Mrobot-steps/s':>14} {'bytes/robot':>12}"
    say(
        f"{head} {'of it detection':>16} {'ns/robot-step':>14} {'CPU ns/robot-step':>18} "
        f"{'cores':>6}"
    )
    for n in args.populations:
        worlds = [("rn", 0), ("urban", 0)] + (
            [("urban", args.scaling_cars)] if args.scaling_cars else []
        )
        for env, cars in worlds:
            rec = cases.scaling_case(
                n, env, args.arch, args.scaling_steps, args.repeat,
                lambda c: regime_of(c, args.regimes[0]), cars=cars,
            )  # fmt: skip
            rec["regime"] = args.regimes[0]
            name = f"{env}+{cars}c" if cars else env
            row(
                rec,
                f"{n:>9} {name:<6} {rec['robot_steps_per_s'] / 1e6:>14.2f} "
                f"{rec['bytes_per_robot']:>12.0f} {rec['detection_bytes_per_robot']:>16.0f} "
                f"{1e9 / rec['robot_steps_per_s']:>14.1f} "
                f"{rec['cpu_ns_per_robot_step']:>18.1f} {rec['cores']:>6.2f}",
            )


def main(argv=None) -> int:
    args = _checked_args(argv)

    def regime_of(config, regime):
        return in_regime(config, regime, args.profile if regime == "paper" else None)

    base = regime_of(cases.paper_regime(args.duration, args.trials), args.regimes[0])
    records, references = [], []
    pinned = kernels.backend.pin_requested()
    kernels.init(args.arch)
    watch = RunWatch(args.arch, kernels.backend.threads())
    run = watch.run
    print(
        f"opiga-ti {__version__} bench on {run['cpu_model']} ({run['cores']} cores), "
        f"arch {args.arch}{', threads pinned' if pinned else ''}; median of {args.repeat}; "
        "x ref: the row's throughput over the reference kernel's, timed after it"
    )
    print(
        f"{'case':<24} {'regime':<9} {'controller':<8} {'Mrobot-steps/s':>14} {'python %':>9}"
        f" {'x ref':>6} {'cores':>6}"
    )
    rows = n_rows(args.regimes, args.populations, args.cars, args.scaling_cars)
    bar_options = dict(desc="bench", unit="row", disable=args.no_progress, dynamic_ncols=True)
    with tqdm(total=rows, **bar_options) as bar:

        def say(text: str) -> None:
            """One line of the tables on stdout, written above the bar."""
            bar.write(text, file=sys.stdout)

        def row(rec: dict, text: str) -> None:
            references.append(bench_reference.rate(args.reference_runs))
            records.append(with_reference(rec, references[-1]))
            bar.update()
            say(f"{text}  {rec['vs_reference']:>5.2f}x {rec['cores']:>5.2f}")

        _paper_rows(args, regime_of, records, row)
        _work_table(records, say)
        if args.cars:
            _traffic_rows(args, base, row, say)
        first = args.regimes[0]
        full = next(r for r in records if r["controller"] == "crw" and r["regime"] == first)
        _breakdown_rows(args, base, full, row, say)
        if args.populations:
            _scaling_rows(args, regime_of, row, say)
    watch.stop()
    reference = bench_reference.summary(references)
    print(
        f"\nreference kernel: {reference['robot_steps_per_s'] / 1e6:.2f} M robot-steps/s "
        f"(median of {reference['timings']}, {reference['min_robot_steps_per_s'] / 1e6:.2f}-"
        f"{reference['max_robot_steps_per_s'] / 1e6:.2f}), {reference['cores']:.2f} cores; "
        f"steal {watch.steal_text()}, "
        f"{run['involuntary_context_switches']} involuntary context switches"
    )
    if args.out:
        with open(args.out, "w") as fh:
            json.dump({"run": run, "reference": reference, "records": records}, fh, indent=1)
        print(f"\nwrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(run_cli(main))
