"""What `simulate` returns: `SimResult`, the tables of a batch of trials, and
`build_result`, which reads them out of a finished batch."""

from __future__ import annotations

from dataclasses import dataclass, field

import pandas as pd

from .. import kernels
from ..config.sim import SimConfig
from .batch import Batch
from .tables import object_table, robot_table, trace_table, trial_table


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


def build_result(batch: Batch, controller, schedule: str, frames, timing) -> SimResult:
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
