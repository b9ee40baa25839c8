"""A run's nests and cars in the world: the fields its layouts and trial seeds fill
(kernels/world.py, kernels/traffic.py), and the sizes they need."""

from __future__ import annotations

import numpy as np

from .. import kernels
from ..config.sim import SimConfig
from ..world.lanes import lane_point, start_cars
from ..world.spatial import robot_cells
from .batch import Batch, pow2
from .scene import Scene


def car_reach_m(config: SimConfig) -> float:
    """Centre distance (m) under which a robot senses a car (kernels/traffic.py)."""
    r = config.robot
    return kernels.traffic.car_reach(
        r.radius_m, r.sensor_range_m, r.camera_range_m, config.layout.car_radius_m
    )


def car_cell_reach_m(config: SimConfig, spatial: bool) -> float:
    """The reach car cells are sized for: the rays' in grid worlds (whose line of sight
    tests every car), `car_reach_m` in spatial ones."""
    r = config.robot
    rays = r.radius_m + r.sensor_range_m + config.layout.car_radius_m
    return car_reach_m(config) if spatial else rays


def traffic_capacity(config: SimConfig, layouts, scene: Scene):
    """The world's TrafficCapacity, or None without cars."""
    if not config.layout.cars:
        return None
    bins = robot_cells(layouts[0].side_m, car_cell_reach_m(config, scene.spatial))[0]
    lanes = max(len(lay.lanes) for lay in layouts)
    # At least 32 car slots, so the traffic grids' car counts share a world.
    return kernels.TrafficCapacity(pow2(config.layout.cars, 32), pow2(lanes), bins)


def car_start_xy(batch: Batch, layouts) -> np.ndarray:
    """(T, C, 2) the cars' places before the first step."""
    cars = batch.cars
    lanes = np.stack([layouts[k].lanes for k in batch.layout_index])
    t = np.arange(batch.n_trials)[:, None]
    return lane_point(lanes[t, cars["lane"]], cars["s"]).astype(np.float32)


def reset_nests(world, layouts, scene: Scene) -> None:
    """Nest centres per layout and, with several nests, each homing cell's nest."""
    nest = np.zeros(world.nest.shape + (2,), dtype=np.float32)
    n_nests = np.zeros(world.n_nests.shape, dtype=np.int32)
    nest_of = np.zeros(world.nest_of.shape, dtype=np.int32)
    for k, layout in enumerate(layouts):
        nest[k, : len(layout.nests)] = layout.nests
        n_nests[k] = len(layout.nests)
        if scene.nest_of[k] is not None:
            g = scene.nest_of[k].shape[0]
            nest_of[k, :g, :g] = scene.nest_of[k]
    world.nest.from_numpy(nest)
    world.n_nests.from_numpy(n_nests)
    world.nest_of.from_numpy(nest_of)


def reset_cars(world, batch: Batch, layouts, scene: Scene, config: SimConfig) -> None:
    """Lanes per layout and every trial's cars at step 0 (opiga_ti.world.lanes.start_cars)."""
    lane = np.zeros(world.lane.shape + (4,), dtype=np.float32)
    for k, layout in enumerate(layouts):
        lane[k, : len(layout.lanes)] = layout.lanes
    world.lane.from_numpy(lane)
    T, C = batch.n_trials, config.layout.cars  # noqa: N806
    cars = {name: np.zeros((T, C), np.int32) for name in ("lane", "direction", "ahead")}
    cars["s"] = np.zeros((T, C))
    for k, layout in enumerate(layouts):
        mine = batch.layout_index == k
        if mine.any():
            clear = config.robot.radius_m + config.layout.car_radius_m + 0.005
            part = start_cars(
                layout.lanes, C, config.layout, batch.seeds[mine], scene.starts[k], clear
            )
            for name, value in part.items():
                cars[name][mine] = value
    for name, field_name in (
        ("lane", "car_lane"),
        ("direction", "car_dir"),
        ("ahead", "car_ahead"),
        ("s", "car_s"),
    ):
        f = getattr(world, field_name)
        full = np.zeros(f.shape, dtype=np.float32 if name == "s" else np.int32)
        full[:T, :C] = cars[name]
        f.from_numpy(full)
    # Step 0's places: a car that does not move in the first step keeps them.
    pos = np.zeros(world.car_pos.shape + (2,), dtype=np.float32)
    batch.cars = cars
    pos[:T, :C] = car_start_xy(batch, layouts)
    world.car_pos.from_numpy(pos)
    world.car_stopped.fill(0)
    world.car_near.fill(1)  # step 0: every car tests the robots
