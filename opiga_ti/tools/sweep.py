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
import hashlib
import json
import shutil
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import pandas as pd

from .. import kernels
from ..config.regimes import REGIMES, check_regime, in_regime, load_profile
from ..config.sim import SimConfig, merge, to_dict
from ..controllers import load_plugins
from ..core import labels as algorithm_labels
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
from ..core.version import __version__
from ..experiments.chunks import (
    assemble,
    load_start_state,
    plan_chunks,
    run_chunk,
    write_chunk,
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
from ..results.folder import chunk_file, git_revision, write_json, write_tables
from ..world.environments import environment_from_file
from .cli import add_extension_options, load_extensions


def _fingerprint(resolved: dict) -> str:
    return hashlib.sha256(json.dumps(resolved, sort_keys=True, default=str).encode()).hexdigest()[
        :16
    ]


def resolved_config(name: str, base: SimConfig, sweep: SweepConfig, cells, trace_every) -> dict:
    """The values one experiment runs with: the shared config without the keys its grid
    sets, the grid sizes, and every cell as run."""
    sim = {k: v for k, v in to_dict(base).items() if k not in GRID_SET_KEYS}
    return {
        "experiment": name,
        "sim": sim,
        "sweep": dataclasses.asdict(sweep),
        "trace_every": trace_every,
        "cells": [dataclasses.asdict(c) for c in cells],
    }


@dataclasses.dataclass
class Execution:
    """How chunks run: in this process (client None) or as Dask tasks on `client`;
    `shard` (I, N) runs only shard I of N (no tables until every shard ran); `merge`
    only assembles (every chunk must be there)."""

    arch: str = "cpu"
    trace_every: int = 0
    client: object = None
    shard: tuple[int, int] | None = None
    merge: bool = False
    plugins: tuple = ()
    layout_files: tuple = ()


def _shard_of(chunk, order: dict, n: int) -> int:
    """A chunk's shard: its plan position (a dependent chunk goes with its source) mod n."""
    return order[chunk.source or chunk.name] % n


def _run_chunks(chunks, out: Path, ex: Execution, bar, name: str) -> None:
    """Run the chunks of one experiment that are not finished (this shard's, if sharded)."""
    order = {c.name: k for k, c in enumerate(chunks)}
    todo = []
    for chunk in chunks:
        if chunk_file(out, chunk.name, "trials").exists():
            bar.update(chunk.robot_steps)
        elif ex.shard is None or _shard_of(chunk, order, ex.shard[1]) == ex.shard[0]:
            todo.append(chunk)
    if ex.merge and todo:
        raise ConfigError(
            f"{name}: {len(todo)} of {len(chunks)} chunks are not finished; run the "
            "missing shards (or the sweep without --merge) first"
        )
    if ex.client is None:
        # Chunks that others start from run first (generalization: seed 11 before 15).
        for chunk in sorted(todo, key=lambda c: c.source is not None):
            bar.set_postfix_str(f"{name}: {chunk.name}")
            run_chunk(chunk, out, ex.arch, ex.trace_every, bar.update)
        return
    from ..experiments import distributed

    pending = {c.name for c in todo}
    starts = {
        c.name: load_start_state(out, c) for c in todo if c.source and c.source not in pending
    }
    futures = distributed.submit(
        ex.client, todo, starts, ex.arch, ex.trace_every, ex.plugins, ex.layout_files
    )
    by_name = {c.name: c for c in todo}
    for chunk_name_, output in distributed.as_completed(futures):
        write_chunk(out, by_name[chunk_name_], output)
        bar.set_postfix_str(f"{name}: {chunk_name_}")
        bar.update(by_name[chunk_name_].robot_steps)


def run_experiment(
    name, base, sweep, out_root: Path, ex: Execution, force, bar, labels=None
) -> dict:
    """Run (or resume) one experiment; returns its manifest.

    `labels` (preset, regime, profile, ...) are recorded in the manifest.

    The manifest says `complete` only once every table holds the rows the plan needs
    (`rows` in the manifest); until then (and after a shard that leaves chunks to
    others) it says `running`.
    """
    arch, trace_every = ex.arch, ex.trace_every
    exp = build(name, base, sweep, (out_root, arch))
    out = out_root / name
    resolved = resolved_config(name, base, sweep, exp.cells, trace_every)
    fingerprint = _fingerprint(resolved)
    manifest_path = out / "manifest.json"
    if manifest_path.exists():
        old = json.loads(manifest_path.read_text())
        if old.get("fingerprint") != fingerprint:
            if not force:
                raise ConfigError(
                    f"{out} holds results of a different configuration; use --force to replace "
                    "them or --out for a new folder"
                )
            shutil.rmtree(out)
    elif out.exists() and force:
        shutil.rmtree(out)
    started = datetime.now(timezone.utc).isoformat(timespec="seconds")
    manifest = {
        "experiment": name,
        "paper": exp.paper,
        "description": exp.description,
        "fingerprint": fingerprint,
        "status": "running",
        "package_version": __version__,
        "git_revision": git_revision(),
        "taichi_version": ".".join(map(str, kernels.backend.ti.__version__)),
        "arch": arch,
        "algorithms": algorithm_labels.table(),  # name -> [title, colour], for the figures
        **(labels or {}),
        "root_seed": base.seed,
        "started": started,
        "resolved_config": resolved,
    }
    write_json(manifest, manifest_path)
    chunks = plan_chunks(exp.cells, base, sweep.memory_budget_mb, sweep.chunk_trials)
    t0 = time.perf_counter()
    _run_chunks(chunks, out, ex, bar, name)
    wall = time.perf_counter() - t0
    if not all(chunk_file(out, c.name, "trials").exists() for c in chunks):
        return manifest  # a shard: the tables wait for the other shards
    tables = assemble(out, chunks, trace_every)
    rows = write_tables(out, tables)
    trials = tables["trials"]
    manifest.update(
        status="complete",
        finished=datetime.now(timezone.utc).isoformat(timespec="seconds"),
        rows=rows,
        wall_s_this_run=round(wall, 3),
        chunk_wall_s_total=round(float(trials.groupby("chunk")["chunk_wall_s"].first().sum()), 3),
        chunks=len(chunks),
        trials=int(len(trials)),
        robot_steps=int((trials["population"] * np.rint(trials["duration_s"] / base.dt_s)).sum()),
        robot_steps_per_s_median=float(
            trials.groupby("chunk")["throughput_robot_steps_per_s"].first().median()
        ),
        seeds={"root": base.seed, "rule": "SeedSequence([root, *cell_key, trial])"},
    )
    write_json(manifest, manifest_path)
    return manifest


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
