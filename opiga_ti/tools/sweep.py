"""`python -m opiga_ti.sweep`: every experiment of the paper from one command, resumable.

Each experiment's trials run in chunks (cells sharing algorithm, population,
arena and phase batch into one world; a memory budget splits larger ones).
Every finished chunk is written atomically under `<out>/<experiment>/chunks/`;
running the same command again skips finished chunks, so an interrupted sweep
ends with tables identical to an uninterrupted one. The experiment's tables
(`trials.parquet`, `generations.parquet`, `trace.parquet`) are rebuilt from
the chunks at its end, in grid order.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from pathlib import Path

import pandas as pd

from .. import kernels
from ..config.regimes import REGIMES, check_regime, in_regime, load_profile
from ..config.sim import SimConfig, merge
from ..controllers import load_plugins
from ..core.cli import (
    add_arch_option,
    add_profile_option,
    add_progress_option,
    check_arch,
    check_output,
    fail,
    make_parser,
    run_cli,
)
from ..core.errors import ConfigError
from ..core.values import read_toml
from ..experiments.chunks import (
    plan_chunks,
)
from ..experiments.spec import (
    GRID_SET_KEYS,
    PRESET_REGIME,
    PRESETS,
    SweepConfig,
    build,
    default_experiments,
    experiment_names,
    preset,
)
from ..world.environments import environment_from_file
from .cli import add_extension_options, load_extensions
from .sweep_experiment import Execution, run_experiment


def apply_config(data: dict, base: SimConfig, sweep: SweepConfig):
    """Apply a config file's tables (a dict, as read from TOML): top-level keys and tables
    override SimConfig, `[sweep]` the grids.

    Raises:
        ConfigError: an unknown key, a bad value, or a key the grids set per cell
            (`GRID_SET_KEYS`).
    """
    data = dict(data)
    for key, reason in GRID_SET_KEYS.items():
        if key in data:
            raise ConfigError(f"config key {key!r} is not used by a sweep: {reason}")
    sweep_part = data.pop("sweep", {})
    return merge(base, data), merge(sweep, sweep_part, prefix="sweep.")


def build_parser():
    """The argument parser of `python -m opiga_ti.sweep` (docs/cli.md lists its flags)."""
    p = make_parser(
        "python -m opiga_ti.sweep",
        "Run the paper's experiments (default: its five, preset 'paper'), or others named.",
    )
    p.add_argument(
        "--experiment",
        action="append",
        metavar="NAME",
        help="run this experiment (repeatable; default: the paper's five); see --list",
    )
    p.add_argument(
        "--preset",
        default="paper",
        choices=PRESETS,
        help="grid sizes: the paper's, or 2-3 short trials per cell",
    )
    p.add_argument(
        "--regime",
        choices=REGIMES,
        help="compass headings and the calibrated detection knob, or the model as built "
        "(default: paper for the paper preset, ideal for quick)",
    )
    add_profile_option(p)
    p.add_argument(
        "--trials", type=int, metavar="N", help="trials per grid cell, for every experiment"
    )
    p.add_argument(
        "--seed",
        type=int,
        metavar="S",
        help="root seed, 0 .. 2^32 - 1 (default: the config file's, else 0)",
    )
    p.add_argument("--out", metavar="DIR", help="output folder (default: runs/<preset>)")
    p.add_argument(
        "--config", metavar="FILE.toml", help="override any config field and the [sweep] grids"
    )
    add_arch_option(p)
    add_extension_options(p)
    p.add_argument(
        "--list",
        action="store_true",
        help="list the experiments, their cells and trials (as --config and --trials set "
        "them) and exit",
    )
    p.add_argument(
        "--force", action="store_true", help="replace results of another config in --out"
    )
    p.add_argument(
        "--trace-every",
        type=int,
        default=0,
        metavar="K",
        help="also write trace.parquet, every K steps (0: no trace)",
    )
    p.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="run the chunks on a Dask cluster of N worker processes on this machine",
    )
    p.add_argument("--scheduler", metavar="ADDRESS", help="run the chunks on this Dask scheduler")
    p.add_argument(
        "--shard", metavar="I/N", help="run only every N-th chunk, from the I-th (a job array)"
    )
    p.add_argument("--merge", action="store_true", help="only assemble the chunks the shards wrote")
    p.add_argument("--no-figures", action="store_true", help="skip figures and report")
    add_progress_option(p)
    return p


def parse_args(argv):
    return build_parser().parse_args(argv)


def configure(preset_name="paper", regime=None, profile=None, config=None, seed=None,
              trials=None, envs=None):  # fmt: skip
    """(base config, grid sizes, regime, profile values) of a sweep: the preset, its regime
    (or `regime`), a config file (path) or dict of overrides, then `seed` and `trials`,
    which win over the file; `envs` (layout files' environments) replace the grids'."""
    base, sweep = preset(preset_name)
    if envs:  # the grids run over the layout files; [sweep] envs may still say otherwise
        sweep = dataclasses.replace(sweep, envs=tuple(envs))
    regime = check_regime(regime or PRESET_REGIME[preset_name])
    profile_values = load_profile(profile) if regime == "paper" else None
    base = in_regime(base, regime, profile)
    if config is not None:  # after the regime: a config file can still set any knob
        data = config if isinstance(config, dict) else read_toml(config, "config file")
        base, sweep = apply_config(data, base, sweep)
    if seed is not None:
        base = base.replace(seed=seed)
    if trials is not None:
        if isinstance(trials, bool) or not isinstance(trials, int) or trials <= 0:
            raise ConfigError(f"--trials must be positive, got {trials}")
        names = [f.name for f in dataclasses.fields(sweep) if f.name.endswith("_trials")]
        sweep = dataclasses.replace(sweep, **dict.fromkeys(names, trials))
    return base, sweep, regime, profile_values


def run(experiments=None, preset="paper", out=None, client=None, config=None, *,
        regime=None, profile=None, seed=None, trials=None, arch="cpu", trace_every=0,
        shard=None, merge=False, force=False, progress=False, figures=False,
        plugins=(), layouts=()):  # fmt: skip
    """Run (or resume) experiments; the Python API the CLI uses.

    Args:
        experiments: names (default: the paper's five).
        preset: "paper" or "quick" (as `--preset`).
        out: run folder; None writes nothing (a temporary folder, removed at the end).
        client: a `distributed.Client`: chunks run as Dask tasks on its cluster.
        config: a TOML path or a dict of overrides (`{"duration_s": 60, "sweep": {...}}`),
            as `--config`.
        regime: "paper" or "ideal" (as `--regime`; None: the preset's).
        profile: a paper-regime profile file (as `--profile`; None: the shipped one).
        seed: the base seed of every trial (as `--seed`).
        trials: trials per grid cell, overriding the preset's (as `--trials`).
        arch: Taichi backend ("cpu", "cuda", "vulkan").
        trace_every: steps between trace frames (0: no trace.parquet).
        shard: (I, N): only every N-th chunk, from the I-th; `merge`: only assemble.
        force: replace results of a different configuration in `out`.
        progress: show a tqdm bar (on stderr) over the robot-steps of every chunk, and one
            over the figures if `figures`.
        figures: also write the figures and ``report.md`` (as ``python -m opiga_ti.figures``).
        plugins: plugin specs, modules or ``.py`` files (as `--plugin`).
        layouts: layout files run as environments (as `--layout`).
    Returns:
        experiment name -> its trials table (only complete experiments).
    """
    import tempfile

    plugins = load_plugins(plugins)
    layout_envs = [environment_from_file(f).name for f in layouts]
    base, sweep, regime, profile_values = configure(
        preset, regime, profile, config, seed, trials, layout_envs
    )
    names = _experiment_names(experiments)
    if trace_every < 0:
        raise ConfigError(f"--trace-every must be >= 0, got {trace_every}")
    scratch = tempfile.TemporaryDirectory(prefix="opiga-run-") if out is None else None
    root = Path(scratch.name if scratch else out)
    ex = Execution(arch, trace_every, client, shard, merge, tuple(plugins),
                   tuple(str(Path(f).resolve()) for f in layouts))  # fmt: skip
    if client is None:
        kernels.init(arch)
    from tqdm import tqdm

    plans = {
        n: plan_chunks(
            build(n, base, sweep, (root, arch)).cells,
            base,
            sweep.memory_budget_mb,
            sweep.chunk_trials,
        )
        for n in names
    }
    total = sum(c.robot_steps for chunks in plans.values() for c in chunks)
    labels = {"preset": preset, "regime": regime, "profile": profile_values,
              "plugins": list(ex.plugins), "layout_files": list(ex.layout_files)}  # fmt: skip
    try:
        with tqdm(total=total, unit="robot-step", unit_scale=True, disable=not progress,
                  desc="sweep", dynamic_ncols=True) as bar:  # fmt: skip
            for name in names:
                run_experiment(name, base, sweep, root, ex, force, bar, labels)
        if figures:
            from ..figures.build import build_all

            build_all(root, progress=progress)
        return _complete_tables(root, names)
    finally:
        if scratch is not None:
            scratch.cleanup()


def _experiment_names(experiments) -> list[str]:
    """The named experiments (default: the paper's five); ConfigError for an unknown one."""
    names = list(experiments or default_experiments())
    for name in names:
        if name not in experiment_names():
            raise ConfigError(
                f"unknown experiment {name!r}; choose from {', '.join(experiment_names())}"
            )
    return names


def _complete_tables(root: Path, names) -> dict[str, pd.DataFrame]:
    """Experiment name -> its trials table, for the complete experiments of `root`."""
    tables = {}
    for name in names:
        path = root / name / "trials.parquet"
        manifest = json.loads((root / name / "manifest.json").read_text())
        if manifest.get("status") == "complete" and path.is_file():
            tables[name] = pd.read_parquet(path)
    return tables


def _shard(text: str | None) -> tuple[int, int] | None:
    if text is None:
        return None
    try:
        i, n = (int(v) for v in text.split("/"))
    except ValueError:
        fail(f"--shard must be I/N with integers, got {text!r}")
    if not (n >= 1 and 0 <= i < n):
        fail(f"--shard I/N needs 0 <= I < N, got {text!r}")
    return i, n


def main(argv=None) -> int:
    args = parse_args(argv)
    plugins, layout_envs = load_extensions(args)  # before any config: sections and names
    # The sweep as configured: --list shows the cells and trials that --config and --trials
    # make, and a bad file or count is refused before any work.
    base, sweep, _, _ = configure(args.preset, args.regime, args.profile, args.config,
                                  args.seed, args.trials, layout_envs)  # fmt: skip
    if args.list:
        for name in experiment_names():
            try:
                exp = build(name, base, sweep)
            except ConfigError as exc:  # an experiment this regime cannot run
                print(f"{name:<15} ({exc})")
                continue
            trials = sum(c.n_trials for c in exp.cells)
            cells = f"{len(exp.cells):>3} {'cell ' if len(exp.cells) == 1 else 'cells'}"
            print(f"{name:<15} {exp.paper:<15} {cells} {trials:>5} trials  {exp.description}")
        return 0
    check_arch(args.arch)
    shard = _shard(args.shard)
    if args.workers is not None and args.workers <= 0:
        fail(f"--workers must be a positive integer, got {args.workers}")
    if args.workers is not None and args.scheduler:
        fail("give --workers (a cluster on this machine) or --scheduler, not both")
    if shard and args.merge:
        fail("--merge assembles every shard's chunks: give it without --shard")
    out = check_output(args.out or f"runs/{args.preset}", folder=True)
    client = None
    if args.workers is not None or args.scheduler:
        from ..experiments.distributed import open_client

        client = open_client(args.workers, args.scheduler)
        print(f"Dask dashboard: {client.dashboard_link}", file=sys.stderr)
    t0 = time.perf_counter()
    try:
        run(args.experiment, args.preset, out, client, args.config, regime=args.regime,
            profile=args.profile, seed=args.seed, trials=args.trials, arch=args.arch,
            trace_every=args.trace_every, shard=shard, merge=args.merge, force=args.force,
            progress=not args.no_progress, figures=not args.no_figures and shard is None,
            plugins=args.plugin, layouts=args.layout)  # fmt: skip
    finally:
        if client is not None:
            cluster = client.cluster
            client.close()
            if cluster is not None:
                cluster.close()
    names = args.experiment or list(default_experiments())
    done = "shard {}/{} of ".format(*shard) if shard else ""
    print(f"{done}{len(names)} experiment(s) in {time.perf_counter() - t0:.1f} s -> {out}")
    return 0


if __name__ == "__main__":
    sys.exit(run_cli(main))
