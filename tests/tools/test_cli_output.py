"""stdout holds only a command's own output, and a reader that goes away ends it quietly."""

import subprocess
import sys

import pytest

from opiga_ti.__main__ import MODULES


def test_taichis_start_up_banner_stays_off_stdout():
    code = "from opiga_ti import kernels; kernels.init('cpu'); print('only this')"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout == "only this\n"


@pytest.mark.parametrize("command", [["opiga_ti.sweep", "--list"], ["opiga_ti", "--help"]])
def test_a_closed_pipe_ends_the_command_quietly(command):
    proc = subprocess.Popen(
        [sys.executable, "-m", *command],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    proc.stdout.close()  # the reader is gone before the listing is written (`| head -0`)
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 141  # 128 + SIGPIPE, as a C tool reports it
    assert err == ""


COMMANDS = ("sweep", "bench", "calibrate", "figures", "render")


@pytest.mark.parametrize("command", COMMANDS)
def test_every_command_tells_its_version_and_its_defaults(command, capsys):
    import importlib

    from opiga_ti.core.version import __version__

    main = importlib.import_module(MODULES[command]).main
    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0
    assert capsys.readouterr().out == f"opiga-ti {__version__}\n"
    with pytest.raises(SystemExit):
        main(["--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert ("(default: " in text) == (command != "figures")  # figures: a folder, no options
    assert "(default: None)" not in text and "(default: [])" not in text


def _listing(capsys, *flags) -> dict[str, tuple[int, int]]:
    """experiment -> (cells, trials) of `sweep --list` with these flags."""
    from opiga_ti.core.cli import run_cli
    from opiga_ti.tools.sweep import main

    capsys.readouterr()
    assert run_cli(main, ["--list", *flags]) == 0
    sizes = {}
    for line in capsys.readouterr().out.splitlines():
        words = line.split()
        if "trials" in words:
            k = words.index("trials")
            sizes[words[0]] = (int(words[k - 3]), int(words[k - 1]))
    return sizes


def test_the_listing_shows_the_sweep_the_config_file_and_trials_make(tmp_path, capsys):
    plain = _listing(capsys)
    assert plain["comparison"] == (45, 2250) and plain["encounters"] == (1, 50)
    config = tmp_path / "grids.toml"
    config.write_text('[sweep]\ncomparison_populations = [15]\nalgorithms = ["crw", "levy"]\n')
    sized = _listing(capsys, "--config", str(config))
    assert sized["comparison"] == (2 * 3, 2 * 3 * 50)  # 2 algorithms x 3 environments
    assert sized["encounters"] == plain["encounters"]
    one = _listing(capsys, "--config", str(config), "--trials", "1")
    assert one["comparison"] == (6, 6) and one["encounters"] == (1, 1)
    assert all(trials == cells for cells, trials in one.values())


def test_a_bad_config_file_is_refused_by_the_listing_too(tmp_path, capsys):
    from opiga_ti.core.cli import run_cli
    from opiga_ti.tools.sweep import main

    (tmp_path / "bad.toml").write_text("n_robots = 10\n")
    assert run_cli(main, ["--list", "--config", str(tmp_path / "bad.toml")]) == 2
    assert "config key 'n_robots' is not used by a sweep" in capsys.readouterr().err


def _fake_case(config, arch, repeat, ablate=0):
    """A bench record of `bench_cases.time_case`'s keys, without running anything."""
    steps = config.n_trials * config.n_robots * config.n_steps
    return {
        "controller": config.algorithm, "env": config.env, "trials": config.n_trials,
        "robots": config.n_robots, "steps": config.n_steps, "seconds": 1.0 + ablate,
        "robot_steps_per_s": steps / (1.0 + ablate), "cpu_ns_per_robot_step": 1.0,
        "cores": 1.0, "python_share": 0.1, "setup_s": 0.0, "schedule": "fused",
        "pinned_threads": 0, "world_bytes": 1000, "detection_bytes": 12, "arch": arch,
    }  # fmt: skip


@pytest.mark.parametrize("progress", [True, False])
def test_bench_shows_a_bar_over_its_rows_on_stderr(progress, tmp_path, monkeypatch, capsys):
    import json

    from opiga_ti import controllers
    from opiga_ti.tools import bench

    monkeypatch.setattr(bench.cases, "time_case", _fake_case)
    reference = {"robot_steps_per_s": 1e7, "cpu_ns_per_robot_step": 1.0, "cores": 1.0}
    monkeypatch.setattr(bench.bench_reference, "rate", lambda runs: dict(reference, checksum="c"))
    flags = ["--scaling", "1000", "--no-work", "--out", str(tmp_path / "b.json")]
    capsys.readouterr()
    assert bench.main(flags + ([] if progress else ["--no-progress"])) == 0
    out, err = capsys.readouterr()
    rows = bench.n_rows(["paper", "ideal"], [1000], 10, 1000)
    assert rows == len(json.loads((tmp_path / "b.json").read_text())["records"])
    assert rows == 2 * len(controllers.names()) + len(controllers.names()) + 3 + 3
    assert "breakdown (CRW" in out and f"{rows}/{rows}" not in out  # the table: stdout only
    if progress:
        assert f"{rows}/{rows}" in err and "bench" in err
    else:
        assert err == ""


def test_render_and_figures_take_no_progress(tmp_path, monkeypatch):
    from opiga_ti.figures import build as figures
    from opiga_ti.tools import render

    seen = []
    monkeypatch.setattr(render, "render_trial", lambda *a, **k: seen.append(k["progress"]))
    monkeypatch.setattr(figures, "build_all", lambda run, progress: seen.append(progress) or {
        "written": [], "skipped": {}, "report": "r.md"})  # fmt: skip
    out = str(tmp_path / "x.gif")
    for argv in ([], ["--no-progress"]):
        render.main(["--duration", "1", "--out", out, *argv])
        figures.main([str(tmp_path), *argv])
    assert seen == [True, True, False, False]


def test_old_spellings_stay_hidden_aliases():
    from opiga_ti.tools import bench, render

    args = render.build_parser().parse_args(["--every", "7"])
    assert args.trace_every == 7
    assert render.build_parser().parse_args(["--trace-every", "5"]).trace_every == 5
    assert bench.build_parser().parse_args(["--json", "b.json"]).out == "b.json"
    assert "--every" not in render.build_parser().format_help()
    assert "--json" not in bench.build_parser().format_help()


@pytest.mark.parametrize(
    "command, argv, message",
    [
        ("sweep", ["--preset", "fast"], "unknown preset 'fast'; choose one of paper, quick"),
        ("sweep", ["--regime", "webots"], "unknown regime 'webots'; choose one of paper, ideal"),
        ("render", ["--arch", "tpu"], "unknown arch 'tpu'; choose one of cpu, cuda, vulkan"),
        ("bench", ["--regime", "paper,x"], "unknown regime 'x'; choose one of paper, ideal"),
        ("calibrate", ["--regime", "x"], "unknown regime 'x'; choose one of paper, ideal"),
    ],
)  # fmt: skip
def test_a_value_outside_the_choices_is_the_projects_one_line_error(command, argv, message, capsys):
    import importlib

    from opiga_ti.core.cli import run_cli

    main = importlib.import_module(MODULES[command]).main
    assert run_cli(main, argv) == 2
    assert capsys.readouterr().err == f"error: {message}\n"


def test_a_results_repr_is_a_short_summary():
    from opiga_ti import SimConfig, simulate

    config = SimConfig(env="urban", algorithm="opiga", n_robots=3, n_trials=2, duration_s=1.0)
    result = simulate(config.replace(trace_every=10))
    text = repr(result)
    assert result.config == config.replace(trace_every=10)
    assert len(text) < 300 and "DataFrame" not in text and "\n" not in text
    for words in ("env='urban'", "algorithm='opiga'", "robots=3", "trials=2", "duration_s=1"):
        assert words in text
    frames = len(result.trace) // (2 * 3)
    assert frames > 1
    assert f"trials 2, robots 6, generations {len(result.generations)}" in text
    assert f"trace {2 * 3 * frames}, objects {len(result.objects)}, cars -" in text
