"""The paper's experiments as named grids of cells, and the presets that size them.

A cell is one (algorithm, environment, population, learning time, arena,
phase) point of a grid with its trial count. Cells that share algorithm,
population, arena and phase run together in one world (a chunk): the
environments and learning times differ per trial, not per launch.

| experiment     | paper          | grid |
| -------------- | -------------- | ---- |
| learning-time  | Tables 2-4     | OPI-GA x RN, PL, Urban x learning times 20..110 s |
| comparison     | Figs. 3-5      | 5 algorithms x 3 environments x populations 5, 10, 15 |
| generalization | Figs. 6-8      | 5 algorithms x 3 envs, seed 11, then seed 15 from its ends |
| behaviour      | Figs. 2, 9, 10 | OPI-GA, Urban, populations 15 and 10, generation logs |
| encounters     | Figs. 11-13    | OPI-GA, RN, 15 robots, 1.4 m arena, generation logs |
| scaling        | beyond paper   | OPI-GA, CRW x RN, Urban x 15 .. 150 000 robots, density kept |
| sensitivity    | beyond paper   | comparison grid x recognition rates, always down to the base's |

`scaling` and `sensitivity` are not paper experiments: they run only when named
(`--experiment scaling`). `sensitivity` repeats the comparison grid at
`sensitivity_steps` recognition rates spaced evenly in log from 1 (always) down to the base
config's `robot.recognition_per_s` (the calibrated value in the paper regime), with the
same trial seeds at every rate (common random numbers).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from . import controllers, environments
from .config import SimConfig
from .errors import ConfigError
from .values import Seed, Strict


@dataclass(frozen=True)
class SweepConfig(Strict):
    """Sizes of every experiment grid (the `[sweep]` table of a config file)."""

    SECTION = "sweep"

    learning_times_s: tuple[float, ...] = (20, 30, 40, 50, 60, 70, 80, 90, 100, 110)
    learning_population: int = 10
    learning_trials: int = 30
    comparison_populations: tuple[int, ...] = (5, 10, 15)
    comparison_trials: int = 50
    generalization_population: int = 15
    generalization_trials: int = 50
    generalization_seeds: tuple[Seed, ...] = (11, 15)
    behaviour_populations: tuple[int, ...] = (15, 10)
    behaviour_trials: int = 10
    encounter_population: int = 15
    encounter_trials: int = 50
    encounter_arena_side_m: float = 1.4
    envs: tuple[str, ...] = environments.PAPER  # or any registered (--layout FILE.json)
    algorithms: tuple[str, ...] = controllers.BUILT_IN  # plugins: list them here
    scaling_populations: tuple[int, ...] = (15, 150, 1500, 15000, 150000)
    scaling_trials: int = 2
    scaling_duration_s: float = 60.0
    scaling_algorithms: tuple[str, ...] = ("opiga", "crw")
    scaling_envs: tuple[str, ...] = ("rn", "urban")
    sensitivity_steps: int = 5
    sensitivity_trials: int = 20
    memory_budget_mb: float = 1024.0

    def __post_init__(self):
        super().__post_init__()
        for name in ("envs", "algorithms", "scaling_algorithms"):
            allowed = environments.names() if name == "envs" else controllers.names()
            bad = [v for v in getattr(self, name) if v not in allowed]
            if bad:
                raise ConfigError(f"sweep.{name}: unknown {bad[0]!r}; choose from {allowed}")
        for name in (
            "learning_population",
            "learning_trials",
            "comparison_trials",
            "generalization_population",
            "generalization_trials",
            "behaviour_trials",
            "encounter_population",
            "encounter_trials",
            "scaling_trials",
            "sensitivity_trials",
        ):
            if getattr(self, name) <= 0:
                raise ConfigError(f"sweep.{name} must be positive, got {getattr(self, name)!r}")
        for name in ("comparison_populations", "behaviour_populations", "scaling_populations"):
            if any(v <= 0 for v in getattr(self, name)):
                raise ConfigError(f"sweep.{name} must be positive integers")
        if any(v <= 0 for v in self.learning_times_s):
            raise ConfigError("sweep.learning_times_s must be positive")
        if len(self.generalization_seeds) != 2:
            raise ConfigError("sweep.generalization_seeds must be two layout seeds")
        if any(e not in environments.PAPER for e in self.scaling_envs):
            # A layout file has one size: the scaling study grows generated arenas.
            raise ConfigError(f"sweep.scaling_envs: choose from {environments.PAPER}")
        if self.sensitivity_steps < 2:
            raise ConfigError(f"sweep.sensitivity_steps must be >= 2, got {self.sensitivity_steps}")
        if self.scaling_duration_s <= 0:
            raise ConfigError("sweep.scaling_duration_s must be positive")
        for name in ("encounter_arena_side_m", "memory_budget_mb"):
            if getattr(self, name) <= 0:
                raise ConfigError(f"sweep.{name} must be positive, got {getattr(self, name)!r}")


@dataclass(frozen=True)
class Cell:
    """One grid point."""

    experiment: str
    algorithm: str
    env: str
    population: int
    learning_time_s: float
    env_seed: int
    arena_side_m: float
    n_trials: int
    phase: str = "main"
    start_from_phase: str | None = None  # phase whose end states this cell starts from
    layout_scale: float = 1.0  # lengths x this, object counts x its square (scaling)
    duration_s: float | None = None  # None: the base config's
    recognition_per_s: float | None = None  # None: the base config's robot.recognition_per_s


@dataclass(frozen=True)
class Experiment:
    name: str
    paper: str
    description: str
    cells: tuple[Cell, ...] = field(default_factory=tuple)


PRESETS = ("paper", "quick")
# The regime each preset runs in unless --regime says otherwise (opiga_ti.regimes): the
# paper preset reproduces the paper's regime; the quick preset is a smoke test of the model.
PRESET_REGIME = {"paper": "paper", "quick": "ideal"}
PAPER_EXPERIMENTS = ("learning-time", "comparison", "generalization", "behaviour", "encounters")
EXPERIMENTS = (*PAPER_EXPERIMENTS, "scaling", "sensitivity")
_DESCRIPTIONS = {
    "learning-time": ("Tables 2-4", "OPI-GA learning-time sweep per environment"),
    "comparison": ("Figs. 3-5", "all algorithms x environments x populations"),
    "generalization": ("Figs. 6-8", "seed-11 layout, then seed 15 from its end states"),
    "behaviour": ("Figs. 2, 9, 10", "OPI-GA generation logs, Urban, 15 and 10 robots"),
    "encounters": ("Figs. 11-13", "OPI-GA encounters, RN, 15 robots, 1.4 m arena"),
    "scaling": ("beyond paper", "15 to 150 000 robots at the paper's densities"),
    "sensitivity": ("beyond paper", "comparison grid at recognition rates from always down"),
}


def scaled_layout(spec, k: float):
    """A LayoutSpec k times larger: lengths x k, object and cluster counts x k^2, the
    city zoomed (streets and nest clearance x k); robot-sized lengths unchanged."""
    import dataclasses

    if k == 1.0:
        return spec
    return dataclasses.replace(
        spec,
        side_m=spec.side_m * k,
        n_objects=int(round(spec.n_objects * k * k)),
        n_clusters=int(round(spec.n_clusters * k * k)),
        street_width_m=spec.street_width_m * k,
        nest_clear_m=spec.nest_clear_m * k,
    )


def sensitivity_rates(lowest: float, steps: int) -> list[float]:
    """`steps` recognition rates (per s) evenly spaced in log from 1 down to `lowest`.

    Raises:
        ConfigError: `lowest` is 1 (nothing to vary) or 0 (no log spacing).
    """
    if not 0 < lowest < 1:
        raise ConfigError(
            "the sensitivity experiment varies robot.recognition_per_s from 1 down to the "
            f"config's value, which must lie in (0, 1), got {lowest!r}; use --regime paper"
        )
    return [float(lowest ** (k / (steps - 1))) for k in range(steps)]


def preset(name: str) -> tuple[SimConfig, SweepConfig]:
    """Base simulation config and grid sizes of a preset."""
    if name == "paper":
        return SimConfig(), SweepConfig()
    if name == "quick":
        return SimConfig(duration_s=60.0), SweepConfig(
            learning_times_s=(20, 50, 80, 110),
            learning_trials=3,
            comparison_trials=3,
            generalization_trials=3,
            behaviour_trials=2,
            encounter_trials=3,
            scaling_populations=(15, 150, 1500),
            scaling_duration_s=10.0,
        )
    raise ConfigError(f"unknown preset {name!r}; choose one of {', '.join(PRESETS)}")


def build(name: str, base: SimConfig, sweep: SweepConfig) -> Experiment:
    """The cells of one named experiment."""
    if name not in EXPERIMENTS:
        raise ConfigError(f"unknown experiment {name!r}; see --list ({', '.join(EXPERIMENTS)})")
    side = base.layout.side_m
    seed = base.env_seed
    lt = {
        env: base.opiga.learning_time_s or environments.get(env).learning_time_s
        for env in sweep.envs
    }
    cells = []
    # The comparison grid: every algorithm x population x environment.
    grid = [
        (alg, n, env)
        for alg in sweep.algorithms
        for n in sweep.comparison_populations
        for env in sweep.envs
    ]
    if name == "learning-time":
        for env in sweep.envs:
            for t in sweep.learning_times_s:
                cells.append(
                    Cell(
                        name,
                        "opiga",
                        env,
                        sweep.learning_population,
                        float(t),
                        seed,
                        side,
                        sweep.learning_trials,
                    )
                )
    elif name == "comparison":
        for alg, n, env in grid:
            cells.append(Cell(name, alg, env, n, lt[env], seed, side, sweep.comparison_trials))
    elif name == "generalization":
        first, second = sweep.generalization_seeds
        for alg in sweep.algorithms:
            for env in sweep.envs:
                for k, s in enumerate((first, second)):
                    cells.append(
                        Cell(
                            name,
                            alg,
                            env,
                            sweep.generalization_population,
                            lt[env],
                            s,
                            side,
                            sweep.generalization_trials,
                            phase=f"seed{s}",
                            start_from_phase=f"seed{first}" if k else None,
                        )
                    )
    elif name == "behaviour":
        for n in sweep.behaviour_populations:
            cells.append(
                Cell(
                    name,
                    "opiga",
                    "urban",
                    n,
                    lt.get("urban", environments.get("urban").learning_time_s),
                    seed,
                    side,
                    sweep.behaviour_trials,
                )
            )
    elif name == "encounters":
        cells.append(
            Cell(
                name,
                "opiga",
                "rn",
                sweep.encounter_population,
                lt.get("rn", environments.get("rn").learning_time_s),
                seed,
                sweep.encounter_arena_side_m,
                sweep.encounter_trials,
            )
        )
    elif name == "scaling":
        for alg in sweep.scaling_algorithms:
            for n in sweep.scaling_populations:
                k = (n / 15) ** 0.5  # side x k keeps 15 robots and 20 objects per 4 m^2
                for env in sweep.scaling_envs:
                    cells.append(
                        Cell(
                            name,
                            alg,
                            env,
                            n,
                            lt[env] if env in lt else environments.get(env).learning_time_s,
                            seed,
                            side * k,
                            sweep.scaling_trials,
                            layout_scale=k,
                            duration_s=sweep.scaling_duration_s,
                        )
                    )
    elif name == "sensitivity":
        for rate in sensitivity_rates(base.robot.recognition_per_s, sweep.sensitivity_steps):
            for alg, n, env in grid:
                trials = sweep.sensitivity_trials
                cell = Cell(name, alg, env, n, lt[env], seed, side, trials, recognition_per_s=rate)
                cells.append(cell)
    paper, description = _DESCRIPTIONS[name]
    return Experiment(name, paper, description, tuple(cells))
