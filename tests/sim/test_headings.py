"""Compass headings (robot.headings = "compass4", paper Table 5) and the recognition knob
(robot.recognition_per_s): only the four headings ever occur, homing still delivers, a
robot that never recognises never picks up, and both schedules agree."""

import numpy as np
import pytest

from opiga_ti import SimConfig, simulate

from ..conftest import CONTROLLERS
from ..helpers import small

LONG = pytest.mark.long  # full runs only (pyproject.toml's markers)

COMPASS = {"headings": "compass4"}
# Every controller; LAS and the spiral plugin in full runs only: LAS turns with CRW's turn
# and steers as the approach does, the spiral only turns left by 90 degrees (Levy, which
# draws its own compass legs, stays in).
SOME_LONG = [pytest.param(a, marks=LONG) if a in ("las", "spiral") else a for a in CONTROLLERS]


def _off_axis_deg(trace) -> np.ndarray:
    """Degrees from the nearest of 0, 90, 180, 270 of every traced heading."""
    deg = np.degrees(trace["heading"].to_numpy(np.float64))
    return np.abs((deg + 45.0) % 90.0 - 45.0)


@pytest.mark.slow
@pytest.mark.parametrize("algorithm", SOME_LONG)
def test_compass_headings_take_only_the_four_values(algorithm, spiral):
    config = small(algorithm=algorithm, n_robots=10, duration_s=60.0, trace_every=1, robot=COMPASS)
    result = simulate(config)
    assert _off_axis_deg(result.trace).max() < 1e-4
    # Searching, approaching and homing, and avoidance turns, all took place.
    assert set(result.trace["state"]) == {0, 1, 2}
    assert result.trials["collisions"].sum() > 0
    assert result.trials["collected"].sum() > 0  # compass homing delivers in Urban
    free = simulate(config.replace(robot={"headings": "continuous"}))
    assert _off_axis_deg(free.trace).max() > 10.0  # approach and homing steer straight


# Full runs only: the compass rounds headings in the motion step both world kinds share,
# which the grid-world tests above cover in CI.
@pytest.mark.slow
@pytest.mark.parametrize(
    "algorithm",
    [
        pytest.param("opiga", marks=LONG),
        pytest.param("levy", marks=LONG),
        pytest.param("las", marks=LONG),
    ],
)
def test_compass_headings_in_cell_list_worlds_with_the_per_step_schedule(algorithm):
    config = small(
        algorithm=algorithm,
        n_robots=40,
        n_trials=1,
        duration_s=30.0,
        trace_every=3,
        robot=COMPASS,
        spatial="on",
        schedule="per_step",
        start="spread",
    )
    result = simulate(config)
    assert _off_axis_deg(result.trace).max() < 1e-4
    assert result.trials["collected"].sum() > 0


@pytest.mark.slow
def test_a_robot_that_never_recognises_never_picks_anything_up():
    for headings in ("continuous", "compass4"):
        robot = {"headings": headings, "detection": "per_second", "recognition_per_s": 0.0}
        result = simulate(small(algorithm="crw", duration_s=60.0, trace_every=4, robot=robot))
        assert result.trials["pickups"].sum() == 0
        assert set(result.trace["state"]) == {0}  # never approaching, never homing
        assert (result.objects["picked_step"] == -1).all()


def test_rarer_recognition_means_fewer_deliveries():
    means = []
    for p in (1.0, 0.05, 0.005):
        robot = {"headings": "compass4", "detection": "per_second", "recognition_per_s": p}
        config = SimConfig(env="rn", algorithm="crw", n_robots=10, n_trials=6, duration_s=120.0)
        means.append(simulate(config.replace(robot=robot)).trials["collected"].mean())
    assert means[0] > means[1] > means[2], means


@pytest.mark.slow
@pytest.mark.parametrize("algorithm", SOME_LONG)
def test_compass_and_recognition_give_the_same_results_in_both_schedules(algorithm, spiral):
    robot = {"headings": "compass4", "detection": "per_second", "recognition_per_s": 0.2}
    config = small(algorithm=algorithm, n_robots=6, n_trials=3, duration_s=40.0, robot=robot)
    fused = simulate(config.replace(schedule="fused")).robots
    per_step = simulate(config.replace(schedule="per_step")).robots
    for col in ("collected", "collisions", "encounters", "pickups", "x", "y"):
        np.testing.assert_array_equal(fused[col].to_numpy(), per_step[col].to_numpy(), col)
    assert fused["pickups"].sum() > 0
