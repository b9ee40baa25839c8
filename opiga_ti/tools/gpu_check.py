"""One-shot GPU check: `python -m opiga_ti.tools.gpu_check --arch cuda --out FILE.json`.

Whoever has a GPU for a few minutes gets every number in one call and one JSON file:

1. tests: the GPU-marked tests (`pytest -m vulkan`, with `OPIGA_GPU_ARCH` set to the
   arch: every controller, world kind, cars and nests trial for trial against cpu, the
   counter hash and the cell list bit for bit), when the tests are installed beside
   the package;
2. agreement: the cases of `opiga_ti.tools.backends` on cpu and on the arch, each in a
   subprocess, compared trial for trial and by paired equivalence tests;
3. bench: the paper-regime rows (every controller) and the scaling rows (one trial of
   10^4 to 10^6 robots, 10^7 when the device memory holds it), each with its compile
   (first run) and steady (median of repeats) times.

Sized to finish within 10 minutes on a GPU. `--software` shrinks every stage for a
software device such as Mesa's lavapipe (a dry run of the GPU path on a CPU; its
figures are not GPU figures).
"""

from __future__ import annotations

import json
import os
import platform
import re
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from tqdm import tqdm

from ..core import machine
from ..core.cli import (
    add_arch_option,
    add_progress_option,
    check_arch,
    check_output,
    fail,
    make_parser,
    run_cli,
)
from ..core.version import __version__
from . import backends

ROOT = Path(__file__).resolve().parents[2]  # the checkout, where tests/ lives
GPU_ARCH_ENV = "OPIGA_GPU_ARCH"


@dataclass(frozen=True)
class Plan:
    """What each stage runs: the agreement's size, the paper-regime rows (trials,
    simulated seconds, controllers, repeats) and the scaling rows (robots, steps)."""

    agreement: str
    paper_trials: int
    paper_duration_s: float
    paper_controllers: tuple
    repeat: int
    scaling: tuple
    scaling_steps: int


PLANS = {
    "gpu": Plan(
        "full",
        1000,
        60.0,
        ("opiga", "crw", "levy", "las", "scaam"),
        3,
        (10_000, 100_000, 1_000_000, 10_000_000),
        100,
    ),  # fmt: skip
    # A software device is some 10^3 times slower than a GPU: a dry run of every stage.
    "software": Plan("dry", 20, 1.0, ("crw",), 1, (10_000,), 5),
}


def device_name(arch: str) -> str:
    """The device's name: nvidia-smi's for CUDA; for Vulkan the one Taichi picks (from
    its trace log, in a subprocess); 'unknown' where neither says."""
    if arch == "cuda":
        cmd = ["nvidia-smi", "--query-gpu=name,memory.total", "--format=csv,noheader"]
    elif arch == "vulkan":
        code = "import taichi as ti; ti.init(arch=ti.vulkan, log_level=ti.TRACE)"
        cmd = [sys.executable, "-c", code]
    else:
        return platform.processor() or platform.machine()
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    except (OSError, subprocess.TimeoutExpired):
        return "unknown"
    text = done.stdout + done.stderr
    if arch == "vulkan":
        found = re.search(r'Vulkan Device "(.+?)" supports', text)
        return found.group(1) if found else "unknown"
    return text.strip().splitlines()[0] if text.strip() else "unknown"


def device_memory_bytes(arch: str) -> int | None:
    """Total device memory (CUDA, from nvidia-smi), or None where not known."""
    if arch != "cuda":
        return None
    cmd = ["nvidia-smi", "--query-gpu=memory.total", "--format=csv,noheader,nounits"]
    try:
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=60).stdout
        return int(float(out.split()[0]) * 2**20)
    except (OSError, subprocess.TimeoutExpired, ValueError, IndexError):
        return None


def run_tests(arch: str) -> dict:
    """The GPU-marked tests in a subprocess: exit status, counts and seconds."""
    if not (ROOT / "tests").is_dir():
        return {"ran": False, "why": "the tests are not installed beside the package"}
    env = dict(os.environ, **{GPU_ARCH_ENV: arch})
    cmd = [sys.executable, "-m", "pytest", "-q", "-m", "vulkan", "-p", "no:cacheprovider",
           "-rs", "tests/tools/test_vulkan.py"]  # fmt: skip
    t0 = time.perf_counter()
    done = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
    lines = done.stdout.strip().splitlines()
    return {
        "ran": True,
        "exit_status": done.returncode,
        "summary": lines[-1] if lines else done.stderr.strip()[-300:],
        "seconds": time.perf_counter() - t0,
    }


def _timed_case(config, arch: str, repeat: int) -> dict:
    """Compile time (the first run's wall time less a steady run's) and the steady
    throughput (median of `repeat` runs) of one bench case."""
    from .bench_cases import time_case  # noqa: PLC0415  (starts Taichi: after the subprocesses)

    t0 = time.perf_counter()
    rec = time_case(config, arch, repeat)  # its warm-up run compiles
    rec["first_call_s"] = time.perf_counter() - t0 - repeat * rec["seconds"]
    return rec


