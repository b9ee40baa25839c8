"""Throughput benchmarks: `python -m opiga_ti.bench [--json FILE] [--quick]`.

Cases (all on one machine, one run, so ratios compare):
- paper regime: 1000 trials x 15 robots, Urban, full physics, every controller;
- breakdown: the same CRW case with one physics phase compiled out at a time
  (static rays, robot-robot checks, object scan); a phase's share is the time it
  removes. Controller sync and Python are timed directly.

Each case is timed `--repeat` times after a warm-up run (which compiles); the
median is reported.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import time

from . import __version__
from .cli import fail, run_cli
from .config import ALGORITHMS, SimConfig
from .kernels import codes
from .simulator import simulate

PHASES = {
    "static rays": codes.ABLATE_RAYS,
    "robot-robot checks": codes.ABLATE_PAIRS,
    "object scan (pickup, camera)": codes.ABLATE_OBJECTS,
}


def time_case(config: SimConfig, arch: str, repeat: int, ablate: int = 0) -> dict:
    """Median wall time of `simulate(config)` after one warm-up; returns a record."""
    simulate(config.replace(duration_s=config.dt_s * 40), arch=arch, ablate=ablate)
    walls, kernel, python = [], [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = simulate(config, arch=arch, ablate=ablate)
        walls.append(time.perf_counter() - t0)
        kernel.append(result.timing["kernel_s"])
        python.append(walls[-1] - result.timing["kernel_s"])
    seconds = statistics.median(walls)
    robot_steps = config.n_trials * config.n_robots * config.n_steps
    return {
        "controller": config.algorithm,
        "env": config.env,
        "trials": config.n_trials,
        "robots": config.n_robots,
        "steps": config.n_steps,
        "seconds": seconds,
        "robot_steps_per_s": robot_steps / seconds,
        "python_share": statistics.median(python) / seconds,
        "schedule": result.timing["schedule"],
        "arch": arch,
    }


def paper_regime(duration_s: float, trials: int) -> SimConfig:
    return SimConfig(env="urban", n_robots=15, n_trials=trials, duration_s=duration_s)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m opiga_ti.bench", description=__doc__.split("\n")[0])
    p.add_argument("--json", metavar="FILE", help="write the records as a JSON list")
    p.add_argument("--arch", default="cpu", choices=("cpu", "cuda", "vulkan"))
    p.add_argument("--trials", type=int, default=1000)
    p.add_argument("--duration", type=float, default=60.0, help="simulated seconds per case")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--quick", action="store_true", help="50 trials, 10 s, 1 repeat (smoke test)")
    p.error = fail
    args = p.parse_args(argv)
    if args.quick:
        args.trials, args.duration, args.repeat = 50, 10.0, 1
    if args.trials <= 0 or args.duration <= 0 or args.repeat <= 0:
        fail("--trials, --duration and --repeat must be positive")
    base = paper_regime(args.duration, args.trials)
    records = []
    print(
        f"opiga-ti {__version__} bench on {platform.processor() or platform.machine()}, "
        f"arch {args.arch}; median of {args.repeat}"
    )
    print(f"{'case':<34} {'controller':<8} {'Mrobot-steps/s':>14} {'python %':>9}")
    for alg in ALGORITHMS:
        rec = time_case(base.replace(algorithm=alg), args.arch, args.repeat)
        rec["case"] = "paper regime"
        records.append(rec)
        print(
            f"{rec['case']:<34} {alg:<8} {rec['robot_steps_per_s'] / 1e6:>14.1f} "
            f"{100 * rec['python_share']:>8.1f}%"
        )
    full = next(r for r in records if r["controller"] == "crw")
    print("\nbreakdown (CRW, paper regime): share of wall time")
    for phase, bit in PHASES.items():
        rec = time_case(base, args.arch, args.repeat, ablate=bit)
        rec["case"] = f"without {phase}"
        records.append(rec)
        share = max(0.0, 1.0 - rec["seconds"] / full["seconds"])
        rec["phase_share"] = share
        print(f"  {phase:<32} {100 * share:5.1f}%")
    print(f"  {'controller sync + Python':<32} {100 * full['python_share']:5.1f}%")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(records, fh, indent=1)
        print(f"\nwrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(run_cli(main))
