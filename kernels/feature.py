"""The in-kernel half of a world feature (nests, cars, ...): its fields and the hooks the
step calls, each doing nothing unless the feature gives its own.

A world is built with a tuple of `(KernelFeature, capacity)` pairs; the step calls every
feature's hooks in that order, unrolled at compile time, so a world without a feature
compiles as if the feature did not exist. For robot i of trial t:

| hook                                      | when                                          |
| ----------------------------------------- | --------------------------------------------- |
| `step_begin(w, t, n, binned)`             | once per trial at the start of every step     |
|                                           | (`binned`: the robots are in the cell list)   |
| `sense(w, t, i, p, d_f, rd) -> (rd, gap)` | the robot's sensing at p heading d_f: lower   |
|                                           | the readings rd (m), give the body gap (m)    |
| `line_clear(w, t, p, q) -> 1 / 0`         | the camera's line of sight p -> q             |
| `move_free(w, t, i, q, step_len) -> 1/0`  | the robot may move to q (a step of step_len m) |
| `moved(w, t, i, step, lay)`               | after the robot's move, before its delivery   |

`allocate(world, capacity)` makes the feature's own fields on the world (as attributes
the hooks read as `w.<name>`) and returns the per-robot, per-trial or per-object ones as
`FieldSpec`s, which the world allocates and resets with its own.
"""

from collections.abc import Callable
from dataclasses import dataclass

from .backend import ti


def _no_fields(world, capacity) -> tuple:
    return ()


@ti.func
def _func_nothing_per_trial(w: ti.template(), t, n, _binned: ti.template()):
    pass


@ti.func
def _func_senses_nothing(w: ti.template(), t, i, p, d_f, rd):
    return rd, 1e9


@ti.func
def _func_clear(w: ti.template(), t, p, q):
    return 1


@ti.func
def _func_free(w: ti.template(), t, i, q, step_len):
    return 1


@ti.func
def _func_nothing_moved(w: ti.template(), t, i, step, lay):
    pass


def _same_capacity(have, want) -> bool:
    return have == want


@dataclass(frozen=True, eq=False)
class KernelFeature:
    """The hooks of one world feature (module docstring), each a `@ti.func`.

    Attributes:
        name: the feature's name.
        allocate: ``allocate(world, capacity) -> tuple[FieldSpec]``.
        covers: ``covers(have, want) -> bool``: a world made for capacity `have` serves
            a run that needs `want` (default: equal capacities).
        steps: the feature has a `step_begin` (the per-step schedule gives it a phase).
    """

    name: str
    allocate: Callable = _no_fields
    covers: Callable = _same_capacity
    steps: bool = False
    step_begin: Callable = _func_nothing_per_trial
    sense: Callable = _func_senses_nothing
    line_clear: Callable = _func_clear
    move_free: Callable = _func_free
    moved: Callable = _func_nothing_moved
