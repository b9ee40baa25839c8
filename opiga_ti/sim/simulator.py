"""Run a batch of trials: layouts -> world fields -> kernels, with the controller's
Python half at its sync steps. `simulate(config)` is the public entry point; the world
and its numpy access are in opiga_ti.sim.batch, its step-0 writes in
opiga_ti.sim.world_fill, the `SimResult` in opiga_ti.sim.result.
"""

from __future__ import annotations

import time

import numpy as np

from .. import controllers, kernels
from ..config.sim import SimConfig
from ..core.errors import ConfigError
from ..core.rng import trial_seeds
from ..core.values import convert, seed_array
from ..world.environments import generate_layout
from ..world.layouts import Layout
from .batch import Batch, get_world, pow2
from .features import active_features
from .result import SimResult, build_result
from .scene import build_scene
from .world_fill import fill_params, reset_world

codes = kernels.codes
PER_STEP_MIN_ROBOTS = 256  # auto schedule: per-step launches from this population up
PROGRESS_EVERY = 1024  # steps between progress callbacks
FUSED_ON_VULKAN = (
    "schedule 'fused' cannot run on vulkan: it loops over a trial's steps inside one GPU "
    "thread, and on Mesa's lavapipe device atomics inside such a loop end it early; use "
    "'per_step' or 'auto'"
)


def make_layouts(config: SimConfig, seeds: np.ndarray) -> list[Layout]:
    """One layout shared by all trials, or one per trial when `regenerate_layout`."""
    if config.regenerate_layout:
        return [generate_layout(config.env, int(s), config.layout) for s in seeds]
    return [generate_layout(config.env, config.env_seed, config.layout)]


def resolve_schedule(config: SimConfig, arch: str) -> str:
    if config.schedule != "auto":
        return config.schedule
    if arch != "cpu" or config.n_robots >= PER_STEP_MIN_ROBOTS:
        return "per_step"
    return "fused"


def _checked_layouts(config: SimConfig, layouts, layout_index) -> np.ndarray:
    """(n_trials,) int32 each trial's index into `layouts` (default: the only one, or one
    per trial); ConfigError where the layouts cannot be batched together."""
    if layout_index is None:
        if len(layouts) not in (1, config.n_trials):
            raise ConfigError(f"give 1 or {config.n_trials} layouts, not {len(layouts)}")
        layout_index = np.arange(config.n_trials) if len(layouts) > 1 else np.zeros(config.n_trials)
    layout_index = np.asarray(layout_index, dtype=np.int32)
    if layout_index.shape != (config.n_trials,) or not (0 <= layout_index).all():
        raise ConfigError("layout_index must give one layout per trial")
    if layout_index.max() >= len(layouts):
        raise ConfigError("layout_index refers to a layout that was not given")
    if len({(lay.side_m, lay.nest_radius_m) for lay in layouts}) > 1:
        raise ConfigError("layouts batched together must share arena side and nest radius")
    return layout_index


