"""World features, the way controllers are a layer: each feature (the nests, the cars,
or one registered from outside the package) is one `Feature` here and one
`kernels.KernelFeature` of `@ti.func` hooks in the step.

A run makes one instance of every active feature (`active_features`), in registry
order, after its layouts and static scene. `simulate` then calls, for each of them:

| method                                  | when                                             |
| --------------------------------------- | ------------------------------------------------ |
| `check(config, layouts)` (classmethod)  | before the scene is built: ConfigError if unusable |
| `capacity()`                            | sizing the world (part of its cache key)         |
| `write_params(fp, ip)`                  | filling the parameter tables (kernels.codes)     |
| `reset(world, batch)`                   | writing step 0                                   |
| `capture(world, batch, step)`           | at each trace frame                              |
| `after_sync(world)`                     | after the controller's sync (speeds may change)  |
| `trial_columns(batch)`                  | the columns it adds to the trials table          |
| `tables(batch)`                         | the `SimResult` tables it adds (by name)         |

Every method but `capacity` does nothing by default. A feature with settings names its
settings class (`settings`): `register_feature` makes it the config section `[name]`.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
import pandas as pd

from .. import kernels
from ..config.sim import SimConfig, register_section
from ..core.errors import ConfigError
from ..core.registry import check_free, check_name
from ..kernels import codes
from ..world.lanes import car_spacing, lane_point, start_cars
from ..world.spatial import robot_cells
from .batch import pow2
from .scene import Scene


class Feature:
    """One world feature of a run (module docstring): its sizes, parameters, step-0
    state and result columns, around the kernel hooks of `kernel`.

    Attributes:
        name: a lowercase identifier; with `settings`, the config section's name.
        kernel: the `kernels.KernelFeature` whose hooks the step calls.
        settings: the settings dataclass (a `core.values.Strict` subclass), or None.
        config, layouts, scene: the run's, once made.
    """

    name: ClassVar[str] = "feature"
    kernel: ClassVar[kernels.KernelFeature] = kernels.KernelFeature("feature")
    settings: ClassVar[type | None] = None

    def __init__(self, config: SimConfig, layouts, scene: Scene):
        self.config, self.layouts, self.scene = config, layouts, scene

    @classmethod
    def active(cls, config: SimConfig) -> bool:
        """Whether runs of `config` have this feature."""
        return True

    @classmethod
    def check(cls, config: SimConfig, layouts) -> None:
        """ConfigError if `config` cannot run on `layouts` with this feature."""

    @property
    def options(self):
        """This run's settings of the feature (its config section)."""
        return self.config.section(self.name)

    def capacity(self):
        """What the world allocates for the feature (hashable; `kernel.covers` compares)."""
        return None

    def write_params(self, fp: np.ndarray, ip: np.ndarray) -> None:
        pass

    def reset(self, world, batch) -> None:
        pass

    def capture(self, world, batch, step: int) -> None:
        pass

    def after_sync(self, world) -> None:
        pass

    def trial_columns(self, batch) -> dict:
        return {}

    def tables(self, batch) -> dict:
        return {}


class Nests(Feature):
    """Every layout's nests, K >= 1: their centres and the nest each homing cell leads
    to (`Scene.nest_of`); a delivery counts at any nest."""

    name = "nests"
    kernel = kernels.NESTS

    def capacity(self) -> int:
        return pow2(self.scene.nests)

    def write_params(self, fp, ip) -> None:
        fp[codes.FP_NEST_R] = self.layouts[0].nest_radius_m

    def reset(self, world, batch) -> None:
        nest = np.zeros(world.nest.shape + (2,), dtype=np.float32)
        n_nests = np.zeros(world.n_nests.shape, dtype=np.int32)
        nest_of = np.zeros(world.nest_of.shape, dtype=np.int32)
        for k, layout in enumerate(self.layouts):
            nest[k, : len(layout.nests)] = layout.nests
            n_nests[k] = len(layout.nests)
            if self.scene.nest_of[k] is not None:
                g = self.scene.nest_of[k].shape[0]
                nest_of[k, :g, :g] = self.scene.nest_of[k]
        world.write("nest", nest)
        world.write("n_nests", n_nests)
        world.write("nest_of", nest_of)


