"""Run folders never lose a row: chunk names, planned row counts, resuming after a kill at
any point, and figures refusing a run whose tables do not match its manifest."""

import json
import tempfile
from pathlib import Path

import pandas as pd
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from opiga_ti.config.regimes import in_regime
from opiga_ti.config.sim import SimConfig
from opiga_ti.core.cli import run_cli
from opiga_ti.core.values import read_toml
from opiga_ti.experiments import chunks as chunking
from opiga_ti.experiments.spec import Cell, experiment_names, setting_column
from opiga_ti.figures import build as figures
from opiga_ti.results import folder as runs
from opiga_ti.tools import sweep

# Every experiment but the model-family study, whose run folder (fitted profiles beside
# the chunks) has its own kill-and-resume test in tests/experiments/test_model_family.py.
EXPERIMENTS = tuple(n for n in experiment_names() if n != "model-family")
# Every experiment, small, with a memory budget so tiny that every trial is a chunk of its own.
SPLIT = """
duration_s = 8.0
[layout]
n_objects = 8
[sweep]
memory_budget_mb = 0.005
algorithms = ["opiga", "crw"]
envs = ["rn", "urban"]
learning_times_s = [3.0, 5.0]
learning_population = 4
learning_trials = 2
comparison_populations = [4]
comparison_trials = 2
generalization_population = 4
generalization_trials = 2
behaviour_populations = [4]
behaviour_trials = 2
encounter_population = 4
encounter_trials = 3
scaling_populations = [4, 15]
scaling_trials = 2
scaling_duration_s = 3.0
scaling_envs = ["rn"]
sensitivity_steps = 2
sensitivity_trials = 1
traffic_cars = [0, 5]
traffic_population = 4
traffic_trials = 1
fitness_populations = [4]
fitness_trials = 2
"""
TABLES = ("trials", "generations", "trace")


def _sweep(out: Path, config: Path, *names: str, trace_every: int = 40) -> int:
    args = [arg for name in names for arg in ("--experiment", name)]
    args += ["--config", str(config), "--out", str(out), "--trace-every", str(trace_every)]
    return run_cli(sweep.main, ["--no-progress", "--no-figures", *args])


def _tables(folder: Path) -> dict[str, pd.DataFrame]:
    return {t: pd.read_parquet(folder / f"{t}.parquet") for t in TABLES}


@pytest.fixture(scope="module")
def split_run(tmp_path_factory):
    """Every experiment run once with split chunks: (config path, run folder)."""
    root = tmp_path_factory.mktemp("split")
    config = root / "split.toml"
    config.write_text(SPLIT)
    assert _sweep(root / "whole", config, *EXPERIMENTS) == 0
    return config, root / "whole"


@pytest.mark.slow
@pytest.mark.parametrize("name", EXPERIMENTS)
def test_split_chunks_give_every_planned_row(split_run, name):
    config, run = split_run
    paper, grid = sweep.preset("paper")
    data = read_toml(config, "config file")
    base, grid = sweep.apply_config(data, in_regime(paper, "paper"), grid)
    cells = sweep.build(name, base, grid).cells
    trials = pd.read_parquet(run / name / "trials.parquet")
    assert len(trials) == sum(c.n_trials for c in cells)
    # Every (cell, trial) once: no chunk overwrote another.
    keys = ["phase", "algorithm", "env", "population", "learning_time_s", "recognition"]
    keys += sorted({setting_column(k) for c in cells for k, _ in c.settings})  # traffic, ...
    keys.append("trial")
    assert not trials.duplicated(keys).any()
    chunks = chunking.plan_chunks(cells, base, grid.memory_budget_mb)
    assert len(chunks) == len(trials)  # the budget split every trial into its own chunk
    manifest = json.loads((run / name / "manifest.json").read_text())
    assert manifest["status"] == "complete"
    for table, rows in manifest["rows"].items():
        assert len(pd.read_parquet(run / name / f"{table}.parquet")) == rows
    planned = [chunking.planned_rows(c, 40) for c in chunks]
    for table in TABLES:
        assert manifest["rows"].get(table, 0) == sum(p.get(table, 0) for p in planned)


def test_chunk_names_are_distinct_and_free_of_dots():
    base = SimConfig()
    cells = [
        Cell("x", "crw", "rn", 5, 20.0, 11, side, 1, duration_s=duration)
        for side in (1.4, 1.4000001, 6.324555320336759)
        for duration in (None, 10.0, 10.5)
    ]
    names = [c.name for c in chunking.plan_chunks(cells, base, 1024.0)]
    assert len(set(names)) == len(names) == 9
    assert all("." not in name for name in names)


