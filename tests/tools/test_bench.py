"""The benchmark CLI runs every case and writes records that add up."""

import json
import os

import pytest

from opiga_ti.controllers import names
from opiga_ti.core.cli import run_cli
from opiga_ti.tools.bench import main
from opiga_ti.tools.bench_cases import scaling_repeats


@pytest.mark.slow
def test_bench_quick_writes_every_case(tmp_path, capsys):
    out = tmp_path / "bench.json"
    args = ["--trials", "4", "--duration", "2", "--repeat", "1", "--scaling", "2000"]
    args += ["--cars", "0", "--scaling-cars", "0", "--reference-runs", "1"]  # traffic: below
    args += ["--no-work"]  # work counts: below
    rc = main([*args, "--scaling-steps", "20", "--json", str(out)])
    assert rc == 0
    written = json.loads(out.read_text())
    records = written["records"]
    cases = [r["case"] for r in records]
    n = len(names())  # every registered controller in each of the two regimes
    assert cases.count("paper regime") == 2 * n
    paper_rows = [r for r in records if r["case"] == "paper regime"]
    assert [r["regime"] for r in paper_rows] == ["paper"] * n + ["ideal"] * n
    assert {r["regime"] for r in records} == {"paper", "ideal"}
    assert sum(c.startswith("without ") for c in cases) == 3
    scaling = [r for r in records if r["case"] == "scaling"]
    assert {(r["robots"], r["env"]) for r in scaling} == {(2000, "rn"), (2000, "urban")}
    for r in records:
        assert r["robot_steps_per_s"] > 0
        assert r["robot_steps_per_s"] == r["trials"] * r["robots"] * r["steps"] / r["seconds"]
    assert all(r["schedule"] == "per_step" and r["bytes_per_robot"] > 0 for r in scaling)
    # Detection and collision-stop state: 12 bytes per robot slot (a vec2 and an i32).
    for r in scaling:
        assert r["detection_bytes"] % 12 == 0 and r["detection_bytes"] >= 12 * r["robots"]
        assert r["detection_bytes_per_robot"] == r["detection_bytes"] / r["robots"]
        assert r["detection_bytes_per_robot"] < r["bytes_per_robot"]
    # CPU time of all threads: positive, and no more cores busy than the machine has.
    assert all(r["cpu_ns_per_robot_step"] > 0 for r in scaling)
    assert all(0 < r["cores"] <= (os.cpu_count() or 1) + 0.25 for r in scaling)
    assert all(r["repeats"] == 10 for r in scaling)  # 2000 robots: 10x --repeat 1
    printed = capsys.readouterr().out
    assert "scaling (paper): one trial" in printed
    # Each row carries the reference timing after it, its ratio and its result hash.
    for r in records:
        assert r["vs_reference"] == r["robot_steps_per_s"] / r["reference_robot_steps_per_s"]
        assert isinstance(r["result_hash"], str) and len(r["result_hash"]) == 16
        assert r["warmup_s"] > 0
    assert not any("work_per_robot_step" in r for r in records)  # --no-work
    ref = written["reference"]
    assert ref["timings"] == len(records)
    assert ref["min_robot_steps_per_s"] <= ref["robot_steps_per_s"] <= ref["max_robot_steps_per_s"]
    assert isinstance(ref["checksum"], str)  # the same workload every time
    run = written["run"]
    for key in ("cpu_model", "cores", "threads", "taichi", "llvm", "commit", "started"):
        assert key in run
    assert run["involuntary_context_switches"] >= 0 and run["wall_s"] > 0
    assert run["steal_s"] is None or run["steal_s"] >= 0


@pytest.mark.long
@pytest.mark.slow
def test_a_traffic_row_pairs_runs_with_and_without_cars():
    from opiga_ti.tools.bench_cases import paper_regime, traffic_case

    rec = traffic_case(paper_regime(1.0, 4).replace(algorithm="crw"), 3, "cpu", 2)
    assert rec["case"] == "traffic" and rec["cars"] == 3 and rec["pairs"] == 2
    assert rec["vs_no_cars"] > 0 and rec["cpu_vs_no_cars"] > 0


def test_small_scaling_cases_repeat_more():
    counts = [scaling_repeats(n, 3) for n in (1000, 10_000, 30_000, 100_000, 10**6)]
    assert counts == [30, 30, 10, 3, 3]


def test_bench_rejects_a_non_positive_count(capsys):
    assert run_cli(main, ["--repeat", "0"]) == 2
    assert capsys.readouterr().err.startswith("error: ")


@pytest.mark.parametrize(
    "flags", [["--scaling", "abc"], ["--scaling", "1000,-5"], ["--scaling-steps", "0"]]
)
def test_bench_rejects_bad_scaling_flags_before_running(flags, capsys):
    assert run_cli(main, flags) == 2
    captured = capsys.readouterr()
    assert captured.err.startswith("error: ") and captured.err.count("\n") == 1
    assert captured.out == ""  # no case ran


def test_a_phase_share_is_the_cpu_time_it_saves_or_none_within_noise():
    from opiga_ti.tools.bench import phase_share

    full = {"cpu_ns_per_robot_step": 100.0, "seconds": 1.0}
    assert phase_share(full, {"cpu_ns_per_robot_step": 75.0, "seconds": 2.0}) == 0.25
    assert phase_share(full, {"cpu_ns_per_robot_step": 110.0, "seconds": 0.5}) is None


def test_the_same_config_gives_the_same_result_hash_and_another_a_different_one():
    from opiga_ti import SimConfig, simulate
    from opiga_ti.results.hashing import frame_hash as result_hash

    config = SimConfig(env="rn", algorithm="crw", n_robots=3, n_trials=2, duration_s=1.0)
    first, again = (result_hash(simulate(config).trials) for _ in range(2))
    other = result_hash(simulate(config.replace(seed=config.seed + 1)).trials)
    assert first == again != other


def test_the_reference_kernel_runs_the_same_workload_every_time():
    from opiga_ti.tools import bench_reference

    a, b = bench_reference.rate(runs=1), bench_reference.rate(runs=1)
    assert a["checksum"] == b["checksum"] and a["robot_steps_per_s"] > 0
    summary = bench_reference.summary([a, b])
    assert summary["checksum"] == a["checksum"] and summary["timings"] == 2
    assert summary["trials"] * summary["robots"] == 1024 * 15
    changed = dict(b, checksum="0")
    assert isinstance(bench_reference.summary([a, changed])["checksum"], list)


def test_a_paper_row_gets_its_work_per_robot_step():
    """Without --no-work, the first regime's paper-regime rows carry their work per
    robot-step from a counting build: every counter, and the all-pairs loop's
    n (n - 1) / 2 pair tests per trial-step; the table prints them."""
    from opiga_ti.kernels import WORK_NAMES

    from opiga_ti.tools.bench import _work_table
    from opiga_ti.tools.bench_cases import paper_regime, work_case

    work = work_case(paper_regime(1.0, 4).replace(algorithm="crw"), "cpu")
    assert set(work) == set(WORK_NAMES)
    assert work["pair_tests"] == pytest.approx((15 - 1) / 2)
    lines = []
    _work_table([{"regime": "paper", "controller": "crw", "work_per_robot_step": work,
                  "work_trials": 4}], lines.append)  # fmt: skip
    assert lines[0].startswith("\nwork per robot-step (counting build, first 4 trials")
    assert "crw" in lines[-1] and len(lines) == 3