class Traffic(Feature):
    """Cars driving round the city blocks (`layout.cars` of them per trial, on every
    Urban layout's lanes; kernels/traffic.py): robots sense, avoid and wait for them."""

    name = "traffic"
    kernel = kernels.TRAFFIC

    def __init__(self, config: SimConfig, layouts, scene: Scene):
        super().__init__(config, layouts, scene)
        r, spec = config.robot, config.layout
        # The rays' reach, and the reach the car cells are sized for: the rays' in grid
        # worlds (whose line of sight tests every car), every sense's in spatial ones.
        self.ray_reach_m = r.radius_m + r.sensor_range_m + spec.car_radius_m
        sense_reach = kernels.traffic.car_reach(
            r.radius_m, r.sensor_range_m, r.camera_range_m, spec.car_radius_m
        )
        cell_reach = sense_reach if scene.spatial else self.ray_reach_m
        self.bins, self.cell_m = robot_cells(layouts[0].side_m, cell_reach)
        self.cars = None  # step-0 state (opiga_ti.world.lanes.start_cars), once reset
        self.frames = []  # (step, (T, C, 2) positions) at the trace frames

    @classmethod
    def active(cls, config: SimConfig) -> bool:
        return config.layout.cars > 0

    @classmethod
    def check(cls, config: SimConfig, layouts) -> None:
        if any(len(lay.lanes) == 0 for lay in layouts):
            raise ConfigError("layout.cars needs a city: only the urban environment has streets")
        closing = (config.robot.top_speed_mps + config.layout.car_speed_mps) * config.dt_s
        if config.robot.sensor_range_m <= closing:
            raise ConfigError(
                f"cars need robot.sensor_range_m over {closing:g} m, the most a robot and a car"
                " close in per step (kernels/traffic.py)"
            )

    def capacity(self) -> kernels.TrafficCapacity:
        lanes = max(len(lay.lanes) for lay in self.layouts)
        # At least 32 car slots, so the traffic grids' car counts share a world.
        return kernels.TrafficCapacity(pow2(self.config.layout.cars, 32), pow2(lanes), self.bins)

    def write_params(self, fp, ip) -> None:
        spec, dt = self.config.layout, self.config.dt_s
        ip[codes.IP_CARS] = spec.cars
        fp[codes.FP_CAR_RADIUS] = spec.car_radius_m
        fp[codes.FP_CAR_STEP] = spec.car_speed_mps * dt
        fp[codes.FP_CAR_SPACING] = car_spacing(spec.car_radius_m)
        fp[codes.FP_CAR_REACH] = self.ray_reach_m
        ip[codes.IP_CAR_BINS] = self.bins
        fp[codes.FP_CAR_BIN_INV] = 1.0 / self.cell_m

    def reset(self, world, batch) -> None:
        """Lanes per layout and every trial's cars at step 0."""
        config, layouts = self.config, self.layouts
        lane = np.zeros(world.lane.shape + (4,), dtype=np.float32)
        for k, layout in enumerate(layouts):
            lane[k, : len(layout.lanes)] = layout.lanes
        world.write("lane", lane)
        T, C = batch.n_trials, config.layout.cars  # noqa: N806
        cars = {name: np.zeros((T, C), np.int32) for name in ("lane", "direction", "ahead")}
        cars["s"] = np.zeros((T, C))
        clear = config.robot.radius_m + config.layout.car_radius_m + 0.005
        for k, layout in enumerate(layouts):
            mine = batch.layout_index == k
            if mine.any():
                starts = self.scene.starts[k]
                part = start_cars(layout.lanes, C, config.layout, batch.seeds[mine], starts, clear)
                for name, value in part.items():
                    cars[name][mine] = value
        fields = {"lane": "car_lane", "direction": "car_dir", "ahead": "car_ahead", "s": "car_s"}
        for name, field_name in fields.items():
            full = np.zeros(world.copier.shape(field_name), world.copier.dtype(field_name))
            full[:T, :C] = cars[name]
            world.write(field_name, full)
        self.cars = cars
        # Step 0's places: a car that does not move in the first step keeps them.
        lanes = np.stack([layouts[k].lanes for k in batch.layout_index])
        pos = np.zeros(world.car_pos.shape + (2,), dtype=np.float32)
        pos[:T, :C] = lane_point(lanes[np.arange(T)[:, None], cars["lane"]], cars["s"])
        world.write("car_pos", pos)
        world.fill("car_stopped", 0)
        world.fill("car_near", 1)  # step 0: every car tests the robots
        world.fill("car_cell", -1)  # no car cell yet: step 0 files every car

    def capture(self, world, batch, step: int) -> None:
        pos = world.read("car_pos", (batch.n_trials, self.config.layout.cars))
        self.frames.append((step, pos))

    def after_sync(self, world) -> None:
        world.fill("car_far", 0)  # speeds may have changed: robots recount (kernels/traffic.py)

    def trial_columns(self, batch) -> dict:
        """`car_stop_s`: the seconds the trial's cars stood still, summed over its cars."""
        stopped = batch.world.read("car_stopped", (batch.n_trials, self.config.layout.cars))
        return {"car_stop_s": stopped.sum(axis=1) * self.config.dt_s}

    def tables(self, batch) -> dict:
        """``cars``, with a trace: trial, car, step, x, y (m), lane at the trace's frames."""
        if not self.frames:
            return {}
        frames = self.frames
        T, C = self.cars["lane"].shape  # noqa: N806
        t_idx, c_idx = np.meshgrid(np.arange(T), np.arange(C), indexing="ij")
        table = pd.DataFrame(
            {
                "trial": np.tile(t_idx.ravel(), len(frames)).astype(np.int32),
                "car": np.tile(c_idx.ravel(), len(frames)).astype(np.int32),
                "step": np.repeat([f[0] for f in frames], T * C).astype(np.int32),
                "x": np.concatenate([f[1][..., 0].ravel() for f in frames]),
                "y": np.concatenate([f[1][..., 1].ravel() for f in frames]),
                "lane": np.tile(self.cars["lane"].ravel(), len(frames)).astype(np.int32),
            }
        )
        return {"cars": table}


REGISTRY: dict[str, type[Feature]] = {}


def register_feature(cls: type[Feature]) -> type[Feature]:
    """Add a world feature (usable as a class decorator): every later run whose config
    it is `active` for gets it, after the features registered before it.

    Raises:
        ConfigError: not a Feature subclass, a name that is not a lowercase identifier
            or is taken by another class, or a kernel that is not a `KernelFeature`.
    """
    if not (isinstance(cls, type) and issubclass(cls, Feature)):
        raise ConfigError(f"register_feature takes a Feature subclass, got {cls!r}")
    name = cls.name
    check_name(name, "feature")
    check_free(REGISTRY, name, cls, f"a feature named {name!r} is already registered")
    if not isinstance(cls.kernel, kernels.KernelFeature):
        raise ConfigError(f"feature {name!r}: kernel must be a kernels.KernelFeature")
    if cls.settings is not None:
        register_section(name, cls.settings)
    REGISTRY[name] = cls
    return cls


def active_features(config: SimConfig) -> list[type[Feature]]:
    """The feature classes runs of `config` have, in registry order."""
    return [cls for cls in REGISTRY.values() if cls.active(config)]


register_feature(Nests)
register_feature(Traffic)
