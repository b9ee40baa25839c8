"""The built-in experiments (opiga_ti.experiments.spec' table): each one's grid of cells, its
figures and the paper's claims it tests, registered on import."""

from __future__ import annotations

from ..analysis import paper
from .spec import Cell, ExperimentSpec, Grid, register_experiment, sensitivity_values


def _learning_time_cells(g: Grid) -> list[Cell]:
    s = g.sweep
    return [
        g.cell(
            "learning-time",
            "opiga",
            env,
            s.learning_population,
            s.learning_trials,
            learning_time_s=float(t),
        )  # fmt: skip
        for env in s.envs
        for t in s.learning_times_s
    ]


def _comparison_cells(g: Grid) -> list[Cell]:
    trials = g.sweep.comparison_trials
    return [g.cell("comparison", a, e, n, trials) for a, n, e in g.comparison_grid()]


def _generalization_cells(g: Grid) -> list[Cell]:
    s = g.sweep
    first, second = s.generalization_seeds
    n, trials = s.generalization_population, s.generalization_trials
    return [
        g.cell(
            "generalization",
            alg,
            env,
            n,
            trials,
            env_seed=seed,
            phase=f"seed{seed}",
            start_from_phase=f"seed{first}" if k else None,
        )  # fmt: skip
        for alg in s.algorithms
        for env in s.envs
        for k, seed in enumerate((first, second))
    ]


def _behaviour_cells(g: Grid) -> list[Cell]:
    s = g.sweep
    return [g.cell("behaviour", "opiga", "urban", n, s.behaviour_trials)
            for n in s.behaviour_populations]  # fmt: skip


def _encounter_cells(g: Grid) -> list[Cell]:
    s = g.sweep
    return [
        g.cell(
            "encounters",
            "opiga",
            "rn",
            s.encounter_population,
            s.encounter_trials,
            arena_side_m=s.encounter_arena_side_m,
        )  # fmt: skip
    ]


def scaling_nests_per_side(side_m: float) -> int:
    """Nests per side that keep one nest per 4 m^2 (the paper's arena) as the arena grows."""
    return max(1, round(side_m / 2.0))


def _scaling_cells(g: Grid) -> list[Cell]:
    s, side = g.sweep, g.base.layout.side_m
    cells = []
    for alg in s.scaling_algorithms:
        for n in s.scaling_populations:
            k = (n / 15) ** 0.5  # side x k keeps 15 robots and 20 objects per 4 m^2
            # One nest when the density rule gives one: the same cell, run once.
            per_side = {scaling_nests_per_side(side * k) if v == "density" else 1
                        for v in s.scaling_nests}  # fmt: skip
            for m in sorted(per_side):
                for env in s.scaling_envs:
                    cells.append(
                        g.cell(
                            "scaling",
                            alg,
                            env,
                            n,
                            s.scaling_trials,
                            arena_side_m=side * k,
                            layout_scale=k,
                            duration_s=s.scaling_duration_s,
                            settings=(("layout.nests_per_side", m),),
                        )  # fmt: skip
                    )
    return cells


def _traffic_cells(g: Grid) -> list[Cell]:
    s = g.sweep
    return [
        g.cell("traffic", alg, "urban", s.traffic_population, s.traffic_trials,
               settings=(("layout.cars", int(cars)),))
        for alg in s.algorithms
        for cars in s.traffic_cars
    ]  # fmt: skip


def _fitness_cells(g: Grid) -> list[Cell]:
    s = g.sweep
    return [
        g.cell("fitness", "opiga", env, n, s.fitness_trials, settings=(("opiga.fitness", mode),))
        for mode in ("individual", "collective")
        for env in s.envs
        for n in s.fitness_populations
    ]


def _sensitivity_cells(g: Grid) -> list[Cell]:
    s = g.sweep
    return [
        g.cell("sensitivity", a, e, n, s.sensitivity_trials, recognition=value)
        for value in sensitivity_values(g.base, s.sensitivity_steps)
        for a, n, e in g.comparison_grid()
    ]


