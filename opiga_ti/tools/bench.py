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

import dataclasses
import json
import statistics
import sys
import time

from tqdm import tqdm

from .. import controllers, kernels
from ..config.regimes import REGIMES, in_regime
from ..config.sim import SimConfig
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
from ..experiments.spec import scaled_layout
from ..kernels import codes
from ..results.hashing import frame_hash
from ..sim.simulator import simulate
from ..world.layouts import LayoutSpec
from . import bench_reference
from .bench_record import RunWatch, with_reference

PHASES = {
    "static rays": codes.ABLATE_RAYS,
    "robot-robot checks": codes.ABLATE_PAIRS,
    "object scan (pickup, camera)": codes.ABLATE_OBJECTS,
}


def time_case(config: SimConfig, arch: str, repeat: int, ablate: int = 0) -> dict:
    """Median wall time of `simulate(config)` after one warm-up; returns a record."""
    t0 = time.perf_counter()
    simulate(config.replace(duration_s=config.dt_s * 40), arch=arch, ablate=ablate)
    warmup_s = time.perf_counter() - t0
    walls, loops, cpus, python, hashes = [], [], [], [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = simulate(config, arch=arch, ablate=ablate)
        walls.append(time.perf_counter() - t0)
        loops.append(result.timing["total_s"])
        cpus.append(result.timing["cpu_s"])
        python.append(walls[-1] - result.timing["kernel_s"])
        hashes.append(frame_hash(result.trials))
    # Throughput over the whole call (setup included) for many-trial cases; over the
    # stepping loop for single huge trials, whose one-off setup is reported apart.
    seconds = statistics.median(loops if config.n_trials == 1 else walls)
    robot_steps = config.n_trials * config.n_robots * config.n_steps
    return {
        "controller": config.algorithm,
        "env": config.env,
        "trials": config.n_trials,
        "robots": config.n_robots,
        "steps": config.n_steps,
        "seconds": seconds,
        "robot_steps_per_s": robot_steps / seconds,
        # CPU time of all threads over the stepping loop: steadier than wall time on a
        # shared machine; cores = its ratio to the loop's wall time.
        "cpu_ns_per_robot_step": 1e9 * statistics.median(cpus) / robot_steps,
        "cores": statistics.median(c / w for c, w in zip(cpus, loops, strict=True)),
        "python_share": statistics.median(python) / statistics.median(walls),
        "setup_s": statistics.median(walls) - statistics.median(loops),
        # The warm-up: a 40-step run whose first call compiles every kernel it needs.
        "warmup_s": warmup_s,
        # One value: every timed run gave the same trials table (it must).
        "result_hash": hashes[0] if len(set(hashes)) == 1 else sorted(set(hashes)),
        "schedule": result.timing["schedule"],
        "pinned_threads": len(kernels.backend.pinned_threads()),
        "world_bytes": result.timing["world_bytes"],
        "detection_bytes": result.timing["detection_bytes"],
        "arch": arch,
    }


WORK_TRIALS = 50  # trials of the counting run behind a paper-regime row's work counts


def work_case(config: SimConfig, arch: str) -> dict:
    """Work per robot-step ({counter: count}, kernels/work.py) of the first `WORK_TRIALS`
    trials of `config`, from a counting build: deterministic, the same on any machine."""
    config = config.replace(n_trials=min(config.n_trials, WORK_TRIALS))
    work = simulate(config, arch=arch, count_work=True).timing["work"]
    robot_steps = config.n_trials * config.n_robots * config.n_steps
    return {name: count / robot_steps for name, count in work.items()}


def scaling_repeats(n: int, repeat: int) -> int:
    """Runs of a scaling case of n robots: `repeat`, and more below 10^5 robots (up to
    10x), whose runs last a fraction of a second, so one bad moment of a shared
    machine does not set their median."""
    return max(repeat, min(10 * repeat, round(repeat * 100_000 / n)))


def scaling_case(
    n: int, env: str, arch: str, n_steps: int, repeat: int, regime=None, cars: int = 0
) -> dict:
    """One trial of n robots at the paper's density; median of `scaling_repeats` runs.
    `regime`: a function that puts a config in the bench's regime (None: as built)."""
    k = (n / 15) ** 0.5
    config = SimConfig(
        env=env,
        algorithm="crw",
        n_robots=n,
        n_trials=1,
        duration_s=n_steps * 0.032,
        start="spread",
        layout=dataclasses.replace(scaled_layout(LayoutSpec(), k), cars=cars),
    )
    if regime is not None:
        config = regime(config)
    runs = scaling_repeats(n, repeat)
    rec = time_case(config, arch, runs)
    rec.update(
        case="scaling",
        bytes_per_robot=rec["world_bytes"] / n,
        detection_bytes_per_robot=rec["detection_bytes"] / n,
        repeats=runs,
        cars=cars,
    )
    return rec


def traffic_case(config: SimConfig, cars: int, arch: str, repeat: int) -> dict:
    """`config` with `cars` cars per trial against itself without, `repeat` alternating
    pairs (so a drift of the machine hits both alike); the record of the runs with cars,
    with the medians of the pairs' throughput ratio (`vs_no_cars`) and CPU-time ratio
    (`cpu_vs_no_cars`, without over with cars: above 1 is faster)."""
    with_cars = config.replace(layout=dataclasses.replace(config.layout, cars=cars))
    ratios, cpu_ratios, records = [], [], []
    for _ in range(repeat):
        free = time_case(config, arch, 1)
        rec = time_case(with_cars, arch, 1)
        ratios.append(rec["robot_steps_per_s"] / free["robot_steps_per_s"])
        cpu_ratios.append(free["cpu_ns_per_robot_step"] / rec["cpu_ns_per_robot_step"])
        records.append(rec)
    rec = sorted(records, key=lambda r: r["robot_steps_per_s"])[len(records) // 2]
    rec.update(
        case="traffic",
        cars=cars,
        vs_no_cars=statistics.median(ratios),
        cpu_vs_no_cars=statistics.median(cpu_ratios),
        pairs=len(ratios),
    )
    return rec


def paper_regime(duration_s: float, trials: int) -> SimConfig:
    return SimConfig(env="urban", n_robots=15, n_trials=trials, duration_s=duration_s)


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
            config = regime_of(paper_regime(args.duration, args.trials), regime)
            rec = time_case(config.replace(algorithm=alg), args.arch, args.repeat)
            rec.update(case="paper regime", regime=regime)
            if regime == args.regimes[0] and not args.no_work:  # compiled apart
                rec["work_per_robot_step"] = work_case(config.replace(algorithm=alg), args.arch)
                rec["work_trials"] = min(config.n_trials, WORK_TRIALS)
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
        rec = traffic_case(base.replace(algorithm=alg), args.cars, args.arch, args.repeat)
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
        rec = time_case(base, args.arch, args.repeat, ablate=bit)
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
        cases = [("rn", 0), ("urban", 0)] + (
            [("urban", args.scaling_cars)] if args.scaling_cars else []
        )
        for env, cars in cases:
            rec = scaling_case(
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

    base = regime_of(paper_regime(args.duration, args.trials), args.regimes[0])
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