def prepare(
    config: SimConfig,
    *,
    seeds: np.ndarray | None = None,
    initial_state: dict | None = None,
    arch: str = "cpu",
    threads: int | None = None,
    layouts: list[Layout] | None = None,
    layout_index: np.ndarray | None = None,
    learning_time_s: np.ndarray | None = None,
    count_work: bool = False,
):
    """Build (or reuse) the world for a run and write its step-0 state.

    `layouts` replaces the generated ones; `layout_index` (n_trials,) says which
    layout each trial uses (default: the only one, or one per trial).
    `learning_time_s` (n_trials,) sets OPI-GA's generation duration per trial.
    `count_work` runs a counting build (kernels/work.py).

    Returns:
        (batch, controller): the Batch (with `.world` and `.layouts`) and the started controller.
    """
    if not isinstance(config, SimConfig):
        raise ConfigError(f"config must be a SimConfig, got {type(config).__name__}")
    if arch not in kernels.ARCHES:
        raise ConfigError(f"unknown arch {arch!r}; choose one of {', '.join(kernels.ARCHES)}")
    if threads is not None:
        threads = convert("threads", int, threads)
        if threads < 1:
            raise ConfigError(f"threads must be >= 1, got {threads}")
    if seeds is None:
        seeds = trial_seeds(config.seed, (), config.n_trials)
    seeds = seed_array(seeds, config.n_trials)
    if arch == "vulkan" and config.schedule == "fused":
        raise ConfigError(FUSED_ON_VULKAN)
    kernels.init(arch, threads)
    controller = controllers.get(config.algorithm)(config)
    if layouts is None:
        layouts = make_layouts(config, seeds)
    layout_index = _checked_layouts(config, layouts, layout_index)
    feature_classes = active_features(config)
    for cls in feature_classes:
        cls.check(config, layouts)
    if learning_time_s is None:
        learning_time_s = np.full(config.n_trials, config.learning_time)
    learning_time_s = np.asarray(learning_time_s, dtype=np.float64)
    if learning_time_s.shape != (config.n_trials,) or not (learning_time_s > 0).all():
        raise ConfigError("learning_time_s must give one positive value per trial")
    scene = build_scene(config, layouts)
    features = [cls(config, layouts, scene) for cls in feature_classes]
    cap_n = pow2(config.n_robots, 16)
    n_objects = max(len(lay.objects) for lay in layouts)
    capacity = (
        # Small runs share one world (and its compiled kernels): at least 4096 robot slots.
        pow2(config.n_trials, max(1, 4096 // cap_n)),
        cap_n,
        pow2(n_objects, 32),
        # Grid worlds of up to 4 layouts of 512^2 cells (12.6 MB) share one world.
        pow2(len(layouts), 4 if not scene.spatial and scene.grid_capacity <= 512 else 1),
        scene.grid_capacity,
        scene.spatial_capacity(),
        controller.fields(),
        tuple((feature.kernel, feature.capacity()) for feature in features),
        count_work,
    )
    need = (config.n_trials, config.n_robots, n_objects, len(layouts), scene.grid_n)
    world = get_world(capacity, need)
    batch = Batch(world, config, seeds, layouts, layout_index, learning_time_s,
                  scene.robot_cell_m, features)  # fmt: skip
    reset_world(world, batch, layouts, scene, config)
    fill_params(world, config, layouts[0], scene, controller, features)
    controller.start(batch, initial_state)
    return batch, controller


def _sync_steps(config: SimConfig, controller_sync: set, reorder: bool, progress: bool):
    """The steps the run loop stops at, increasing, the last `n_steps`: the controller's
    syncs, trace frames, progress callbacks and (spatial runs) robot reorders."""
    n_steps, k = config.n_steps, config.trace_every
    sync = set(controller_sync)
    if k:
        sync |= set(range(k, n_steps, k))
    if progress:
        sync |= set(range(PROGRESS_EVERY, n_steps, PROGRESS_EVERY))
    if reorder:
        sync |= set(range(config.reorder_every, n_steps, config.reorder_every))
    return sorted(s for s in sync if 0 < s < n_steps) + [n_steps]


def _run_loop(batch: Batch, controller, schedule: str, progress, ablate: int):
    """Step `batch` to its end, stopping at `_sync_steps` for the controller, trace
    frames, progress and reorders (features capture their own frames). Returns (robot
    frames, timing: kernel_s, total_s, cpu_s in seconds)."""
    world, config = batch.world, batch.config
    n_steps = config.n_steps
    ctrl = controller.kernel
    trial_every = controller.trial_every()
    controller_sync = set(controller.sync_steps(n_steps))
    k = config.trace_every
    reorder = world.spatial and schedule == "per_step" and config.reorder_every > 0
    sync = _sync_steps(config, controller_sync, reorder, progress is not None)
    frames = []

    def capture(step):
        dirv = batch.get("dirv")
        heading = np.arctan2(dirv[..., 1], dirv[..., 0])
        stopped = batch.get("stop_timer") > 0
        frames.append((step, batch.get("pos"), heading, batch.get("state"), stopped))
        for feature in batch.features:
            feature.capture(world, batch, step)

    kernel_s = 0.0
    t_start = time.perf_counter()
    cpu_start = time.process_time()
    if k:
        capture(0)
    s0 = 0
    for s1 in sync:
        t0 = time.perf_counter()
        if schedule == "fused":
            world.run_fused(s0, s1, batch.n_trials, batch.n_robots, ctrl, ablate)
        else:
            world.run_per_step(s0, s1, batch.n_trials, batch.n_robots, ctrl, trial_every, ablate)
        kernels.backend.ti.sync()
        kernel_s += time.perf_counter() - t0
        if progress is not None:
            progress((s1 - s0) * batch.n_trials * batch.n_robots)
        if s1 < n_steps:
            if reorder and s1 % config.reorder_every == 0:
                batch.reorder(batch.robot_cell_m)
            if k and s1 % k == 0:
                capture(s1)
            if s1 in controller_sync:
                controller.on_sync(batch, s1)
                for feature in batch.features:
                    feature.after_sync(world)
        s0 = s1
    if k:
        capture(n_steps)
    controller.finish(batch, n_steps)
    total_s = time.perf_counter() - t_start
    cpu_s = time.process_time() - cpu_start
    return frames, {"kernel_s": kernel_s, "total_s": total_s, "cpu_s": cpu_s}


def simulate(
    config: SimConfig,
    *,
    seeds: np.ndarray | None = None,
    initial_state: dict | None = None,
    arch: str = "cpu",
    threads: int | None = None,
    progress=None,
    ablate: int = 0,
    layouts: list[Layout] | None = None,
    layout_index: np.ndarray | None = None,
    learning_time_s: np.ndarray | None = None,
    count_work: bool = False,
) -> SimResult:
    """Run `config.n_trials` trials of one configuration, batched in one world.

    Every trial runs `config.n_robots` robots for `config.duration_s` seconds in steps of
    `config.dt_s` seconds; a trial's result depends only on its seed (not on the batch,
    the thread count or the schedule).

    Args:
        config: what to run (`SimConfig`; `SimConfig.paper(...)` for the paper regime).
        seeds: (n_trials,) integer trial seeds in 0 .. 2**32 - 1; default
            `trial_seeds(config.seed, (), n_trials)`.
        initial_state: the controller's learned state per trial (a previous run's
            `SimResult.end_state`: arrays with a leading n_trials axis), or None for a
            fresh start.
        arch: Taichi backend ("cpu", "cuda", "vulkan"); one per process.
        threads: CPU threads (None: all).
        progress: optional callable(robot_steps_done: int), called after each kernel
            segment (at least every PROGRESS_EVERY steps) with the robot-steps it ran.
        layouts: explicit `Layout`s instead of generated ones.
        layout_index: (n_trials,) int, the index into `layouts` of each trial's layout
            (default: the only one, or one per trial).
        learning_time_s: (n_trials,) OPI-GA generation duration (s) per trial (default:
            `config.learning_time`).
        ablate: benchmark only: `kernels.codes.ABLATE_*` bits that skip physics phases
            (results are then not the model's).
        count_work: benchmark only: a counting build, whose `timing["work"]` gives
            {counter: total over all robots} (kernels/work.py `WORK_NAMES`); the same
            results, compiled separately.
    Returns:
        A `SimResult`: its tables (trials, robots, generations, trace, objects, cars),
        the controllers' end state, the layouts and the timing.
    Raises:
        ConfigError: a seed, initial state, layout or arch that cannot be used.
    """
    batch, controller = prepare(
        config,
        seeds=seeds,
        initial_state=initial_state,
        arch=arch,
        threads=threads,
        layouts=layouts,
        layout_index=layout_index,
        learning_time_s=learning_time_s,
        count_work=count_work,
    )
    schedule = resolve_schedule(config, arch)
    frames, timing = _run_loop(batch, controller, schedule, progress, ablate)
    result = build_result(batch, controller, schedule, frames, timing)
    if count_work:
        totals = batch.get("work").reshape(-1, len(kernels.WORK_NAMES)).sum(axis=0)
        result.timing["work"] = dict(zip(kernels.WORK_NAMES, totals.tolist(), strict=True))
    return result