def _model_family_cells(g: Grid) -> list[Cell]:
    from .model_family import cells  # it calibrates; imported only when built

    return cells(g)


_PF = "opiga_ti.figures.paper"
_GROWTH = "opiga_ti.figures.build"
_FUTURE = "opiga_ti.figures.future_work"
for _spec in (
    ExperimentSpec(
        "learning-time", "Tables 2-4", "OPI-GA learning-time sweep per environment",
        _learning_time_cells,
        figures=(("fig_t2-4_learning_time.png", f"{_PF}:fig_learning"),),
        claims=tuple((f"{t} learning time: {s:g} s has the best mean", paper.learning_claim(e))
                     for e, t, s in (("rn", "RN", 20), ("pl", "PL", 30), ("urban", "Urban", 50))),
    ),
    ExperimentSpec(
        "comparison", "Figs. 3-5", "all algorithms x environments x populations",
        _comparison_cells,
        figures=(("per env", f"{_PF}:fig_comparison"),),
        claims=paper.COMPARISON_CLAIMS,
    ),
    ExperimentSpec(
        "generalization", "Figs. 6-8", "seed-11 layout, then seed 15 from its end states",
        _generalization_cells,
        figures=(("per env", f"{_PF}:fig_generalization"),),
        claims=paper.GENERALIZATION_CLAIMS,
    ),
    ExperimentSpec(
        "behaviour", "Figs. 2, 9, 10", "OPI-GA generation logs, Urban, 15 and 10 robots",
        _behaviour_cells,
        figures=(("fig02_genes.png", f"{_PF}:fig_genes"),
                 ("fig09_behaviour.png", f"{_PF}:fig_behaviour"),
                 ("fig10_encounters_paths.png", f"{_PF}:fig_paths")),
        claims=paper.BEHAVIOUR_CLAIMS,
    ),
    ExperimentSpec(
        "encounters", "Figs. 11-13", "OPI-GA encounters, RN, 15 robots, 1.4 m arena",
        _encounter_cells,
        figures=(("fig11_encounters_good.png", f"{_PF}:fig_encounter_stats"),
                 ("fig12_collections_good.png", f"{_PF}:fig_collections"),
                 ("fig13_good_bad.png", f"{_PF}:fig_good_bad")),
        claims=paper.ENCOUNTER_CLAIMS,
    ),
    ExperimentSpec(
        "scaling", "beyond paper", "15 to 150 000 robots at the paper's densities",
        _scaling_cells, figures=(("fig_scaling.png", f"{_GROWTH}:fig_scaling"),), default=False,
    ),
    ExperimentSpec(
        "sensitivity", "beyond paper", "comparison grid at recognition rates from always down",
        _sensitivity_cells, figures=(("fig_sensitivity.png", f"{_GROWTH}:fig_sensitivity"),),
        default=False,
    ),
    ExperimentSpec(
        "traffic", "future work", "every algorithm in Urban with 0 / 5 / 10 / 20 cars",
        _traffic_cells, figures=(("fig_traffic.png", f"{_FUTURE}:fig_traffic"),),
        report=f"{_FUTURE}:traffic_section", default=False,
    ),
    ExperimentSpec(
        "fitness", "future work", "OPI-GA individual vs collective fitness",
        _fitness_cells, figures=(("fig_fitness.png", f"{_FUTURE}:fig_fitness"),),
        report=f"{_FUTURE}:fitness_section", default=False,
    ),
    ExperimentSpec(
        "model-family", "beyond paper", "the claims in every reading of the paper, recalibrated",
        _model_family_cells,
        figures=(("fig_model_family.png", "opiga_ti.experiments.model_family:fig_model_family"),),
        report="opiga_ti.experiments.model_family:report_section", report_run=True, default=False,
    ),
):  # fmt: skip
    register_experiment(_spec)