@pytest.mark.slow
def test_a_chunk_that_lost_rows_stops_the_manifest_short_of_complete(tmp_path, capsys):
    config = tmp_path / "split.toml"
    config.write_text(SPLIT)
    assert _sweep(tmp_path / "run", config, "encounters") == 0
    chunk = next((tmp_path / "run" / "encounters" / "chunks").glob("*.generations.parquet"))
    pd.read_parquet(chunk).iloc[:-1].to_parquet(chunk)
    (tmp_path / "run" / "encounters" / "manifest.json").unlink()
    capsys.readouterr()
    assert _sweep(tmp_path / "run", config, "encounters") == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "rows where the plan needs" in err and chunk.name in err
    manifest = json.loads((tmp_path / "run" / "encounters" / "manifest.json").read_text())
    assert manifest["status"] == "running"
    # Doing what the error says (delete the chunk's files, run again) completes the run.
    for path in chunk.parent.glob(chunk.name.split(".")[0] + ".*"):
        path.unlink()
    assert _sweep(tmp_path / "run", config, "encounters") == 0
    manifest = json.loads((tmp_path / "run" / "encounters" / "manifest.json").read_text())
    assert manifest["status"] == "complete" and manifest["rows"]["trials"] == 3


@pytest.mark.slow
def test_figures_refuse_a_run_whose_tables_do_not_match_the_manifest(split_run, tmp_path, capsys):
    _, run = split_run
    damaged = tmp_path / "damaged"
    (damaged / "encounters").mkdir(parents=True)
    for name in ("manifest.json", "trials.parquet", "generations.parquet"):
        (damaged / "encounters" / name).write_bytes((run / "encounters" / name).read_bytes())
    trials = damaged / "encounters" / "trials.parquet"
    pd.read_parquet(trials).iloc[1:].to_parquet(trials)
    capsys.readouterr()
    assert run_cli(figures.main, [str(damaged)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert f"error: {trials} holds 2 rows, its manifest says 3" in err


class Killed(KeyboardInterrupt):
    """What a kill at a chosen write looks like to the sweep (Ctrl-C raises its parent)."""


def _count_writes(config: Path, names) -> int:
    with tempfile.TemporaryDirectory() as tmp:
        calls = []
        original = runs.write_atomic

        def counting(path, write):
            calls.append(path)
            original(path, write)

        runs.write_atomic = counting
        try:
            assert _sweep(Path(tmp), config, *names) == 0
        finally:
            runs.write_atomic = original
    return len(calls)


KILL_EXPERIMENTS = ("encounters", "generalization")


@pytest.fixture(scope="module")
def kill_setup(split_run):
    config, run = split_run
    return config, run, _count_writes(config, KILL_EXPERIMENTS)


@settings(
    max_examples=8, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@pytest.mark.slow
@given(kill_at=st.integers(min_value=0, max_value=10_000), torn=st.booleans())
@example(kill_at=0, torn=True)  # the first manifest, before any folder exists
@example(kill_at=-1, torn=False)  # the last write: the final manifest
def test_a_sweep_killed_at_any_write_resumes_to_the_same_tables(kill_setup, kill_at, torn):
    """Kill at the k-th file write (before its rename; `torn`: after writing its temporary
    file), then run the same command again: the tables equal an uninterrupted run's."""
    config, run, writes = kill_setup
    kill_at %= writes
    original = runs.write_atomic
    calls = []

    def killing(path, write):
        calls.append(path)
        if len(calls) - 1 == kill_at:
            if torn:
                path.parent.mkdir(parents=True, exist_ok=True)
                write(path.with_name(f".{path.name}.tmp-killed"))
            raise Killed
        original(path, write)

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        runs.write_atomic = killing
        try:
            assert _sweep(out, config, *KILL_EXPERIMENTS) == 130
        finally:
            runs.write_atomic = original
        assert _sweep(out, config, *KILL_EXPERIMENTS) == 0
        for name in KILL_EXPERIMENTS:
            for table, df in _tables(run / name).items():
                pd.testing.assert_frame_equal(df, _tables(out / name)[table], obj=table)
            manifest = json.loads((out / name / "manifest.json").read_text())
            assert manifest["status"] == "complete"
