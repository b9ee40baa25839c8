"""Tests of the figures and report module on synthetic run directories (no simulation)."""

import json
import shutil

import matplotlib.image as mpimg
import numpy as np
import pandas as pd
import pytest
from scipy import stats

from opiga_ti.analysis.claims import all_claims
from opiga_ti.analysis.paper import AGREES, DISAGREES, NOT_TESTED, agreement
from opiga_ti.analysis.stats import learning_time_table
from opiga_ti.controllers import BUILT_IN
from opiga_ti.core.cli import run_cli
from opiga_ti.experiments.spec import default_experiments
from opiga_ti.figures.build import build_all, main
from opiga_ti.world import environments
from opiga_ti.world.environments import generate_layout

EXPERIMENTS = default_experiments()  # the paper's five
ALGORITHMS = BUILT_IN
ENV_LT = {e: environments.get(e).learning_time_s for e in environments.PAPER}
DURATION_S = 120.0
FIGURES = [
    "fig01_layouts.png",
    "fig02_genes.png",
    "fig03_rn.png",
    "fig04_pl.png",
    "fig05_urban.png",
    "fig06_generalization_rn.png",
    "fig07_generalization_pl.png",
    "fig08_generalization_urban.png",
    "fig09_behaviour.png",
    "fig10_encounters_paths.png",
    "fig11_encounters_good.png",
    "fig12_collections_good.png",
    "fig13_good_bad.png",
    "fig_t2-4_learning_time.png",
]


def _cells(experiment):
    """(phase, env, env_seed, algorithm, population, learning_time_s, arena_side_m) per cell."""
    if experiment == "learning-time":
        return [("main", e, 11, "opiga", 10, lt, 2.0) for e in ENV_LT for lt in (20.0, 30.0, 50.0)]
    if experiment == "comparison":
        return [
            ("main", e, 11, a, n, lt, 2.0)
            for e, lt in ENV_LT.items()
            for a in ALGORITHMS
            for n in (5, 10, 15)
        ]
    if experiment == "generalization":
        return [
            (f"seed{s}", e, s, a, 15, lt, 2.0)
            for s in (11, 15)
            for e, lt in ENV_LT.items()
            for a in ALGORITHMS
        ]
    if experiment == "behaviour":
        return [("main", "urban", 11, "opiga", n, 50.0, 2.0) for n in (15, 10)]
    return [("main", "rn", 11, "opiga", 15, 20.0, 1.4)]


def _generations(rng, key, trial, seed, robots, lt, side):
    phase, env, env_seed, _alg, _n, _lt, _side = key
    ends = list(np.arange(lt, DURATION_S, lt)) + [DURATION_S]
    rows = []
    for r in range(robots):
        genes = rng.uniform([0, 0, 0, 0], [10, 30, 5, 5])
        collected = 0
        for g, t in enumerate(ends):
            genes = np.clip(genes + rng.normal(0, [1, 3, 0.5, 0.5]), 0, [10, 30, 5, 5])
            pmf = rng.dirichlet([1, 1, 1])
            c_g = int(rng.poisson(1.0))
            collected += c_g
            enc = int(rng.poisson(20))
            rows.append(
                dict(
                    phase=phase,
                    env=env,
                    env_seed=env_seed,
                    algorithm="opiga",
                    population=robots,
                    learning_time_s=lt,
                    trial=trial,
                    seed=seed,
                    robot=r,
                    generation=g,
                    time_s=float(t),
                    complete=bool(np.isclose(t % lt, 0)),
                    gene_speed=genes[0],
                    gene_reward=genes[1],
                    gene_penalty=genes[2],
                    gene_threshold=genes[3],
                    fitness=float(c_g) + rng.random(),
                    c_g=c_g,
                    e_g=int(rng.poisson(5)),
                    encounters=enc,
                    encounters_fitter=int(rng.binomial(enc, 0.3)),
                    mate=int(rng.integers(-1, robots)),
                    pmf_forward=pmf[0],
                    pmf_circular=pmf[1],
                    pmf_correlated=pmf[2],
                    strategy=int(np.argmax(pmf)),
                    energy=rng.uniform(0, 30),
                    x=rng.uniform(0.1, side - 0.1),
                    y=rng.uniform(0.1, side - 0.1),
                    collected=collected,
                )
            )
    return rows


