"""The batched foraging world: Taichi fields for T trials x N robots and the step kernels.

Axis order everywhere: [trial, robot, ...] for robot state, [trial, object]
for object state, [layout, ix, iy] for obstacle grids (layouts are shared by
trials through `layout_of`). Fields are allocated once at a capacity and
reused: kernels take the sizes in use as arguments, so a new run of another
size does not recompile.

Two schedules run the same `@ti.func` physics (kernels/sensing.py, physics.py, cells.py):
- `run_fused(s0, s1, ...)`: one launch for many steps, parallel over trials,
  each trial's steps and robots serial inside (CPU, many trials);
- `run_per_step(s0, s1, ...)`: one launch per step whose phases each run in
  parallel over (trial, robot) (GPU, or one huge population).
"""

from dataclasses import dataclass

import numpy as np

from .backend import Field, MatrixField, current_arch, ti
from .cells import (
    _func_column_starts,
    _func_column_total,
    _func_count,
    _func_count_trial,
    _func_scatter,
)
from .codes import CAND_CELLS, IP_ROBOT_BINS, N_FP, N_IP
from .controller import FieldSpec
from .detection import VIEW_KEYS
from .feature import _func_clear
from .physics import NO_CLAIM, _func_act, _func_resolve
from .sensing import _func_sense, _func_sense_cells, _func_sense_trial
from .transfer import FieldCopier
from .work import N_WORK

# Taichi's CPU backend hands a parallel loop to its threads in tasks of 512 to 1024
# consecutive indices (block_dim is adaptive, whatever `ti.loop_config` asks), so a
# fused launch of at most 512 trials ran on one thread. Spreading the trials 512 indices
# apart makes every task hold one or two trials, and every thread gets some.
CPU_TRIAL_SPREAD = 512

(
    PHASE_COUNT,
    PHASE_COUNT_TRIAL,
    PHASE_COLUMN_TOTALS,
    PHASE_COLUMN_STARTS,
    PHASE_SCATTER,
    PHASE_SENSE_CELLS,
    PHASE_SENSE_ALL,
    PHASE_ACT,
    PHASE_SENSE_ACT,
    PHASE_RESOLVE,
    PHASE_FEATURES,
) = range(11)
# Filing robots into the cell list: on CPU one serial count per trial (atomics cost
# over ten times a plain increment there), on GPU an atomic count per robot.
FILE_CPU = (PHASE_COUNT_TRIAL, PHASE_SCATTER)
FILE_GPU = (PHASE_COUNT, PHASE_COLUMN_TOTALS, PHASE_COLUMN_STARTS, PHASE_SCATTER)
ALL_PAIRS_STEP = (PHASE_SENSE_ALL, PHASE_ACT, PHASE_RESOLVE)


