"""Collisions (robot.collision_sensing, robot.collision_stop_s): with the sensors' reading
a near pass beside another robot is no collision, a robot driving into a wall or a robot
is one; after each onset the robot stands still for the stop time; both schedules
agree."""

import dataclasses

import numpy as np
import pytest

from opiga_ti import SimConfig, simulate
from opiga_ti.sim.simulator import prepare

RADIUS = 0.0704
DT = 0.032


def _config(**robot) -> SimConfig:
    # 1.3 cm per step: after its stop a robot still has room to drive on before the wall.
    robot = {"headings": "compass4", "baseline_speed_mps": 0.4065, **robot}
    return SimConfig(
        env="rn", algorithm="crw", n_robots=2, n_trials=2, duration_s=4.0, seed=2,
        crw={"p_ahead": 1.0}, layout={"n_objects": 0}, robot=robot,
    )  # fmt: skip


def _run(config, pos, dirv, steps):
    """Two robots per trial placed at pos (T, 2, 2) heading dirv, run `steps` steps one
    launch each; returns (positions (steps + 1, T, 2, 2), collisions (T, 2))."""
    batch, ctrl = prepare(config)
    for name, value in (("pos", pos), ("pos_prev", pos), ("dirv", dirv)):
        batch.set(name, value)
    frames = [batch.get("pos")]
    for step in range(steps):
        batch.world.run_fused(step, step + 1, batch.n_trials, batch.n_robots, ctrl.kernel)
        frames.append(batch.get("pos"))
    return np.array(frames), batch.get("collisions")


EAST = np.array([1.0, 0.0])


@pytest.mark.slow
def test_a_near_pass_beside_a_robot_is_a_collision_only_by_the_body_gap():
    """Two robots side by side 2 cm apart, driving the same way: their bodies are within
    the collision distance, but no sensor sees the other."""
    pos = np.array([[[0.5, 1.0], [0.5, 1.0 + 2 * RADIUS + 0.02]]] * 2)
    dirv = np.broadcast_to(EAST, (2, 2, 2))
    _, sensed = _run(_config(), pos, dirv, 40)
    _, body = _run(_config(collision_sensing="body", collision_stop_s=0.0), pos, dirv, 40)
    assert (sensed == 0).all()
    assert (body == 1).all()


def test_driving_into_a_robot_is_a_collision_for_both():
    """Head on, with avoidance left too late to help (it reacts under 1 mm)."""
    pos = np.array([[[0.6, 1.0], [1.4, 1.0]]] * 2)
    dirv = np.array([[EAST, -EAST]] * 2)
    _, hits = _run(_config(avoid_distance_m=0.001), pos, dirv, 40)
    assert (hits >= 1).all()


def test_a_robot_stands_still_for_the_stop_time_after_a_collision_onset():
    """Driving at a wall with avoidance too late to help: from the step its front sensor
    first reads under 0.033 m the robot stands still for collision_stop_s, then drives
    on; without a stop it drives on at once."""
    stop_steps = 16
    config = _config(avoid_distance_m=0.001, collision_stop_s=stop_steps * DT)
    pos = np.array([[[1.6, 0.5], [1.6, 1.5]]] * 2)
    dirv = np.broadcast_to(EAST, (2, 2, 2))
    frames, hits = _run(config, pos, dirv, 60)
    assert (hits >= 1).all()
    x = frames[:, :, :, 0]
    still = np.diff(x, axis=0) <= 0  # (steps, T, N)
    onset = still.argmax(axis=0)
    assert (onset > 0).all()
    front_gap = 2.0 - (x[onset, [[0], [1]], [[0, 1]]] + RADIUS)  # at the start of that step
    # the rays are sphere-traced on the 1 cm clearance grid: up to 1.5 cm short
    assert ((front_gap < 0.033 + 0.016) & (front_gap > 0.033 - 0.014)).all(), front_gap
    for t in range(2):
        for i in range(2):
            k = onset[t, i]
            assert still[k : k + stop_steps, t, i].all()
            assert not still[k + stop_steps, t, i]
    robot = dataclasses.replace(config.robot, collision_stop_s=0.0)
    plain, _ = _run(config.replace(robot=robot), pos, dirv, 60)
    moved = np.diff(plain[:, :, :, 0], axis=0) > 0
    assert moved[onset, [[0], [1]], [[0, 1]]].all()


def test_a_lone_robot_avoids_the_walls_it_senses():
    """In an open arena a lone robot can collide only with walls, and its avoidance (it
    turns at whatever its sensors detect) keeps it off them; reacting too late, it hits
    them."""
    config = SimConfig(
        env="rn", algorithm="crw", n_robots=1, n_trials=4, duration_s=120.0, seed=1,
        layout={"n_objects": 0}, robot={"headings": "compass4"},
    )  # fmt: skip
    assert (simulate(config).trials["collisions"] == 0).all()
    late = dataclasses.replace(config.robot, avoid_distance_m=0.001)
    assert (simulate(config.replace(robot=late)).trials["collisions"] > 0).all()


def test_both_schedules_agree_with_stops():
    config = SimConfig(
        env="rn", algorithm="crw", n_robots=4, n_trials=3, duration_s=30.0, seed=5,
        layout={"n_objects": 8}, robot={"headings": "compass4", "avoid_distance_m": 0.02},
    )  # fmt: skip
    fused = simulate(config.replace(schedule="fused")).robots
    per_step = simulate(config.replace(schedule="per_step")).robots
    assert fused["collisions"].sum() > 0
    for col in ("collected", "collisions", "encounters", "pickups", "x", "y"):
        np.testing.assert_array_equal(fused[col].to_numpy(), per_step[col].to_numpy(), col)
