"""The sweep CLI: outputs, resuming after a kill, refusing a changed config, bad input."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from opiga_ti.core.cli import run_cli
from opiga_ti.tools.sweep import main

SMALL = """
duration_s = 20.0
[sweep]
algorithms = ["crw", "levy", "opiga"]
envs = ["rn", "pl"]
comparison_populations = [3, 4]
comparison_trials = 2
"""

TRIAL_COLUMNS = {
    "experiment",
    "env",
    "algorithm",
    "population",
    "learning_time_s",
    "env_seed",
    "arena_side_m",
    "trial",
    "seed",
    "collected",
    "collisions",
    "encounters",
    "phase",
    "time_to_half_s",
    "pickups",
    "objects",
}


def _config(tmp_path, text=SMALL, name="small.toml"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def _sweep(*args):
    return run_cli(main, ["--no-progress", "--no-figures", *args])


@pytest.mark.slow
def test_a_small_grid_end_to_end_with_its_schema(tmp_path):
    out = tmp_path / "run"
    cfg = _config(tmp_path)
    assert _sweep("--experiment", "comparison", "--config", cfg, "--out", str(out)) == 0
    exp = out / "comparison"
    trials = pd.read_parquet(exp / "trials.parquet")
    assert TRIAL_COLUMNS <= set(trials.columns)
    assert len(trials) == 3 * 2 * 2 * 2
    assert set(trials["algorithm"]) == {"crw", "levy", "opiga"}
    gens = pd.read_parquet(exp / "generations.parquet")
    assert set(gens["algorithm"]) == {"opiga"}
    assert {"generation", "robot", "mate", "encounters_fitter", "gene_speed"} <= set(gens.columns)
    manifest = json.loads((exp / "manifest.json").read_text())
    assert manifest["status"] == "complete"
    for key in (
        "resolved_config",
        "package_version",
        "git_revision",
        "taichi_version",
        "arch",
        "started",
        "finished",
        "robot_steps",
        "seeds",
    ):
        assert key in manifest
    assert manifest["robot_steps"] == int((trials["population"] * 625).sum())
    assert sorted(p.name for p in (exp / "layouts").iterdir()) == ["pl-11.json", "rn-11.json"]
    trace_run = tmp_path / "traced"
    args = ["--experiment", "comparison", "--config", cfg, "--trials", "1", "--trace-every", "31"]
    assert _sweep(*args, "--out", str(trace_run)) == 0
    trace = pd.read_parquet(trace_run / "comparison" / "trace.parquet")
    assert {
        "algorithm",
        "env",
        "population",
        "trial",
        "robot",
        "step",
        "x",
        "y",
        "heading",
        "state",
    } <= set(trace.columns)
    assert sorted(trace["step"].unique())[:2] == [0, 31]
    assert len(trace.groupby(["algorithm", "env", "population", "trial", "robot"])) == 3 * 2 * 7
    # The same command again resumes and changes nothing.
    assert _sweep("--experiment", "comparison", "--config", cfg, "--out", str(out)) == 0
    pd.testing.assert_frame_equal(trials, pd.read_parquet(exp / "trials.parquet"))


@pytest.mark.slow
def test_fewer_trials_reproduce_the_first_trials_of_more(tmp_path):
    cfg = _config(tmp_path)
    for n in (1, 2):
        args = ["--experiment", "comparison", "--config", cfg, "--trials", str(n)]
        assert _sweep(*args, "--out", str(tmp_path / f"n{n}")) == 0
    one = pd.read_parquet(tmp_path / "n1" / "comparison" / "trials.parquet")
    two = pd.read_parquet(tmp_path / "n2" / "comparison" / "trials.parquet")
    two = two[two["trial"] == 0].reset_index(drop=True)
    pd.testing.assert_frame_equal(one, two)


@pytest.mark.slow
def test_a_changed_config_is_refused_unless_forced(tmp_path, capsys):
    out = str(tmp_path / "run")
    cfg = _config(tmp_path)
    assert _sweep("--experiment", "comparison", "--config", cfg, "--out", out) == 0
    capsys.readouterr()
    changed = _config(tmp_path, SMALL.replace("duration_s = 20.0", "duration_s = 10.0"), "b.toml")
    assert _sweep("--experiment", "comparison", "--config", changed, "--out", out) == 2
    err = capsys.readouterr().err.strip()
    assert "different configuration" in err and "--force" in err and "\n" not in err
    assert _sweep("--experiment", "comparison", "--config", changed, "--out", out, "--force") == 0


# Four chunks (two controllers x two populations): a kill can fall between them.
KILLED = SMALL.replace('"crw", "levy", "opiga"', '"crw", "opiga"')


@pytest.mark.slow
def test_a_killed_sweep_resumes_to_the_same_tables(tmp_path):
    cfg = _config(tmp_path, KILLED)
    flags = ["--experiment", "comparison", "--config", cfg, "--no-progress", "--no-figures"]
    args = [sys.executable, "-m", "opiga_ti.sweep", *flags]
    whole = tmp_path / "whole"  # uninterrupted: in this process (the kill needs its own)
    assert run_cli(main, [*flags, "--out", str(whole)]) == 0
    cut = tmp_path / "cut"
    proc = subprocess.Popen(
        [*args, "--out", str(cut)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    chunks = cut / "comparison" / "chunks"
    deadline = time.time() + 300
    while time.time() < deadline and len(list(chunks.glob("*.trials.parquet"))) < 2:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    finished = len(list(chunks.glob("*.trials.parquet")))
    assert 2 <= finished < 4, finished  # killed mid-run, after some chunks
    assert not (cut / "comparison" / "trials.parquet").exists()
    subprocess.run([*args, "--out", str(cut)], check=True, timeout=600, capture_output=True)
    for table in ("trials", "generations"):
        a = pd.read_parquet(whole / "comparison" / f"{table}.parquet")
        b = pd.read_parquet(cut / "comparison" / f"{table}.parquet")
        pd.testing.assert_frame_equal(a, b)


@pytest.mark.parametrize(
    "args, words",
    [
        (["--experiment", "nope"], "unknown experiment 'nope'"),
        (["--bogus"], "unrecognized arguments"),
        (["--trials", "0"], "--trials must be positive"),
        (["--trials", "x"], "invalid int value"),
        (["--arch", "tpu"], "unknown arch 'tpu'"),
        (["--preset", "huge"], "unknown preset 'huge'"),
        (["--trace-every", "-1"], "--trace-every"),
    ],
)
def test_bad_flags_give_one_line_errors(args, words, capsys):
    assert _sweep(*args) == 2
    err = capsys.readouterr().err
    assert words in err and err.count("\n") == 1 and "Traceback" not in err


@pytest.mark.parametrize(
    "text, words",
    [
        ("duration_s = [", "not valid TOML"),
        ("durations = 3", "unknown config key 'durations'"),
        ("[robot]\nradius = 0.1", "unknown config key 'robot.radius'"),
        ("[sweep]\npopulations = [5]", "unknown config key 'sweep.populations'"),
        ("n_robots = 0", "config key 'n_robots' is not used by a sweep"),
        ("[robot]\nradius_m = 0.0", "robot.radius_m must be positive"),
        ("duration_s = -5.0", "duration_s must be positive"),
        ("[sweep]\nenvs = ['forest']", "unknown 'forest'"),
        ("duration_s = 'long'", "duration_s must be a number"),
        ("[layout]\nn_objects = 100000", "cannot place 100000 objects"),
        (
            "[sweep]\ncomparison_populations = [3000]\nenvs = ['rn']\nalgorithms = ['crw']",
            "cannot place 3000 robots",
        ),
    ],
)
def test_bad_config_files_give_one_line_errors(tmp_path, text, words, capsys):
    cfg = _config(tmp_path, text)
    code = _sweep("--experiment", "comparison", "--config", cfg, "--out", str(tmp_path / "o"))
    err = capsys.readouterr().err
    assert code == 2
    assert words in err and err.count("\n") == 1 and "Traceback" not in err, err


def test_an_unwritable_output_folder_is_a_one_line_error(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    assert _sweep("--experiment", "behaviour", "--preset", "quick", "--out", str(blocker)) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1 and str(blocker) in err


def test_a_missing_config_file_and_list(tmp_path, capsys):
    assert _sweep("--config", str(tmp_path / "none.toml")) == 2
    assert "not found" in capsys.readouterr().err
    assert run_cli(main, ["--list"]) == 0
    listing = capsys.readouterr().out
    for name in ("learning-time", "comparison", "generalization", "behaviour", "encounters"):
        assert name in listing


@pytest.mark.skipif(shutil.which("nvidia-smi") is not None, reason="a GPU is present")
def test_the_cli_runs_as_a_module_with_a_one_line_error():
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "opiga_ti.sweep",
            "--arch",
            "cuda",
            "--experiment",
            "behaviour",
            "--preset",
            "quick",
            "--out",
            "/tmp/x-none",
            "--no-progress",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 2
    assert done.stderr.strip().startswith("error: arch 'cuda' is not available")
    assert done.stderr.strip().count("\n") == 0
    assert not Path("/tmp/x-none").exists()
