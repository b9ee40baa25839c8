"""The bench's timed cases: one configuration timed after a warm-up (`time_case`), its
work counts from a counting build (`work_case`), one huge trial (`scaling_case`) and a
case with cars against itself without (`traffic_case`). Each returns a JSON record;
`python -m opiga_ti.bench` (opiga_ti.tools.bench) runs them and prints the tables."""

from __future__ import annotations

import dataclasses
import statistics
import time

from .. import kernels
from ..config.sim import SimConfig
from ..experiments.spec import scaled_layout
from ..results.hashing import frame_hash
from ..sim.simulator import simulate
from ..world.layouts import LayoutSpec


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
