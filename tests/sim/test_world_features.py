"""World features as a layer: the nests and the cars are features like any other, and a
feature from outside the package (tests/sim/wind_feature.py, one file) plugs in without
touching the package: its section is a config section, its hook runs in both schedules,
its column joins the trials table, and a run without it is the run it always was."""

import numpy as np
import pandas as pd
import pytest
from opiga_ti.kernels import NESTS, TRAFFIC

from opiga_ti import ConfigError, Feature, SimConfig, register_feature, simulate
from opiga_ti.core.values import merge
from opiga_ti.sim.features import REGISTRY, Nests, Traffic, active_features

from . import wind_feature

BASE = dict(env="rn", algorithm="crw", n_robots=8, n_trials=2, duration_s=30.0, seed=4)


def windy(speed, heading_deg=0.0, **kw):
    wind = {"speed_mps": speed, "heading_deg": heading_deg}
    return merge(SimConfig(**{**BASE, **kw}), {"wind": wind})


def test_the_built_in_features_are_registered_first_and_chosen_by_the_config():
    assert list(REGISTRY)[:2] == ["nests", "traffic"]
    assert Nests.kernel is NESTS and Traffic.kernel is TRAFFIC
    assert active_features(SimConfig()) == [Nests]
    assert active_features(SimConfig(env="urban", layout={"cars": 3})) == [Nests, Traffic]
    assert active_features(windy(0.05)) == [Nests, wind_feature.Wind]


def test_wind_drifts_the_robots_in_both_schedules_and_adds_its_column():
    calm = simulate(SimConfig(**BASE, schedule="fused"))
    fused = simulate(windy(0.05, schedule="fused"))
    per_step = simulate(windy(0.05, schedule="per_step"))
    for table in ("trials", "robots", "objects"):
        pd.testing.assert_frame_equal(getattr(fused, table), getattr(per_step, table))
    assert (fused.trials["wind_mps"] == 0.05).all()
    assert "wind_mps" not in calm.trials
    assert not fused.robots[["x", "y"]].equals(calm.robots[["x", "y"]])


@pytest.mark.parametrize("heading_deg, dx, dy", [(0.0, 0.3, 0.0), (90.0, 0.0, 0.3)])
def test_robots_that_stand_still_drift_exactly_with_the_wind(heading_deg, dx, dy):
    still = {"robot": {"baseline_speed_mps": 0.0}}
    start = simulate(SimConfig(**BASE, **still)).robots
    moved = simulate(windy(0.01, heading_deg, **still)).robots  # 30 s at 0.01 m/s: 0.3 m
    np.testing.assert_allclose(moved["x"] - start["x"], dx, atol=1e-3)
    np.testing.assert_allclose(moved["y"] - start["y"], dy, atol=1e-3)


def test_a_calm_wind_section_leaves_the_run_as_it_was():
    plain, calm = simulate(SimConfig(**BASE)), simulate(windy(0.0))
    for table in ("trials", "robots", "objects"):
        pd.testing.assert_frame_equal(getattr(plain, table), getattr(calm, table))


def test_the_wind_section_is_checked_like_any_other():
    with pytest.raises(ConfigError, match="wind.speed_mps"):
        merge(SimConfig(), {"wind": {"speed_mps": "fast"}})
    with pytest.raises(ConfigError, match="unknown config key 'wind.gusts'"):
        merge(SimConfig(), {"wind": {"gusts": 1}})


def test_register_feature_refuses_what_is_not_a_feature():
    with pytest.raises(ConfigError, match="Feature subclass"):
        register_feature(object)

    class Bad(Feature):
        name = "Not An Identifier"

    with pytest.raises(ConfigError, match="lowercase identifier"):
        register_feature(Bad)

    class Other(Feature):
        name = "traffic"

    with pytest.raises(ConfigError, match="already registered"):
        register_feature(Other)