# The world's own per-robot fields, (T, N, *extra), with the value each starts a run at
# (pos, pos_prev, dirv and rid are then written from the start state).
ROBOT_FIELDS = (
    FieldSpec("pos", "vec2"),  # m
    FieldSpec("pos_prev", "vec2"),  # m, before the last move
    FieldSpec("dirv", "vec2"),  # unit heading
    FieldSpec("speed"),  # m/s
    FieldSpec("state", "i32"),  # SEARCHING, APPROACHING or HOMING
    FieldSpec("carried", "i32", reset=-1),  # object carried, or -1
    FieldSpec("target", "i32", reset=-1),  # object approached, or -1
    FieldSpec("candidate", "i32", reset=-1),  # object claimed this step, or -1
    FieldSpec("avoid_timer", "i32"),  # steps
    FieldSpec("stuck", "i32"),  # avoidance turns in a row without moving
    FieldSpec("contact", "i32"),  # 1 while in contact (a collision reading), else 0
    FieldSpec("gap"),  # m, nearest body gap (fused sensing scratch)
    FieldSpec("contact_prev", "i32"),  # `contact` of the step before
    FieldSpec("rid", "i32"),  # the robot's id (slot order may change)
    FieldSpec("reading", extra=(3,)),  # m: left, front, right
    FieldSpec("collected", "i32"),  # objects delivered in this trial
    FieldSpec("pickups", "i32"),  # objects picked up in this trial
    FieldSpec("collisions", "i32"),  # collision onsets in this trial
    FieldSpec("encounters", "i32"),  # LED encounter onsets in this trial
    FieldSpec("events", "i32"),  # EV_* bits since the last sync
    FieldSpec("c_g", "i32"),  # deliveries this generation (reset by the GA)
    FieldSpec("e_g", "i32"),  # collisions this generation (reset by the GA)
    # Detection memory (physics._func_act): robot.detection "per_sighting": where the robot
    # looked last step (physics._func_look); "dwell": (tracked object + 1, the step it
    # was first tracked), integers held exactly in f32 (checked: under 2**24).
    FieldSpec("sight", "vec2"),
    FieldSpec("stop_timer", "i32"),  # steps left standing still after a collision onset
    # What the robot sees while searching (kernels/detection.py, the sightings counters).
    FieldSpec("look_prev", "vec2"),  # where it looked last step (physics._func_look)
    FieldSpec("search_path"),  # m driven while searching
    FieldSpec("heading_changes", "i32"),  # steps whose heading changed, while searching
    FieldSpec("views", "i32"),  # objects coming into view
    FieldSpec("draws", "i32"),  # recognition draws
    FieldSpec("turn_draws", "i32"),  # of them, on a step whose look changed (a turn)
    FieldSpec("recognitions", "i32"),  # objects recognised (approached or taken)
    FieldSpec("view_keys", "i32", extra=(VIEW_KEYS,)),  # per_viewpoint: the last new pairs
    # Bits 0-30: the objects 0-30 in view at the last step's scan (detection.VIEW_MEMO_*),
    # bit 31: the set is complete (the robot searched and scanned).
    FieldSpec("view_memo", "i32"),
)
# The robot state the detection models and the collision stop add (bench.py reports
# their bytes per robot).
DETECTION_STATE = ("sight", "stop_timer")
# Per (trial, object), reset the same way.
OBJECT_FIELDS = (
    FieldSpec("taken_by", "i32", reset=-1, kind="object"),  # robot id or -1
    FieldSpec("claim", "i32", reset=NO_CLAIM, kind="object"),  # lowest claimant this step
    FieldSpec("pick_step", "i32", reset=-1, kind="object"),  # step it was picked up, or -1
    FieldSpec("drop_step", "i32", reset=-1, kind="object"),  # step it reached the nest, or -1
    FieldSpec("drop_nest", "i32", reset=-1, kind="object"),  # the nest it reached, or -1
)


@dataclass(frozen=True)
class SpatialCapacity:
    """Sizes of a spatial world's indexes (bins per side and entries per bin)."""

    rects: int = 1
    rect_bins: int = 1
    rect_per_bin: int = 1
    obj_bins: int = 1
    robot_bins: int = 1
    nav: int = 1


