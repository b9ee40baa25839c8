"""A controller registered from outside the package (examples/spiral_search.py) runs in
the comparison experiment and appears in its tables, figure bars and report."""

import subprocess
import sys
from pathlib import Path

import matplotlib.colors as mcolors
import numpy as np
import pandas as pd
import pytest

from opiga_ti import SimConfig, simulate
from opiga_ti.config.sim import merge, to_dict
from opiga_ti.controllers import REGISTRY, get, names
from opiga_ti.core.errors import ConfigError
from opiga_ti.figures.paper import fig_comparison
from opiga_ti.results.folder import load_run
from opiga_ti.tools import sweep

from ..conftest import EXAMPLES, SPIRAL
from ..helpers import small_comparison

ROOT = Path(__file__).resolve().parents[2]


def test_the_package_does_not_know_the_spiral():
    mentions = [
        p
        for d in ("opiga_ti", "kernels")
        for p in (ROOT / d).rglob("*.py")
        if "spiral" in p.read_text().lower()
    ]
    assert mentions == []


def test_the_spiral_is_registered_with_its_settings(spiral):
    assert names()[-1] == "spiral" and get("spiral") is REGISTRY["spiral"]
    config = merge(SimConfig(algorithm="spiral"), {"spiral": {"leg_m": 0.5}})
    assert config.section("spiral").leg_m == 0.5
    assert to_dict(config)["spiral"] == {"leg_m": 0.5}
    assert SimConfig(algorithm="spiral").section("spiral").leg_m == 0.3
    with pytest.raises(ConfigError, match="spiral.leg_m must be positive"):
        merge(SimConfig(), {"spiral": {"leg_m": -1.0}})
    with pytest.raises(ConfigError, match="unknown config key 'spiral.turns'"):
        merge(SimConfig(), {"spiral": {"turns": 3}})