def bench_rows(arch: str, plan: Plan, say) -> list[dict]:
    """The paper-regime and scaling rows on `arch` (this process starts it)."""
    from ..config.regimes import in_regime  # noqa: PLC0415
    from .bench_cases import paper_regime, scaling_case  # noqa: PLC0415

    rows = []
    base = in_regime(paper_regime(plan.paper_duration_s, plan.paper_trials), "paper")
    for alg in plan.paper_controllers:
        rec = _timed_case(base.replace(algorithm=alg), arch, plan.repeat)
        rec.update(case="paper regime", regime="paper")
        rows.append(rec)
        say(f"paper regime {alg:<6} {rec['robot_steps_per_s'] / 1e6:9.2f} Mrobot-steps/s")
    memory = device_memory_bytes(arch)
    for n in plan.scaling:
        if n >= 10_000_000 and (memory is None or n * 400 > 0.8 * memory):
            rows.append({"case": "scaling", "robots": n, "skipped": "device memory"})
            continue
        t0 = time.perf_counter()
        rec = scaling_case(n, "rn", arch, plan.scaling_steps, plan.repeat,
                           lambda c: in_regime(c, "paper"))  # fmt: skip
        rec["first_call_s"] = time.perf_counter() - t0 - rec["repeats"] * rec["seconds"]
        rows.append(rec)
        say(f"scaling {n:>9} robots {rec['robot_steps_per_s'] / 1e6:9.2f} Mrobot-steps/s")
    return rows


def build_parser():
    p = make_parser("python -m opiga_ti.tools.gpu_check", __doc__.split("\n")[0])
    add_arch_option(p)
    p.add_argument("--out", metavar="FILE.json", help="the check's record (required to run)")
    p.add_argument(
        "--table",
        metavar="FILE.json",
        help="print the agreement and bench tables of a record written before; run nothing",
    )
    p.add_argument(
        "--software",
        action="store_true",
        help="smaller stages for a software device (lavapipe): a dry run, not GPU figures",
    )
    p.add_argument("--skip-tests", action="store_true", help="leave out the pytest stage")
    add_progress_option(p)
    return p


def bench_table(rows: list[dict]) -> str:
    """The bench rows of a record as a Markdown table."""
    lines = [
        "| case | controller | trials x robots | steps | first call (s) | steady (s) "
        "| Mrobot-steps/s |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        if "skipped" in r:
            lines.append(
                f"| {r['case']} | crw | 1 x {r['robots']} | | skipped: {r['skipped']} | | |"
            )
            continue
        lines.append(
            f"| {r['case']} | {r['controller']} | {r['trials']} x {r['robots']} | {r['steps']} "
            f"| {r['first_call_s']:.1f} | {r['seconds']:.2f} | {r['robot_steps_per_s'] / 1e6:.3f} |"
        )
    return "\n".join(lines)


def print_tables(path: str) -> int:
    """`--table`: the tables of a record written before."""
    try:
        with open(path) as fh:
            record = json.load(fh)
    except (OSError, ValueError) as exc:
        fail(f"cannot read {path}: {exc}")
    print(f"{record['date']}, {record['arch']} on {record['device']}, host {record['host_cpu']}")
    print(backends.markdown_table(record["agreement"]))
    print()
    print(bench_table(record["bench"]))
    return 0


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    if args.table:
        return print_tables(args.table)
    if not args.out:
        fail("--out FILE.json is required (or --table FILE.json to print a record)")
    check_arch(args.arch)
    if args.arch == "cpu":
        fail("--arch must name a GPU backend (cuda or vulkan); cpu is the reference")
    check_output(args.out, make_parents=False)
    plan = PLANS["software" if args.software else "gpu"]
    record = {
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "version": __version__,
        "arch": args.arch,
        "device": device_name(args.arch),
        "host_cpu": machine.cpu_model(),
        "host_cores": machine.cores(),
        "plan": "software" if args.software else "gpu",
    }
    t_start = time.perf_counter()
    with tqdm(total=3, desc="gpu check", unit="stage", disable=args.no_progress) as bar:

        def say(text: str) -> None:
            bar.write(text, file=sys.stdout)

        record["tests"] = {"ran": False, "why": "--skip-tests"}
        if not args.skip_tests:
            record["tests"] = run_tests(args.arch)
            say(f"tests: {record['tests'].get('summary', record['tests'].get('why'))}")
        bar.update()
        record["agreement"] = backends.agreement(args.arch, size_name=plan.agreement)
        say(f"agreement: every case agrees: {record['agreement']['all_agree']}")
        bar.update()
        record["bench"] = bench_rows(args.arch, plan, say)
        bar.update()
    record["seconds"] = time.perf_counter() - t_start
    with open(args.out, "w") as fh:
        json.dump(record, fh, indent=1)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(run_cli(main))
