"""Cell-based baselines (paper section 4.1); their source papers were not available,
so the rules are interpretations (README, Model section).

- LAS, learning-automata search (after Yang et al.): each robot keeps a
  probability vector over a grid of cells, travels to a sampled cell, searches
  it with a CRW for the dwell time; a find in the cell rewards it
  (p_i += a (1 - p_i), others x (1 - a)), an empty dwell penalises it (linear
  reward-penalty: p_i x (1 - b), others b / (r - 1) + (1 - b) p_j).
- SCAAM, inverted pheromone (after Kuyucu et al.): one shared grid of visit marks
  per trial, one mark per robot per mark interval in its cell, evaporation
  with a half-life, and each decision turns to the 4-neighbour cell with the
  fewest marks.

Both run in the kernels (kernels/ctrl_las.py, ctrl_scaam.py); here are their parameters,
start states and the numpy twins of the LAS updates used by the tests.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.values import Strict, steps
from ..kernels import codes
from ..kernels.ctrl_las import LAS
from ..kernels.ctrl_las import fields as las_fields
from ..kernels.ctrl_scaam import SCAAM
from ..kernels.ctrl_scaam import fields as scaam_fields
from .base import Controller


def las_reward(p: np.ndarray, cell: int, a: float) -> np.ndarray:
    """Linear reward of `cell` in probability vector(s) p (..., cells)."""
    out = p * (1.0 - a)
    out[..., cell] = p[..., cell] + a * (1.0 - p[..., cell])
    return out


def las_penalty(p: np.ndarray, cell: int, b: float) -> np.ndarray:
    """Linear penalty of `cell`: mass b moves evenly to the other cells."""
    r = p.shape[-1]
    out = b / (r - 1) + (1.0 - b) * p
    out[..., cell] = (1.0 - b) * p[..., cell]
    return out


@dataclass(frozen=True)
class LasConfig(Strict):
    SECTION = "las"
    cells_per_side: int = 5
    reward_a: float = 0.1
    penalty_b: float = 0.02
    dwell_s: float = 25.6
    travel_timeout_s: float = 25.6


@dataclass(frozen=True)
class ScaamConfig(Strict):
    SECTION = "scaam"
    cells_per_side: int = 20
    half_life_s: float = 60.0
    mark_interval_s: float = 1.0
    on_cell_entry: bool = True  # also mark, and decide, on entering a new cell (docs/model.md)
    prefer_ahead: bool = True  # the cell ahead wins a tie for fewest marks (docs/model.md)


class LearningAutomataSearch(Controller):
    name = "las"
    title = "LAS"
    colour = "#9467bd"
    kernel = LAS
    settings = LasConfig
    state_keys = ("las_p",)

    def __init__(self, config):
        super().__init__(config)
        self.las_cells = config.las.cells_per_side**2

    def fields(self):
        return las_fields(self.las_cells)

    def write_params(self, fp, ip, layout):
        las, dt = self.config.las, self.config.dt_s
        fp[codes.FP_LAS_A] = las.reward_a
        fp[codes.FP_LAS_B] = las.penalty_b
        fp[codes.FP_LAS_CELL] = layout.side_m / las.cells_per_side
        ip[codes.IP_LAS_CELLS] = las.cells_per_side
        ip[codes.IP_LAS_DWELL] = steps(las.dwell_s, dt)
        ip[codes.IP_LAS_TIMEOUT] = steps(las.travel_timeout_s, dt)

    def start(self, batch, initial_state):
        super().start(batch, initial_state)
        self.check_state(initial_state, batch)
        if initial_state:
            p = np.asarray(initial_state["las_p"], dtype=np.float32)
        else:
            p = np.full((*batch.shape, self.las_cells), 1.0 / self.las_cells)
        batch.set("las_p", p)
        batch.set("las_phase", codes.LAS_TRAVEL)
        batch.set("las_timer", 0)

    def export_state(self, batch):
        return {"las_p": batch.get("las_p")}


class Scaam(Controller):
    name = "scaam"
    title = "SCAAM"
    colour = "#ff7f0e"
    kernel = SCAAM
    settings = ScaamConfig
    state_keys = ("marks",)

    def __init__(self, config):
        super().__init__(config)
        self.scaam_cells = config.scaam.cells_per_side

    def fields(self):
        return scaam_fields(self.scaam_cells)

    def write_params(self, fp, ip, layout):
        scaam = self.config.scaam
        fp[codes.FP_SCAAM_CELL] = layout.side_m / scaam.cells_per_side
        fp[codes.FP_SCAAM_DECAY] = 0.5 ** (scaam.mark_interval_s / scaam.half_life_s)
        ip[codes.IP_SCAAM_CELLS] = scaam.cells_per_side
        ip[codes.IP_SCAAM_EVERY] = self.trial_every()
        ip[codes.IP_SCAAM_ON_ENTRY] = int(scaam.on_cell_entry)
        ip[codes.IP_SCAAM_PREFER_AHEAD] = int(scaam.prefer_ahead)

    def trial_every(self):
        return steps(self.config.scaam.mark_interval_s, self.config.dt_s)

    def start(self, batch, initial_state):
        super().start(batch, initial_state)
        self.check_state(initial_state, batch)
        shape = (batch.n_trials, self.scaam_cells, self.scaam_cells)
        marks = np.zeros(shape, dtype=np.float32)
        if initial_state:
            marks = np.asarray(initial_state["marks"], dtype=np.float32)
        batch.set_trial("marks", marks)

    def export_state(self, batch):
        return {"marks": batch.get_trial("marks")}