@pytest.mark.slow
def test_the_spiral_turns_left_after_legs_that_grow(spiral):
    """Alone in an empty arena from the nest, a robot's legs are L, L, 2L, 2L, ..."""
    config = SimConfig(
        algorithm="spiral", n_robots=1, n_trials=1, duration_s=14.0, trace_every=1,  # no wall yet
        robot={"headings": "compass4", "recognition_per_sighting": 0.0,
               "baseline_speed_mps": 0.4065},
        layout={"n_objects": 1},
    )  # fmt: skip
    trace = simulate(config).trace
    heading = np.round(trace["heading"].to_numpy() / (np.pi / 2)).astype(int) % 4
    turns = np.flatnonzero(np.diff(heading) != 0)
    assert len(turns) >= 4
    assert set((heading[turns + 1] - heading[turns]) % 4) == {1}  # every turn is a left
    xy = trace[["x", "y"]].to_numpy()
    legs = np.linalg.norm(np.diff(xy[np.r_[0, turns + 1]], axis=0), axis=1)
    leg = 0.3
    for k, length in enumerate(legs[:4]):
        assert length == pytest.approx(leg * (k // 2 + 1), abs=0.04)


@pytest.fixture(scope="module")
def spiral_run(tmp_path_factory, spiral):
    folder = tmp_path_factory.mktemp("spiral")
    return small_comparison(folder, ["opiga", "crw", "spiral"], 3, "--plugin", str(SPIRAL))


@pytest.mark.slow
def test_spiral_rows_in_the_comparison(spiral_run):
    trials = pd.read_parquet(spiral_run / "comparison" / "trials.parquet")
    rows = trials[trials.algorithm == "spiral"]
    assert len(rows) == 3 * 3 and set(rows.env) == {"rn", "pl", "urban"}
    assert (rows.collected >= 0).all()


@pytest.mark.slow
def test_spiral_bars_in_the_comparison_figure(spiral_run):
    fig, _ = fig_comparison(load_run(spiral_run), "rn")
    ax = fig.axes[0]
    handles, labels = ax.get_legend_handles_labels()
    bars = handles[labels.index("Spiral")]
    assert mcolors.to_hex(bars.patches[0].get_facecolor()) == REGISTRY["spiral"].colour


@pytest.mark.slow
def test_spiral_rows_in_the_report(spiral_run):
    lines = (spiral_run / "report.md").read_text().splitlines()
    start = next(k for k, line in enumerate(lines) if line.startswith("| environment | robots"))
    header = [c.strip() for c in lines[start].split("|")]
    column = header.index("Spiral")
    rows = [line.split("|") for line in lines[start + 2 :] if line.startswith("|")]
    rows = rows[: next((k for k, r in enumerate(rows) if len(r) != len(header)), len(rows))]
    assert len(rows) == 3  # three environments, one population
    assert all(r[column].strip() for r in rows)  # a mean [interval] for the spiral in each
    claims = [line for line in lines if line.startswith("| ") and "means:" in line]
    assert claims and all("Spiral" in line for line in claims if "population 5" in line)


@pytest.mark.slow
def test_a_bad_plugin_is_one_error_line(tmp_path):
    broken = tmp_path / "broken.py"
    broken.write_text("raise RuntimeError('no')\n")
    for spec, message in (
        (str(broken), "failed to load: no"),
        (str(tmp_path / "missing.py"), "not found"),
        ("no_such_module_xyz", "cannot be imported"),
    ):
        out = subprocess.run(
            [sys.executable, "-m", "opiga_ti.sweep", "--plugin", spec, "--list"],
            capture_output=True, text=True, cwd=EXAMPLES.parent,
        )  # fmt: skip
        assert out.returncode == 2
        assert out.stderr.strip().splitlines() == [f"error: {out.stderr.strip()[7:]}"]
        assert message in out.stderr


def _sweep_the_spiral_alone(name: str, out, monkeypatch):
    """Register an experiment `name` (the spiral alone in RN: 4 robots, 2 trials of 5 s)
    and sweep it into `out` with the quick preset, no figures."""
    from opiga_ti.experiments import spec as experiments

    def cells(grid):
        return [grid.cell(name, "spiral", "rn", 4, 2, duration_s=5.0)]

    spec = experiments.ExperimentSpec(name, "beyond paper", "the spiral in RN", cells)
    monkeypatch.setitem(experiments.REGISTRY, name, spec)
    args = ["--experiment", name, "--preset", "quick", "--out", str(out), "--no-progress"]
    assert sweep.main([*args, "--no-figures"]) == 0


@pytest.mark.slow
def test_an_experiment_registered_from_outside_runs(spiral, tmp_path, monkeypatch):
    """An experiment is one spec: its grid (here the spiral alone in RN), figures, claims."""
    out = tmp_path / "run"
    _sweep_the_spiral_alone("spiral-rn", out, monkeypatch)
    trials = pd.read_parquet(out / "spiral-rn" / "trials.parquet")
    assert list(trials.algorithm) == ["spiral", "spiral"] and (trials.duration_s == 5.0).all()
    assert load_run(out).trials["spiral-rn"].equals(trials)


def test_an_installed_package_registers_through_its_entry_point(monkeypatch):
    """A controller named in the entry-point group `opiga_ti.controllers` of an installed
    package is registered the first time the registry is asked for its names."""
    import importlib.metadata

    from opiga_ti import controllers

    class Wanderer(controllers.Controller):
        name, title = "wanderer", "Wanderer"

    point = importlib.metadata.EntryPoint("wanderer", "x:Wanderer", controllers.ENTRY_POINTS)
    monkeypatch.setattr(point.__class__, "load", lambda self: Wanderer)
    monkeypatch.setattr(
        importlib.metadata,
        "entry_points",
        lambda group: [point] if group == controllers.ENTRY_POINTS else [],
    )
    monkeypatch.setattr(controllers, "_installed_loaded", False)
    monkeypatch.setattr(controllers, "REGISTRY", dict(controllers.REGISTRY))
    assert "wanderer" in controllers.names()
    assert controllers.get("wanderer") is Wanderer and controllers.title("wanderer") == "Wanderer"


@pytest.mark.slow
def test_a_plugin_controllers_generation_log_reaches_the_run_folder(spiral, tmp_path, monkeypatch):
    from opiga_ti.controllers import REGISTRY as CONTROLLERS

    def log(self):
        return pd.DataFrame({"trial": [0, 1, 1], "robot": [0, 0, 1], "generation": [1, 1, 1]})

    monkeypatch.setattr(CONTROLLERS["spiral"], "log", log)
    out = tmp_path / "run"
    _sweep_the_spiral_alone("spiral-log", out, monkeypatch)
    logged = load_run(out).generations["spiral-log"]
    assert list(logged["robot"]) == [0, 0, 1] and list(logged["trial"]) == [0, 1, 1]
    assert set(logged["algorithm"]) == {"spiral"} and logged["seed"].notna().all()


def test_the_same_controller_defined_again_replaces_it_and_another_is_refused(monkeypatch):
    from opiga_ti import ConfigError, Controller, register_controller
    from opiga_ti.controllers import REGISTRY as CONTROLLERS

    monkeypatch.setattr("opiga_ti.controllers.REGISTRY", dict(CONTROLLERS))
    from opiga_ti import controllers

    def define():  # a notebook cell: the same module and qualified name each run
        class Again(Controller):
            name = "again"
            kernel = CONTROLLERS["crw"].kernel

        return Again

    first, second = define(), define()
    assert register_controller(first) is first and register_controller(second) is second
    assert controllers.REGISTRY["again"] is second

    class Other(Controller):
        name = "again"
        kernel = CONTROLLERS["crw"].kernel

    with pytest.raises(ConfigError, match="already registered"):
        register_controller(Other)
