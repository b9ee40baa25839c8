"""The strict config layer: numpy numbers accepted, bools never numbers, NaN and infinities
refused, sections from dicts, explicit CLI flags over the file, and (hypothesis) any TOML
file either loads or gives one error line."""

import dataclasses
import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from opiga_ti import ConfigError, SimConfig
from opiga_ti.config.sim import RobotConfig
from opiga_ti.core.cli import run_cli
from opiga_ti.core.values import read_toml
from opiga_ti.experiments.spec import SweepConfig
from opiga_ti.tools import sweep
from opiga_ti.world.layouts import LayoutSpec


def test_numpy_numbers_are_accepted_and_stored_as_python_numbers():
    c = SimConfig(n_robots=np.int64(10), duration_s=np.float32(60.0), seed=np.uint32(7))
    assert c == SimConfig(n_robots=10, duration_s=60.0, seed=7)
    assert type(c.n_robots) is int and type(c.duration_s) is float and type(c.seed) is int
    assert type(SimConfig(duration_s=60).duration_s) is float
    spec = LayoutSpec(n_objects=np.int32(5), side_m=np.float64(3.0))
    assert type(spec.n_objects) is int and spec == LayoutSpec(n_objects=5, side_m=3.0)


def test_a_section_may_be_given_as_a_dict_of_its_settings():
    c = SimConfig(robot={"radius_m": 0.05}, layout={"n_objects": 7})
    assert c.robot == RobotConfig(radius_m=0.05) and c.layout.n_objects == 7


@pytest.mark.parametrize(
    "section, field, value",
    [
        (None, "duration_s", math.nan),
        (None, "dt_s", math.inf),
        ("levy", "mu", math.nan),
        ("robot", "camera_half_angle_deg", -math.inf),
        ("crw", "p_ahead", math.nan),
        ("las", "reward_a", math.nan),
        ("opiga", "mutation_rate", math.nan),
        ("layout", "cluster_exponent", math.nan),
    ],
)
def test_nan_and_infinities_are_refused_everywhere(section, field, value):
    changes = {section: {field: value}} if section else {field: value}
    with pytest.raises(ConfigError, match="must be a finite number"):
        SimConfig(**changes)


def test_seeds_are_uint32_and_bools_are_not_numbers():
    assert SimConfig(seed=2**32 - 1).seed == 2**32 - 1
    for bad in (-1, 2**32, True, 1.0):
        with pytest.raises(ConfigError, match="seed"):
            SimConfig(seed=bad)
    with pytest.raises(ConfigError, match="sweep.generalization_seeds"):
        SweepConfig(generalization_seeds=(11, -15))
    with pytest.raises(ConfigError, match="opiga.encounters must be true or false"):
        SimConfig(opiga={"encounters": 1})


def _run(tmp_path, config_text, *flags):
    cfg = tmp_path / "c.toml"
    cfg.write_text(config_text)
    out = tmp_path / "run"
    args = ["--experiment", "encounters", "--preset", "quick", "--trials", "1"]
    argv = ["--no-progress", "--no-figures", *args, "--config", str(cfg), "--out", str(out)]
    assert run_cli(sweep.main, [*argv, *flags, "--force"]) == 0
    return json.loads((out / "encounters" / "manifest.json").read_text())


@pytest.mark.slow
def test_a_flag_given_wins_over_the_file_and_one_not_given_leaves_it(tmp_path):
    text = "seed = 5\nduration_s = 4.0\n"
    assert _run(tmp_path, text)["root_seed"] == 5
    assert _run(tmp_path, text, "--seed", "7")["root_seed"] == 7


@pytest.mark.slow
def test_the_manifest_records_values_as_used(tmp_path):
    manifest = _run(tmp_path, "duration_s = 4.0\n")
    resolved = manifest["resolved_config"]
    for key in ("n_robots", "algorithm", "env", "n_trials", "trace_every"):
        assert key not in resolved["sim"]  # set per cell by the grid
    (cell,) = resolved["cells"]
    assert (cell["algorithm"], cell["env"], cell["population"]) == ("opiga", "rn", 15)
    assert (cell["n_trials"], cell["arena_side_m"]) == (1, 1.4)
    assert resolved["sim"]["duration_s"] == 4.0


# ---------------------------------------------------------------- any TOML file
def _names(cls) -> list[str]:
    return [f.name for f in dataclasses.fields(cls)]


SECTIONS = {f.name: f.type for f in dataclasses.fields(SimConfig) if f.name[0] != "_"}
KEYS = _names(SimConfig) + ["bogus", "sweep"]
SECTION_KEYS = {
    "robot": _names(RobotConfig),
    "layout": _names(LayoutSpec),
    "sweep": _names(SweepConfig),
    "levy": ["mu", "min_run_m", "max_run_m", "nope"],
    "opiga": ["learning_time_s", "speed_bits", "mutation_rate", "encounters"],
}
scalars = st.one_of(
    st.integers(min_value=-(2**40), max_value=2**40),
    st.floats(allow_nan=True, allow_infinity=True),
    st.booleans(),
    st.sampled_from(["rn", "pl", "urban", "crw", "opiga", "auto", "nest", "", "x\\y"]),
)
values = st.one_of(scalars, st.lists(scalars, max_size=4))


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return (
            "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
        )
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return json.dumps(v) if isinstance(v, str) else str(v)


@st.composite
def toml_documents(draw) -> str:
    lines = []
    for key in draw(st.lists(st.sampled_from(KEYS), unique=True, max_size=5)):
        if key in SECTION_KEYS:
            for sub in draw(st.lists(st.sampled_from(SECTION_KEYS[key]), unique=True, max_size=4)):
                lines.append(f"{key}.{sub} = {_toml_value(draw(values))}")
        else:
            lines.append(f"{key} = {_toml_value(draw(values))}")
    return "\n".join(lines) + "\n"


@settings(
    max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(text=toml_documents())
def test_any_toml_file_loads_to_a_valid_config_or_gives_one_error_line(tmp_path, text):
    path = tmp_path / "any.toml"
    path.write_text(text)
    try:
        base, grid = sweep.apply_config(read_toml(str(path), "config file"), *sweep.preset("paper"))
    except ConfigError as exc:
        assert str(exc) and "\n" not in str(exc)
        return
    assert isinstance(base, SimConfig) and isinstance(grid, SweepConfig)
    assert base == dataclasses.replace(base)  # it passes its own checks again
    assert all(map(math.isfinite, _floats(dataclasses.asdict(base))))
    assert all(map(math.isfinite, _floats(dataclasses.asdict(grid))))


def _floats(value) -> list[float]:
    """Every float in a nested dict / list / tuple."""
    if isinstance(value, dict):
        return [f for v in value.values() for f in _floats(v)]
    if isinstance(value, (list, tuple)):
        return [f for v in value for f in _floats(v)]
    return [value] if isinstance(value, float) else []