@ti.data_oriented
class World:
    """Fields of one capacity.

    Args:
        trials: trial capacity T.
        robots: robots-per-trial capacity N.
        objects: objects-per-layout capacity O.
        layouts: layout capacity L.
        grid: obstacle-grid cells per side G.
        spatial: None (grid obstacles, all-pairs neighbours) or a SpatialCapacity.
        fields: the controller's own fields (`FieldSpec`s), beside `ROBOT_FIELDS`.
        features: the world's features, ``(KernelFeature, capacity)`` pairs in the order
            the step calls their hooks (kernels/feature.py).
        counting: a counting build: the field `work` (T, N, N_WORK) counts the step's
            costly pieces per robot (kernels/work.py); False compiles the counting out.
    """

    def __init__(
        self, trials, robots, objects, layouts, grid, spatial=None, fields=(), features=(),
        counting=False,
    ):  # fmt: skip
        self.capacity = (
            trials, robots, objects, layouts, grid, spatial, tuple(fields), tuple(features),
            counting,
        )  # fmt: skip
        self.counting = bool(counting)
        self.robots_outer = current_arch() == "cpu"
        T, N, L, G = trials, robots, layouts, grid  # noqa: N806
        self.spatial = spatial is not None
        sp = spatial or SpatialCapacity()
        # Every per-robot field, in slot order; spatial runs may permute slots (robots
        # sorted by cell for memory locality): `rid` keeps each robot's identity.
        self.robot_fields: list[str] = []
        f32, i32 = ti.f32, ti.i32
        vec2 = ti.types.vector(2, f32)

        self.fp = ti.field(f32, N_FP)
        self.ip = ti.field(i32, N_IP)

        self.clr = ti.field(f32, (L, G, G) if not self.spatial else (1, 1, 1))  # m
        # Homing: grid worlds a unit vector per cell; spatial worlds a byte per cell,
        # one of the eight grid steps or straight at the nest (geometry.HOME_STEPS).
        self.nav = ti.field(vec2, (L, G, G) if not self.spatial else (1, 1, 1))
        self.nav_code = ti.field(ti.u8, (L, sp.nav, sp.nav) if self.spatial else (1, 1, 1))
        self.home_steps = ti.field(vec2, 8)
        self.has_buildings = ti.field(i32, L)
        # Features (nests, cars, ...): their own fields, and the per-robot ones they declare.
        self.n_trial_slots, self.n_layout_slots = T, L
        self.nav_shape = (L, sp.nav, sp.nav) if self.spatial else (L, G, G)
        self.features = tuple(feature for feature, _ in features)
        # Whether the camera's line of sight depends on static obstacles only (no feature
        # moves anything that blocks it): then what was in view a step ago can be recalled.
        self.static_sight = all(feature.line_clear is _func_clear for feature in self.features)
        feature_specs = tuple(
            spec for feature, cap in features for spec in feature.allocate(self, cap)
        )
        # Spatial worlds: buildings binned for clearance, objects numbered in bin order
        # (so a robot's scan, its target and the taken flags it reads lie together in
        # memory; the Python side maps them back to layout order), robots sorted into
        # cells every step for neighbour search (a counting sort: count, column
        # totals, cell starts, scatter of a snapshot).
        self.rect = ti.field(ti.types.vector(4, f32), (L, sp.rects))  # x0, y0, x1, y1 (m)
        self.rect_bin_n = ti.field(i32, (L, sp.rect_bins, sp.rect_bins))
        self.rect_bin = ti.field(i32, (L, sp.rect_bins, sp.rect_bins, sp.rect_per_bin))
        n_obj_bins = sp.obj_bins**2 if self.spatial else 0
        self.obj_start = ti.field(i32, (L, n_obj_bins + 1))  # bin b: [start[b], start[b + 1])
        cells = sp.robot_bins**2 if self.spatial else 0
        slots = N if self.spatial else 1
        self.cell_count = ti.field(i32, (T, max(cells, 1)))
        self.column_total = ti.field(i32, (T, sp.robot_bins))
        self.cell_start = ti.field(i32, (T, cells + 1))
        self.snap_pos = ti.field(vec2, (T, slots))  # m, sorted by cell
        self.snap_prev = ti.field(vec2, (T, slots))  # m, a step earlier
        self.snap_fit = ti.field(f32, (T, slots))  # fitness (OPI-GA)
        self.snap_rid = ti.field(i32, (T, slots))  # robot id
        # Per-step scratch, valid from a step's count to its sensing (so a reorder
        # between segments need not permute them).
        self.robot_cell = ti.field(i32, (T, N) if self.spatial else (1, 1))
        self.robot_rank = ti.field(i32, (T, N) if self.spatial else (1, 1))  # place in cell
        # The 2 x 2 cells a robot senses: two runs of the snapshot (physics._func_scatter).
        self.robot_block = ti.field(ti.types.vector(5, i32), (T, N) if self.spatial else (1, 1))
        # Grid worlds: per layout and candidate cell, bit o % 32 of word o // 32 is set
        # where object o may lie within a robot's reach from somewhere in the cell.
        words = -(-objects // 32) if not self.spatial else 1
        cand_cells = CAND_CELLS if not self.spatial else 1
        self.obj_cand = ti.field(ti.u32, (L, cand_cells, cand_cells, words))
        self.obj = ti.field(vec2, (L, objects))  # m
        self.n_obj = ti.field(i32, L)

        self.layout_of = ti.field(i32, T)
        self.tseed = ti.field(ti.u32, T)
        self.n_left = ti.field(i32, T)  # objects not yet taken
        work = (FieldSpec("work", "i32", extra=(N_WORK,)),) if self.counting else ()
        self.field_specs = ROBOT_FIELDS + OBJECT_FIELDS + feature_specs + tuple(fields) + work
        dtypes = {"f32": f32, "i32": i32, "vec2": vec2}
        for spec in self.field_specs:
            if hasattr(self, spec.name):
                raise ValueError(f"field {spec.name!r} is declared twice")
            lead = {"robot": (T, N), "trial": (T,), "object": (T, objects)}[spec.kind]
            f = ti.field(dtypes[spec.dtype], lead + spec.extra)
            if spec.kind == "robot":
                self.robot_fields.append(spec.name)
            setattr(self, spec.name, f)
        self.copier = FieldCopier({n: v for n, v in vars(self).items() if isinstance(v, Field)})

    def read(self, name: str, lead: tuple = ()):
        """A numpy copy of field `name` or of its leading block (`FieldCopier.read`)."""
        return self.copier.read(name, lead)

    def write(self, name: str, values, lead: tuple = ()) -> None:
        """Write `values` into field `name` or its leading block (`FieldCopier.write`)."""
        self.copier.write(name, values, lead)

    def fill(self, name: str, value) -> None:
        """Set every element of field `name` to `value`."""
        self.copier.write(name, np.full(self.copier.shape(name), value))

    def reset_fields(self) -> None:
        """Fill every declared field with its reset value, one launch per 32 fields (a
        `fill` per field would compile a kernel per field and world)."""
        for lo in range(0, len(self.field_specs), 32):  # Taichi warns over 32 unrolled loops
            self._kernel_reset(lo, min(lo + 32, len(self.field_specs)))

    @ti.kernel
    def _kernel_reset(self, lo: ti.template(), hi: ti.template()):
        for k in ti.static(range(lo, hi)):
            f = ti.static(getattr(self, self.field_specs[k].name))
            value = ti.static(self.field_specs[k].reset)
            for index in ti.grouped(f):
                if ti.static(self.field_specs[k].dtype == "vec2"):
                    f[index] = ti.Vector([value, value], ti.f32)
                else:
                    f[index] = value

    def nbytes(self, names=None) -> int:
        """Bytes held by this world's fields (or by the fields `names` only)."""
        total = 0
        fields = vars(self) if names is None else {n: getattr(self, n) for n in names}
        for value in fields.values():
            if isinstance(value, Field):
                count = 1
                for n in value.shape:
                    count *= n
                if isinstance(value, MatrixField):
                    count *= value.n * value.m
                total += (1 if value.dtype in (ti.u8, ti.i8) else 4) * count
        return total

    def run_fused(self, s0, s1, n_trials, n, ctrl, ablate=0) -> None:
        """Steps [s0, s1) of n_trials trials with n robots each, in one launch."""
        spread = CPU_TRIAL_SPREAD if current_arch() == "cpu" else 1
        self._kernel_fused(s0, s1, n_trials, n, ctrl, ablate, spread)

    @ti.kernel
    def _kernel_fused(
        self,
        s0: ti.i32,
        s1: ti.i32,
        n_trials: ti.i32,
        n: ti.i32,
        ctrl: ti.template(),
        ablate: ti.template(),
        spread: ti.template(),
    ):
        """Steps [s0, s1) of n_trials trials with n robots each, parallel over trials.

        The loop runs over n_trials x `spread` indices, of which every spread-th is a
        trial (`CPU_TRIAL_SPREAD`); the others do nothing."""
        for u in range(n_trials * spread):
            if u % spread == 0:
                t = u // spread
                for step in range(s0, s1):
                    for feature in ti.static(self.features):
                        feature.step_begin(self, t, n, False)
                    ctrl.trial_step(self, t, step)
                    _func_sense_trial(self, t, step, n, ctrl, ablate)
                    for i in range(n):
                        _func_act(self, t, i, step, ctrl, ablate)
                    for i in range(n):
                        _func_resolve(self, t, i, step, ctrl)

    @ti.kernel
    def _kernel_trial_phase(self, step: ti.i32, n_trials: ti.i32, ctrl: ti.template()):
        for t in range(n_trials):
            ctrl.trial_step(self, t, step)

    @ti.kernel
    def _kernel_phases(
        self,
        phases: ti.template(),
        step: ti.i32,
        n_trials: ti.i32,
        n: ti.i32,
        resolve_step: ti.i32,
        ctrl: ti.template(),
        ablate: ti.template(),
    ):
        """The given phases in order, in one launch: each a parallel loop over (trial,
        robot), over (trial, cell column) for the column passes, or over trials for
        the CPU's serial count. The scatter first resolves step resolve_step if >= 0.

        CPU: robots outermost (a flattened 2-D range costs an index decode and
        blocks LLVM's optimisations per element: measured 1.5x slower at 10^5
        robots); GPU: the flattened range, so many small trials fill the device.
        """
        for phase in ti.static(phases):
            if ti.static(phase in (PHASE_COLUMN_TOTALS, PHASE_COLUMN_STARTS)):
                for t, x in ti.ndrange(n_trials, self.ip[IP_ROBOT_BINS]):
                    if ti.static(phase == PHASE_COLUMN_TOTALS):
                        _func_column_total(self, t, x)
                    else:
                        _func_column_starts(self, t, x)
            elif ti.static(phase == PHASE_COUNT_TRIAL):
                for t in range(n_trials):
                    _func_count_trial(self, t, n)
            elif ti.static(phase == PHASE_FEATURES):
                for t in range(n_trials):
                    for feature in ti.static(self.features):
                        feature.step_begin(self, t, n, ti.static(self.spatial and not ablate))
            elif ti.static(self.robots_outer):
                for i in range(n):
                    for t in range(n_trials):
                        self._robot_phase(phase, t, i, step, n, resolve_step, ctrl, ablate)
            else:
                for t, i in ti.ndrange(n_trials, n):
                    self._robot_phase(phase, t, i, step, n, resolve_step, ctrl, ablate)

    @ti.func
    def _robot_phase(
        self,
        phase: ti.template(),
        t,
        i,
        step,
        n,
        resolve_step,
        ctrl: ti.template(),
        ablate: ti.template(),
    ):
        if ti.static(phase == PHASE_COUNT):
            _func_count(self, t, i)
        elif ti.static(phase == PHASE_SCATTER):
            _func_scatter(self, t, i, resolve_step, ctrl)
        elif ti.static(phase == PHASE_SENSE_CELLS):
            _func_sense_cells(self, t, i, step, ctrl)
        elif ti.static(phase == PHASE_SENSE_ALL):
            _func_sense(self, t, i, step, n, ctrl, ablate)
        elif ti.static(phase == PHASE_ACT):
            _func_act(self, t, i, step, ctrl, ablate)
        elif ti.static(phase == PHASE_SENSE_ACT):
            # Legal in one pass: sensing reads other robots only from the snapshot.
            _func_sense_cells(self, t, i, step, ctrl)
            _func_act(self, t, i, step, ctrl, ablate)
        else:
            _func_resolve(self, t, i, step, ctrl)

    def _feature_phase(self) -> tuple:
        """The features' per-trial phase, if any feature steps."""
        return (PHASE_FEATURES,) if any(f.steps for f in self.features) else ()

    def _file(self):
        return FILE_CPU if self.robots_outer else FILE_GPU

    def _cell_step(self, ctrl):
        """A spatial step's phases. CPU: sense and act in one pass (not for a controller
        whose sensing writes trial fields that others read while acting), the
        resolve folded into the next step's scatter; each task boundary costs a
        wake-up of the worker threads. Features (cars) step once the robots are filed."""
        cars = self._feature_phase()
        if not self.robots_outer:
            return FILE_GPU + cars + (PHASE_SENSE_CELLS, PHASE_ACT, PHASE_RESOLVE)
        if ctrl.writes_trial_fields:
            return FILE_CPU + cars + (PHASE_SENSE_CELLS, PHASE_ACT)
        return FILE_CPU + cars + (PHASE_SENSE_ACT,)

    def sense(self, step, n_trials, n, ctrl, ablate=0):
        """Phase 1 for one step: through the cell list (refiled first) in spatial
        worlds, else over all pairs."""
        if self.spatial and not ablate:
            self._kernel_phases(self._file() + (PHASE_SENSE_CELLS,), step, n_trials, n, -1, ctrl, 0)
        else:
            self._kernel_phases((PHASE_SENSE_ALL,), step, n_trials, n, -1, ctrl, ablate)

    def run_per_step(self, s0, s1, n_trials, n, ctrl, trial_every=0, ablate=0):
        """Steps [s0, s1), one launch per step, parallel over (trial, robot) within
        each phase. Every `trial_every` steps (0: never) the controller's per-trial
        hook runs first, in a launch of its own.

        Spatial worlds find neighbours through the robot cell list, refiled at
        the start of every step; others loop over all pairs. On CPU a spatial
        step's resolve runs at the start of the next step's launch, and after
        the last step in a launch of its own.
        """
        cells = self.spatial and not ablate
        cars = self._feature_phase()
        phases = self._cell_step(ctrl) if cells else cars + ALL_PAIRS_STEP
        carry = cells and self.robots_outer  # resolve carried into the next launch
        for step in range(s0, s1):
            if trial_every and step > 0 and step % trial_every == 0:
                self._kernel_trial_phase(step, n_trials, ctrl)
            pending = step - 1 if carry and step > s0 else -1
            self._kernel_phases(phases, step, n_trials, n, pending, ctrl, ablate)
        if carry and s1 > s0:
            self._kernel_phases((PHASE_RESOLVE,), s1 - 1, n_trials, n, -1, ctrl, ablate)
