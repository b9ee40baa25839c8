"""The controller interface: what every search algorithm provides to the simulator.

A controller has two halves. Its per-step rules run inside the kernels
(kernels/steering.py, chosen by `code`); its Python half sets per-robot
fields at the start of a run, acts at the sync steps it asks for, and carries
learned state from one trial to another.
"""

from __future__ import annotations

import numpy as np
import pandas as pd


class Controller:
    """Base class. Subclasses set `name` and `code`, and override what they need.

    Args:
        config: the run's `SimConfig`.
    """

    name = "base"
    code = -1
    #: Learned state kept across trials; empty for memoryless controllers.
    state_keys: tuple[str, ...] = ()

    def __init__(self, config):
        self.config = config

    # Sizes of controller-specific fields.
    las_cells = 1
    scaam_cells = 1

    def start(self, batch, initial_state: dict | None) -> None:
        """Fill per-robot fields before step 0 (speeds, learned state)."""
        batch.set("speed", np.full(batch.shape, self.config.robot.baseline_speed_mps))

    def sync_steps(self, n_steps: int) -> list[int]:
        """Steps (in 1..n_steps) at which `on_sync` must run, before that step executes."""
        return []

    def on_sync(self, batch, step: int) -> None:
        """Python-side work at a sync step."""

    def finish(self, batch, step: int) -> None:
        """Called once after the last step."""

    def export_state(self, batch) -> dict[str, np.ndarray]:
        """Learned state per trial (arrays with a leading trial axis)."""
        return {}

    def log(self) -> pd.DataFrame | None:
        """Per-robot, per-generation records, if the controller keeps any."""
        return None

    def check_state(self, initial_state: dict | None, batch) -> None:
        """Reject an initial state this controller cannot use."""
        from ..errors import ConfigError

        if not initial_state:
            return
        missing = [k for k in self.state_keys if k not in initial_state]
        if missing:
            raise ConfigError(f"initial state for {self.name} lacks {', '.join(missing)}")
        for key in self.state_keys:
            if np.asarray(initial_state[key]).shape[0] != batch.n_trials:
                raise ConfigError(
                    f"initial state {key!r} has {np.asarray(initial_state[key]).shape[0]} trials, "
                    f"the run has {batch.n_trials}"
                )
