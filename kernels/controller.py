"""The in-kernel half of a controller: the hooks the step calls, and the fields they use.

A `KernelController` is passed to the step kernels as their `ctrl` template argument,
so each controller compiles its own step. The step calls, for robot i of trial t:

| hook                             | when                                                 |
| -------------------------------- | ---------------------------------------------------- |
| `clock(w, t, i, step)`           | every step, before the object scan, in every state   |
| `search(w, t, i, step)`          | every step the robot is searching: set `w.dirv`      |
| `on_pickup(w, t, i, step, xy)`   | the robot took the object at xy (m)                  |
| `on_drop(w, t, i, step)`         | the robot delivered its object to the nest           |
| `moved(w, t, i, dist)`           | after the move, with the distance travelled (m)      |
| `sensed(w, t, i, step)`          | after the robot's sensing phase                      |
| `fitness(w, t, j) -> f32`        | robot j's fitness, read by the robots that meet it   |
| `met(w, t, i, f_j, r_j)`         | robot i saw the LED of robot r_j, of fitness f_j     |
| `trial_step(w, t, step)`         | once per trial before a step (see `trial_every`)     |

Every hook defaults to doing nothing (`search`: keep the heading). Fields a controller
needs beyond the world's own are declared as `FieldSpec`s; the world allocates them by
name, so hooks read them as `w.<name>`.
"""

from collections.abc import Callable
from dataclasses import dataclass

from .backend import ti

FIELD_KINDS = ("robot", "trial", "object")
DTYPES = ("f32", "i32", "vec2")


@dataclass(frozen=True)
class FieldSpec:
    """One world field: `name`, dtype "f32", "i32" or "vec2", shape (T, N, *extra) for a
    "robot" field, (T, *extra) for a "trial" field or (T, O, *extra) for an "object" field
    (O: objects per layout), filled with `reset` before every run."""

    name: str
    dtype: str = "f32"
    extra: tuple[int, ...] = ()
    reset: float = 0
    kind: str = "robot"

    def __post_init__(self):
        if self.dtype not in DTYPES or self.kind not in FIELD_KINDS:
            raise ValueError(f"field {self.name}: dtype in {DTYPES}, kind in {FIELD_KINDS}")
        object.__setattr__(self, "extra", tuple(int(n) for n in self.extra))


@ti.func
def _func_nothing(w: ti.template(), t, i, step):
    pass


@ti.func
def _func_nothing_at(w: ti.template(), t, i, step, xy):
    pass


@ti.func
def _func_nothing_moved(w: ti.template(), t, i, dist):
    pass


@ti.func
def _func_no_fitness(w: ti.template(), t, j):
    return 0.0


@ti.func
def _func_nothing_met(w: ti.template(), t, i, f_j, r_j):
    pass


@ti.func
def _func_nothing_in_trial(w: ti.template(), t, step):
    pass


@dataclass(frozen=True, eq=False)
class KernelController:
    """The hooks of one controller (module docstring), each a `@ti.func`.

    Flags, read at compile time:
        shares_fitness: robots read each other's `fitness` when they meet (the spatial
            step then snapshots it with the positions).
        writes_trial_fields: a hook writes trial fields that other robots' hooks read in
            the same step (`sensed` writing what their `search` reads; `on_drop` writing
            what their `fitness` or `met` reads at encounters), so sensing and acting
            may not share one pass.
    """

    name: str
    clock: Callable = _func_nothing
    search: Callable = _func_nothing
    on_pickup: Callable = _func_nothing_at
    on_drop: Callable = _func_nothing
    moved: Callable = _func_nothing_moved
    sensed: Callable = _func_nothing
    fitness: Callable = _func_no_fitness
    met: Callable = _func_nothing_met
    trial_step: Callable = _func_nothing_in_trial
    shares_fitness: bool = False
    writes_trial_fields: bool = False
