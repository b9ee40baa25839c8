"""Run a batch of trials: layouts -> world fields -> kernels, with the controller's
Python half at its sync steps. `simulate(config)` is the public entry point; the world
and its numpy access are in opiga_ti.sim.batch, the result tables in opiga_ti.sim.tables.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from .. import controllers, kernels
from ..config.sim import COLLISION_SENSING, SimConfig
from ..core.detection import DETECTIONS
from ..core.errors import ConfigError
from ..core.rng import S_START_HEADING, trial_seeds, uniform
from ..core.values import convert, seed_array, steps
from ..world.environments import generate_layout
from ..world.grids import HOME_DIRECT, HOME_STEPS
from ..world.layouts import Layout
from .batch import Batch, get_world, pow2
from .features import active_features
from .scene import CLEAR_CAP_M, Scene, build_scene, object_candidates, scan_reach_m
from .tables import object_table, robot_table, trace_table, trial_table

codes = kernels.codes
_COMPASS = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])  # headings 0..270 deg
PER_STEP_MIN_ROBOTS = 256  # auto schedule: per-step launches from this population up
PROGRESS_EVERY = 1024  # steps between progress callbacks
FUSED_ON_VULKAN = (
    "schedule 'fused' cannot run on vulkan: it loops over a trial's steps inside one GPU "
    "thread, and on Mesa's lavapipe device atomics inside such a loop end it early; use "
    "'per_step' or 'auto'"
)


@dataclass(repr=False)
class SimResult:
    """What a batch of trials produced: long-format tables, one row per trial, robot,
    generation, frame or object, each carrying its `trial` index (docs/outputs.md gives
    every column with its unit). Lengths are in metres, times in seconds, steps of
    `config.dt_s` seconds.

    Attributes:
        trials: n_trials rows: the trial's seed, labels and outcomes (objects collected,
            collisions, encounters, time to half the objects in s, ...).
        robots: n_trials x n_robots rows, one per (trial, robot): objects collected and
            picked up, collisions, encounters, whether carrying at the end, end x, y (m).
        generations: OPI-GA only, one row per robot at each generation boundary and at
            the trial's end: time_s, decoded genes, fitness, c_g, e_g, strategy PMF,
            energy, x, y (m); None for the other controllers.
        trace: with `config.trace_every` > 0, n_trials x n_robots x frames rows: trial,
            robot, step, x, y (m), heading (rad), state, stopped, every `trace_every`
            steps and at the last; else None.
        objects: n_trials x objects rows, one per (trial, object): x, y (m), picked_step,
            dropped_step (-1: never), picked_by (robot id, -1), dropped_nest.
        end_state: the controller's learned state per trial, arrays with a leading
            n_trials axis (to start a follow-on run from, `simulate(initial_state=...)`);
            empty for memoryless controllers.
        layouts: the `Layout`s used: one shared by every trial, or one per trial.
        timing: seconds in kernels and on the Python side (kernel_s, python_s,
            total_s), the CPU seconds of all the process's threads over total_s
            (cpu_s), robot_steps, schedule, world_bytes (the fields of the world
            the run used) and detection_bytes (its fields the detection models and
            the collision stop add: `kernels.DETECTION_STATE`).
        cars: with cars and a trace, n_trials x cars x frames rows: trial, car, step,
            x, y (m), lane at the trace's frames; else None.
        config: the `SimConfig` the trials ran with (None if not known).

    `repr()` is a one-line summary (the config's env, algorithm, robots, trials and
    duration, and each table's rows), not the tables.
    """

    trials: pd.DataFrame
    robots: pd.DataFrame
    generations: pd.DataFrame | None
    trace: pd.DataFrame | None
    objects: pd.DataFrame
    end_state: dict
    layouts: list
    timing: dict = field(default_factory=dict)
    cars: pd.DataFrame | None = None
    config: SimConfig | None = None

    def __repr__(self) -> str:
        c = self.config
        head = (
            f"env={c.env!r}, algorithm={c.algorithm!r}, robots={c.n_robots}, "
            f"trials={c.n_trials}, duration_s={c.duration_s:g}; "
            if c is not None
            else ""
        )
        tables = ("trials", "robots", "generations", "trace", "objects", "cars")
        rows = ", ".join(
            f"{name} {'-' if getattr(self, name) is None else len(getattr(self, name))}"
            for name in tables
        )
        return f"SimResult({head}rows: {rows})"

    def view(self, trial: int = 0, path="trial.html", max_mb: float = 25.0, stride=None):
        """Write trial `trial` as a self-contained interactive HTML page (`opiga_ti.viewer`;
        docs/viewer.md); needs a trace. Returns the path written.

        Args:
            trial: the trial's index.
            path: the HTML file to write (parent folders are made).
            max_mb: size cap of the page; the frame stride is chosen to fit it.
            stride: show every `stride`-th traced frame instead (ConfigError if over the cap).
        """
        from ..viewer import page
        from ..viewer import trial as trials

        return page.write_page(trials.from_result(self, trial), path, max_mb, stride)[0]


def _fill_params(world, config: SimConfig, layout: Layout, scene: Scene, controller,
                 features) -> None:  # fmt: skip
    """The world's parameter tables (kernels.codes FP_*, IP_*): the robot's, the arena's,
    the CRW's (shared by the controllers that walk), the features', then the
    controller's own."""
    r = config.robot
    dt = config.dt_s
    fp = np.zeros(codes.N_FP, dtype=np.float32)
    fp[codes.FP_DT] = dt
    fp[codes.FP_RADIUS] = r.radius_m
    fp[codes.FP_SENSOR_RANGE] = r.sensor_range_m
    fp[codes.FP_AVOID_DIST] = r.avoid_distance_m
    fp[codes.FP_COLLISION_DIST] = r.collision_distance_m
    fp[codes.FP_CONTACT_RELEASE] = r.contact_release_m
    fp[codes.FP_CAMERA_RANGE] = r.camera_range_m
    fp[codes.FP_CAMERA_COS] = math.cos(math.radians(r.camera_half_angle_deg))
    fp[codes.FP_CAMERA_SIN] = math.sin(math.radians(r.camera_half_angle_deg))
    # A probability per second as a probability per step: 1 stays exactly 1 (always).
    fp[codes.FP_RECOGNISE] = 1.0 - (1.0 - r.recognition_per_s) ** dt
    fp[codes.FP_RECOGNISE_SIGHTING] = r.recognition_per_sighting
    fp[codes.FP_RECOGNISE_VIEWPOINT] = r.recognition_per_viewpoint
    fp[codes.FP_VIEW_CELL_INV] = 1.0 / r.view_cell_m
    fp[codes.FP_LEG_TOL] = r.top_speed_mps * dt
    fp[codes.FP_PICKUP_DIST] = r.radius_m + layout.object_radius_m
    fp[codes.FP_LED_RANGE] = 2 * r.radius_m + r.led_extra_m
    fp[codes.FP_PAIR_REACH] = r.interaction_reach_m
    fp[codes.FP_CELL] = config.grid_cell_m
    fp[codes.FP_INV_CELL] = 1.0 / config.grid_cell_m
    fp[codes.FP_CRW_AHEAD] = config.crw.p_ahead
    fp[codes.FP_SIDE] = layout.side_m
    fp[codes.FP_CAND_INV] = codes.CAND_CELLS / layout.side_m
    ip = np.zeros(codes.N_IP, dtype=np.int32)
    ip[codes.IP_CRW_EVERY] = steps(config.crw.interval_s, dt)
    ip[codes.IP_AVOID_HOLD] = int(round(r.avoid_hold_s / dt))
    # LED encounters: robots count them whatever the controller; OPI-GA can turn them off.
    ip[codes.IP_ENCOUNTERS_ON] = int(config.opiga.encounters)
    ip[codes.IP_COMPASS] = int(r.headings == "compass4")
    ip[codes.IP_DETECTION] = DETECTIONS.index(r.detection)
    ip[codes.IP_VIEW_SHARED] = int(r.viewpoint_outcome == "shared")
    ip[codes.IP_DWELL_STEPS] = int(round(r.recognition_dwell_s / dt))
    ip[codes.IP_COLLISION_STOP] = int(round(r.collision_stop_s / dt))
    ip[codes.IP_COLLISION_SENSE] = COLLISION_SENSING.index(r.collision_sensing)
    if r.detection == "dwell" and max(config.n_steps, world.capacity[2]) >= 2**24:
        # kernels/world.py `sight` holds the tracked object and its step exactly in f32
        raise ConfigError("robot.detection 'dwell' needs runs under 2**24 steps and objects")
    ip[codes.IP_GRID_N] = scene.grid_n
    ip[codes.IP_NAV_N] = scene.nav_n
    fp[codes.FP_NAV_CELL_INV] = 1.0 / scene.nav_cell_m
    fp[codes.FP_NAV_CELL] = scene.nav_cell_m
    fp[codes.FP_CLEAR_CAP] = CLEAR_CAP_M
    if scene.spatial:
        ip[codes.IP_RECT_BINS] = scene.rects.bins
        fp[codes.FP_RECT_BIN_INV] = 1.0 / scene.rects.bin_m
        ip[codes.IP_OBJ_BINS] = scene.objects.bins
        fp[codes.FP_OBJ_BIN_INV] = 1.0 / scene.objects.bin_m
        ip[codes.IP_ROBOT_BINS] = scene.robot_bins
        fp[codes.FP_ROBOT_BIN_INV] = 1.0 / scene.robot_cell_m
    for feature in features:
        feature.write_params(fp, ip)
    controller.write_params(fp, ip, layout)
    world.write("fp", fp)
    world.write("ip", ip)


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


def _write_grid_statics(world, scene: Scene, layouts, config) -> None:
    """A grid world's clearance grids and object-candidate cells, per layout."""
    clr = np.full(world.clr.shape, -1.0, dtype=np.float32)
    for k, c in enumerate(scene.clr):
        clr[k, : c.shape[0], : c.shape[1]] = c
    world.write("clr", clr)
    cand = np.zeros(world.obj_cand.shape, dtype=np.uint32)
    reach = scan_reach_m(config, layouts[0])
    for k, layout in enumerate(layouts):
        cand[k] = object_candidates(layout, reach, cand.shape[-1])
    world.write("obj_cand", cand)


def _reset_world(world, batch: Batch, layouts, scene: Scene, config) -> None:
    """Write every robot, object and layout field for step 0."""
    T, N = batch.shape  # noqa: N806
    cap_t, cap_n, cap_o, cap_l = world.capacity[:4]
    obj = np.zeros((cap_l, cap_o, 2), dtype=np.float32)
    n_obj = np.zeros(cap_l, dtype=np.int32)
    has_buildings = np.zeros(cap_l, dtype=np.int32)
    if scene.spatial:
        nav = np.full(world.nav_code.shape, HOME_DIRECT, dtype=np.uint8)
    else:
        nav = np.zeros(world.nav.shape + (2,), dtype=np.float32)
    for k, layout in enumerate(layouts):
        obj[k, : len(layout.objects)] = layout.objects
        n_obj[k] = len(layout.objects)
        has_buildings[k] = int(len(layout.buildings) > 0)
        g = scene.nav[k].shape[0]
        nav[k, :g, :g] = scene.nav[k]
    world.write("n_obj", n_obj)
    world.write("has_buildings", has_buildings)
    for feature in batch.features:
        feature.reset(world, batch)
    world.write("nav_code" if scene.spatial else "nav", nav)
    world.write("home_steps", HOME_STEPS)
    if not scene.spatial:
        _write_grid_statics(world, scene, layouts, config)
    else:
        rect = np.zeros(world.rect.shape + (4,), dtype=np.float32)
        for k, layout in enumerate(layouts):
            rect[k, : len(layout.buildings)] = layout.buildings
        world.write("rect", rect)
        counts = np.zeros(world.rect_bin_n.shape, dtype=np.int32)
        items = np.zeros(world.rect_bin.shape, dtype=np.int32)
        n_lay, bins, _, per_bin = scene.rects.items.shape  # a borrowed world may hold more
        counts[:n_lay, :bins, :bins] = scene.rects.counts
        items[:n_lay, :bins, :bins, :per_bin] = scene.rects.items
        world.write("rect_bin_n", counts)
        world.write("rect_bin", items)
        index = scene.objects
        start = np.zeros(world.obj_start.shape, dtype=np.int32)
        start[: len(layouts), : index.start.shape[1]] = index.start
        world.write("obj_start", start)
        order = np.tile(np.arange(cap_o), (cap_l, 1))  # kernel object k of layout l: order[l, k]
        for k, layout in enumerate(layouts):
            order[k, : len(layout.objects)] = index.order[k, : len(layout.objects)]
        obj = obj[np.arange(cap_l)[:, None], order]
        batch.object_order = order[batch.layout_index]
        world.fill("cell_count", 0)
    world.write("obj", obj)

    layout_of = np.zeros(cap_t, dtype=np.int32)
    layout_of[:T] = batch.layout_index
    world.write("layout_of", layout_of)
    world.write("n_left", n_obj[layout_of])
    seeds = np.zeros(cap_t, dtype=np.uint32)
    seeds[:T] = batch.seeds
    world.write("tseed", seeds)
    world.reset_fields()

    pos = np.zeros((cap_t, cap_n, 2), dtype=np.float32)
    for t in range(T):
        pos[t, :N] = scene.starts[layout_of[t]]
    world.write("pos", pos)
    world.write("pos_prev", pos)
    u = uniform(batch.seeds[:, None], np.arange(N)[None, :], 0, S_START_HEADING)
    dirv = np.zeros((cap_t, cap_n, 2), dtype=np.float32)
    if config.robot.headings == "compass4":  # the kernels' _func_compass_angle, in numpy
        dirv[:T, :N] = _COMPASS[np.floor(4 * u).astype(np.int64)]
    else:
        dirv[:T, :N] = np.stack([np.cos(2 * np.pi * u), np.sin(2 * np.pi * u)], axis=-1)
    dirv[T:, :, 0] = 1.0
    dirv[:, N:, 0] = 1.0
    world.write("dirv", dirv)
    rid = np.zeros(world.rid.shape, dtype=np.int32)
    rid[:] = np.arange(cap_n)[None, :]
    world.write("rid", rid)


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
    _reset_world(world, batch, layouts, scene, config)
    _fill_params(world, config, layouts[0], scene, controller, features)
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


def _result(batch: Batch, controller, schedule: str, frames, timing) -> SimResult:
    """The finished run's `SimResult`."""
    config, layouts = batch.config, batch.layouts
    robots = robot_table(batch, config)
    trials = trial_table(robots, batch, config, layouts)
    extra = {}
    for feature in batch.features:
        trials = trials.assign(**feature.trial_columns(batch))
        extra.update(feature.tables(batch))
    return SimResult(
        trials=trials,
        robots=robots,
        generations=controller.log(),
        trace=trace_table(frames, batch) if frames else None,
        objects=object_table(batch, layouts),
        end_state=controller.export_state(batch),
        layouts=layouts,
        cars=extra.get("cars"),
        config=config,
        timing={
            "kernel_s": timing["kernel_s"],
            "python_s": timing["total_s"] - timing["kernel_s"],
            "total_s": timing["total_s"],
            "cpu_s": timing["cpu_s"],
            "robot_steps": batch.n_trials * batch.n_robots * config.n_steps,
            "schedule": schedule,
            "world_bytes": batch.world.nbytes(),  # the fields of the world this run used
            "detection_bytes": batch.world.nbytes(kernels.DETECTION_STATE),
        },
    )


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
    result = _result(batch, controller, schedule, frames, timing)
    if count_work:
        totals = batch.get("work").reshape(-1, len(kernels.WORK_NAMES)).sum(axis=0)
        result.timing["work"] = dict(zip(kernels.WORK_NAMES, totals.tolist(), strict=True))
    return result