def make_run(root, n_trials=4, seed=0):
    """A synthetic RUN_DIR with every experiment, the sweep's schema and complete manifests."""
    rng = np.random.default_rng(seed)
    for exp in EXPERIMENTS:
        folder = root / exp
        (folder / "layouts").mkdir(parents=True)
        trials, gens = [], []
        for key in _cells(exp):
            phase, env, env_seed, alg, n, lt, side = key
            objects = 31 if env == "pl" else 20
            for trial in range(n_trials):
                s = int(rng.integers(2**32))
                collected = int(rng.integers(objects - 3, objects + 1))
                half = float(rng.uniform(5, 40)) if rng.random() > 0.1 else np.nan
                by10 = int(rng.integers(0, objects // 2))
                trials.append(
                    dict(
                        experiment=exp,
                        phase=phase,
                        trial=trial,
                        seed=s,
                        env=env,
                        env_seed=env_seed,
                        algorithm=alg,
                        population=n,
                        learning_time_s=lt,
                        arena_side_m=side,
                        duration_s=DURATION_S,
                        collected=collected,
                        pickups=collected,
                        collisions=int(rng.integers(0, 500)),
                        encounters=int(rng.integers(0, 900)),
                        carrying_at_end=0,
                        objects_taken=collected,
                        objects=objects,
                        collected_by_10s=by10,
                        collected_by_30s=max(by10, collected - 2),
                        collected_by_60s=collected,
                        time_to_half_s=half,
                    )  # fmt: skip
                )
                if alg == "opiga":
                    gens += _generations(rng, key, trial, s, n, lt, side)
            generate_layout(env, env_seed).save(folder / "layouts" / f"{env}-{env_seed}.json")
        pd.DataFrame(trials).to_parquet(folder / "trials.parquet")
        g = pd.DataFrame(gens).assign(experiment=exp)
        g.to_parquet(folder / "generations.parquet")
        manifest = {
            "experiment": exp,
            "paper": "synthetic",
            "status": "complete",
            "git_revision": "abc1234",
            "trials": len(trials),
            "rows": {"trials": len(trials), "generations": len(g)},
            "resolved_config": {"sim": {"duration_s": DURATION_S}, "sweep": {}},
        }
        (folder / "manifest.json").write_text(json.dumps(manifest))
    return root


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    root = make_run(tmp_path_factory.mktemp("run"))
    return root, build_all(root)


@pytest.mark.slow
def test_build_all_writes_every_figure_and_report(built):
    root, result = built
    assert result["skipped"] == {}
    report = (root / "report.md").read_text()
    for name in FIGURES:
        path = root / "figures" / name
        assert path.is_file(), name
        assert 5_000 < path.stat().st_size < 400_000, (name, path.stat().st_size)
        img = mpimg.imread(path)
        assert img.ndim == 3 and min(img.shape[:2]) > 200
        assert img.std() > 0.01, f"{name} looks blank"
        assert f"](figures/{name})" in report, name
    for env in ("rn", "pl", "urban"):
        table = pd.read_csv(root / "figures" / "tables" / f"learning_time_{env}.csv")
        assert table["learning_time_s"].tolist() == [20.0, 30.0, 50.0]
        assert table["best"].sum() == 1
    assert "Agreement with the paper" in report and "Saturation" in report
    agree = pd.read_csv(root / "figures" / "tables" / "agreement.csv")
    assert agree.columns.tolist()[:4] == ["claim", "metric", "verdict", "evidence"]
    assert {"effect", "lo", "hi", "holds"} <= set(agree.columns)
    # the behaviour and encounters claims read the generations tables
    tested = agree[agree["claim"].str.match("Behaviour|Encounters")]
    assert len(tested) == 6 and NOT_TESTED not in set(tested["verdict"])
    assert "abc1234" in report  # git revision from the manifests


@pytest.mark.slow
def test_report_transcribes_paper_tables(built):
    root, _ = built
    text = (root / "figures" / "tables" / "learning_time_pl.md").read_text()
    row = next(line for line in text.splitlines() if line.startswith("| 30 |"))
    assert row.rstrip().endswith("| 2.33 | 1.605 | - |")  # paper Table 3, the selected 30 s
    row = next(line for line in text.splitlines() if line.startswith("| 90 |"))
    assert row.rstrip().endswith("| 1.20 | 1.126 | 0.003 |")


def _lt_frame(values_by_lt, env="rn"):
    rows = [
        dict(
            env=env,
            algorithm="opiga",
            learning_time_s=lt,
            collected=v,
            duration_s=600.0,
            time_to_half_s=10.0 + v,
        )  # fmt: skip
        for lt, vals in values_by_lt.items()
        for v in vals
    ]
    return pd.DataFrame(rows)


def test_learning_time_table_matches_scipy():
    samples = {20.0: [1, 2, 3, 4], 50.0: [5, 6, 7, 9], 80.0: [2, 2, 3, 3]}
    df = pd.concat(
        [
            _lt_frame(samples),
            _lt_frame({20.0: [20, 20]}, env="pl"),  # other env: ignored
            _lt_frame({20.0: [30, 30]}).assign(algorithm="crw"),  # other algorithm: ignored
        ]
    )
    table = learning_time_table(df, "rn")
    assert table.columns.tolist() == [
        "learning_time_s", "n", "mean", "std", "p_value", "best", "mean_time_to_half_s",
    ]  # fmt: skip
    assert table["learning_time_s"].tolist() == [20.0, 50.0, 80.0]
    assert table["best"].tolist() == [False, True, False]
    assert table["n"].tolist() == [4, 4, 4]
    assert np.isnan(table["p_value"][1])
    for i, lt in ((0, 20.0), (2, 80.0)):
        want = stats.ttest_ind(samples[lt], samples[50.0], equal_var=True).pvalue
        assert table["p_value"][i] == pytest.approx(want, rel=1e-12)
        assert table["std"][i] == pytest.approx(np.std(samples[lt], ddof=1))
    assert table["mean"][1] == pytest.approx(6.75)
    assert table["mean_time_to_half_s"][1] == pytest.approx(16.75)


def test_learning_time_table_ties_and_constant_samples():
    table = learning_time_table(_lt_frame({30.0: [5, 5, 5], 20.0: [5, 5, 5], 40.0: [4, 6]}), "rn")
    assert table["best"].tolist() == [True, False, False]  # tie of means -> the smaller time
    assert table["p_value"][1] == 1.0  # both constant and equal: scipy's NaN becomes 1
    assert any("constant" in note for note in table.attrs["notes"])


def _comparison(means, pops=(5, 10, 15), t_half=None, n=6):
    """RN comparison trials with exactly these per-algorithm means (spread -1, 0, +1)."""
    rows = []
    for alg, m in means.items():
        for pop in pops:
            for k in range(n):
                th = (t_half or {}).get(alg, 20.0) + (k % 3 - 1)
                rows.append(
                    dict(
                        env="rn",
                        env_seed=11,
                        algorithm=alg,
                        population=pop,
                        trial=k,
                        collected=m + (k % 3 - 1),
                        objects=20,
                        duration_s=600.0,
                        time_to_half_s=th,
                    )  # fmt: skip
                )
    return {"comparison": pd.DataFrame(rows)}


def _verdict(tables, claim_start, metric="collected"):
    a = agreement(tables, all_claims())
    row = a[a["claim"].str.startswith(claim_start) & (a["metric"] == metric)]
    assert len(row) == 1
    return row["verdict"].iloc[0], row["evidence"].iloc[0]


def test_agreement_levy_best_in_rn():
    base = {"opiga": 10.0, "crw": 11.0, "levy": 11.0, "las": 9.0, "scaam": 10.0}
    verdict, evidence = _verdict(_comparison({**base, "levy": 16.0}), "RN: Levy is the best")
    assert verdict == AGREES and "Levy 16." in evidence
    verdict, evidence = _verdict(_comparison({**base, "crw": 16.0}), "RN: Levy is the best")
    assert verdict == DISAGREES and "CRW" in evidence
    # time to half: lower is better, so the comparison is inverted
    tables = _comparison(base, t_half={"opiga": 30, "crw": 30, "levy": 12, "las": 30, "scaam": 30})
    assert _verdict(tables, "RN: Levy is the best", "time_to_half_s")[0] == AGREES
    tables = _comparison(base, t_half={"opiga": 30, "crw": 30, "levy": 50, "las": 30, "scaam": 30})
    assert _verdict(tables, "RN: Levy is the best", "time_to_half_s")[0] == DISAGREES


def test_agreement_opiga_worst_at_population_5():
    base = {"opiga": 10.0, "crw": 12.0, "levy": 12.0, "las": 12.0, "scaam": 12.0}
    assert _verdict(_comparison(base), "RN: OPI-GA is the worst")[0] == AGREES
    tables = _comparison({**base, "opiga": 15.0})
    assert _verdict(tables, "RN: OPI-GA is the worst")[0] == DISAGREES
    tied = _comparison(dict.fromkeys(ALGORITHMS, 20.0), n=3)
    tied["comparison"]["collected"] = 20.0  # saturated: every algorithm collects all 20
    verdict, evidence = _verdict(tied, "RN: OPI-GA is the worst")
    assert verdict == DISAGREES and "tied" in evidence


def test_agreement_without_data_is_not_tested():
    a = agreement({}, all_claims())
    assert len(a) == 36 and set(a["verdict"]) == {NOT_TESTED}  # 18 claims x 2 metrics
    assert set(a["holds"]) == {NOT_TESTED} and a[["effect", "lo", "hi"]].isna().all().all()
    assert set(a["metric"]) == {"collected", "time_to_half_s"}


@pytest.mark.slow
def test_partial_run_builds_and_names_missing(tmp_path, capsys):
    root = make_run(tmp_path / "run", n_trials=3)
    shutil.rmtree(root / "comparison")
    manifest = json.loads((root / "encounters" / "manifest.json").read_text())
    (root / "encounters" / "manifest.json").write_text(json.dumps({**manifest, "status": "run"}))
    assert run_cli(main, [str(root)]) == 0
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if "comparison" in line]
    assert len(lines) == 1 and "fig03_rn.png" in lines[0]
    assert any("encounters" in line and "not complete" in line for line in err.splitlines())
    report = (root / "report.md").read_text()
    assert "**comparison**" in report and "**encounters**" in report
    assert not (root / "figures" / "fig03_rn.png").exists()
    assert not (root / "figures" / "fig11_encounters_good.png").exists()
    assert (root / "figures" / "fig06_generalization_rn.png").is_file()
    assert "](figures/fig02_genes.png)" in report


@pytest.mark.parametrize("kind", ["missing", "empty"])
def test_bad_run_dir_is_one_line_error(tmp_path, capsys, kind):
    path = tmp_path / "nope"
    if kind == "empty":
        path.mkdir()
    assert run_cli(main, [str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and len(err.strip().splitlines()) == 1
    assert "Traceback" not in err


def test_a_plugin_given_to_the_figures_command_draws_its_figure(tmp_path, capsys):
    from opiga_ti.figures import registry

    plugin = tmp_path / "extra_figure.py"
    plugin.write_text(
        "from matplotlib.figure import Figure\n"
        "from opiga_ti.figures.registry import figure\n\n"
        "@figure('comparison', 'fig_extra.png')\n"
        "def fig_extra(data):\n"
        "    fig = Figure(figsize=(2, 2))\n"
        "    fig.subplots().bar([0], [len(data.trials['comparison'])])\n"
        "    return fig, 'An extra figure.'\n"
    )
    run = make_run(tmp_path / "run", n_trials=2)
    for folder in run.iterdir():  # only the comparison: the build draws little else
        if folder.name != "comparison":
            shutil.rmtree(folder)
    try:
        assert run_cli(main, [str(run), "--plugin", str(plugin), "--no-progress"]) == 0
        assert (run / "figures" / "fig_extra.png").is_file()
        assert "An extra figure." in (run / "report.md").read_text()
    finally:
        registry.FIGURES["comparison"] = [
            (f, fn) for f, fn in registry.FIGURES["comparison"] if f != "fig_extra.png"
        ]
    assert run_cli(main, [str(run), "--plugin", str(tmp_path / "none.py")]) == 2
    assert capsys.readouterr().err.strip().endswith("none.py not found")
