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

import argparse
import dataclasses
import hashlib
import json
import shutil
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from . import __version__, kernels
from .chunks import assemble, plan_chunks, run_chunk
from .cli import (
    add_arch_option,
    add_extension_options,
    check_arch,
    check_output,
    fail,
    load_extensions,
    run_cli,
)
from .config import SimConfig, merge, to_dict
from .errors import ConfigError
from .experiments import (
    PRESET_REGIME,
    PRESETS,
    SweepConfig,
    build,
    default_experiments,
    experiment_names,
    preset,
)
from .regimes import REGIMES, check_regime, in_regime, load_profile
from .runs import chunk_file, git_revision, write_json, write_tables
from .values import read_toml

GRID_SET_KEYS = {
    "env": "the grids set it per cell; list environments in [sweep] envs or scaling_envs",
    "algorithm": "the grids set it per cell; list them in [sweep] algorithms or scaling_algorithms",
    "n_robots": "the grids set it per cell; use the [sweep] *_population(s) keys",
    "n_trials": "the grids set it per cell; use the [sweep] *_trials keys or --trials",
    "trace_every": "use --trace-every",
    "regenerate_layout": "every cell runs on the layout of its env_seed",
}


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


def run_experiment(
    name, base, sweep, out_root: Path, arch, trace_every, force, bar, labels=None
) -> dict:
    """Run (or resume) one experiment; returns its manifest.

    `labels` (preset, regime, profile, ...) are recorded in the manifest.

    The manifest says `complete` only once every table holds the rows the plan needs
    (`rows` in the manifest); until then it says `running`.
    """
    exp = build(name, base, sweep)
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
        **(labels or {}),
        "root_seed": base.seed,
        "started": started,
        "resolved_config": resolved,
    }
    write_json(manifest, manifest_path)
    chunks = plan_chunks(exp.cells, base, sweep.memory_budget_mb)
    t0 = time.perf_counter()
    # Chunks that others start from run first (generalization: seed 11 before 15).
    for chunk in sorted(chunks, key=lambda c: c.source is not None):
        if chunk_file(out, chunk.name, "trials").exists():
            bar.update(chunk.robot_steps)
            continue
        bar.set_postfix_str(f"{name}: {chunk.name}")
        run_chunk(chunk, out, arch, trace_every, bar.update)
    wall = time.perf_counter() - t0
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


def load_config_file(path: str, base: SimConfig, sweep: SweepConfig):
    """Apply a TOML file: top-level keys and tables override SimConfig, `[sweep]` the grids.

    Raises:
        ConfigError: unreadable or invalid TOML, an unknown key, a bad value, or a key
            the grids set per cell (`GRID_SET_KEYS`).
    """
    data = read_toml(path, "config file")
    for key, reason in GRID_SET_KEYS.items():
        if key in data:
            raise ConfigError(f"config key {key!r} is not used by a sweep: {reason}")
    sweep_part = data.pop("sweep", {})
    return merge(base, data), merge(sweep, sweep_part, prefix="sweep.")


def parse_args(argv):
    p = argparse.ArgumentParser(
        prog="python -m opiga_ti.sweep",
        description="Run the paper's experiments (default: all of them, preset 'paper').",
    )
    p.add_argument(
        "--experiment",
        action="append",
        metavar="NAME",
        help="run this experiment (repeatable; default: the paper's five); see --list",
    )
    p.add_argument("--preset", default="paper", help=f"grid sizes: {', '.join(PRESETS)}")
    p.add_argument(
        "--regime",
        help=f"{' or '.join(REGIMES)} (default: paper for the paper preset, ideal for quick)",
    )
    p.add_argument("--profile", metavar="FILE.toml", help="paper-regime profile (default: shipped)")
    p.add_argument("--trials", type=int, help="trials per grid cell, for every experiment")
    p.add_argument("--seed", type=int, help="root seed (default: the config file's, else 0)")
    p.add_argument("--out", help="output folder (default runs/<preset>)")
    p.add_argument("--config", metavar="FILE.toml", help="override any config field")
    add_arch_option(p)
    add_extension_options(p)
    p.add_argument("--list", action="store_true", help="list the experiments and exit")
    p.add_argument("--force", action="store_true", help="replace results of another config")
    p.add_argument(
        "--trace-every",
        type=int,
        default=0,
        metavar="K",
        help="also write trace.parquet, every K steps",
    )
    p.add_argument("--no-figures", action="store_true", help="skip figures and report")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")

    def error(message):
        fail(message)

    p.error = error
    return p.parse_args(argv)


def main(argv=None) -> int:
    args = parse_args(argv)
    plugins, layout_envs = load_extensions(args)  # before any config: sections and names
    base, sweep = preset(args.preset)
    if layout_envs:  # the grids run over the layout files; [sweep] envs may still say otherwise
        sweep = dataclasses.replace(sweep, envs=tuple(layout_envs))
    regime = check_regime(args.regime or PRESET_REGIME[args.preset])
    profile = load_profile(args.profile) if regime == "paper" else None
    base = in_regime(base, regime, args.profile)
    if args.list:
        for name in experiment_names():
            try:
                exp = build(name, base, sweep)
            except ConfigError as exc:  # an experiment this regime cannot run
                print(f"{name:<15} ({exc})")
                continue
            trials = sum(c.n_trials for c in exp.cells)
            print(
                f"{name:<15} {exp.paper:<15} {len(exp.cells):>3} cells {trials:>5} trials  "
                f"{exp.description}"
            )
        return 0
    check_arch(args.arch)
    if args.trials is not None and args.trials <= 0:
        fail(f"--trials must be positive, got {args.trials}")
    if args.trace_every < 0:
        fail(f"--trace-every must be >= 0, got {args.trace_every}")
    names = args.experiment or list(default_experiments())
    for name in names:
        if name not in experiment_names():
            fail(f"unknown experiment {name!r}; choose from {', '.join(experiment_names())}")
    if args.config:  # after the regime: a config file can still set any knob
        base, sweep = load_config_file(args.config, base, sweep)
    # A flag given on the command line wins over the config file; one not given leaves it.
    if args.seed is not None:
        base = base.replace(seed=args.seed)
    if args.trials is not None:
        sweep = dataclasses.replace(
            sweep,
            **{
                f.name: args.trials for f in dataclasses.fields(sweep) if f.name.endswith("_trials")
            },
        )
    out = check_output(args.out or f"runs/{args.preset}", folder=True)
    kernels.init(args.arch)
    from tqdm import tqdm

    total = 0
    for name in names:
        chunks = plan_chunks(build(name, base, sweep).cells, base, sweep.memory_budget_mb)
        total += sum(c.robot_steps for c in chunks)
    t0 = time.perf_counter()
    with tqdm(
        total=total,
        unit="robot-step",
        unit_scale=True,
        disable=args.no_progress,
        desc="sweep",
        dynamic_ncols=True,
    ) as bar:
        for name in names:
            labels = {"preset": args.preset, "regime": regime, "profile": profile}
            labels["plugins"] = plugins
            labels["layout_files"] = [str(Path(f).resolve()) for f in args.layout]
            run_experiment(
                name, base, sweep, out, args.arch, args.trace_every, args.force, bar, labels
            )
    wall = time.perf_counter() - t0
    print(f"{len(names)} experiment(s), {total / 1e6:.0f} M robot-steps in {wall:.1f} s -> {out}")
    if not args.no_figures:
        try:
            from .figures import build_all
        except ImportError:
            return 0
        build_all(out)
    return 0


if __name__ == "__main__":
    sys.exit(run_cli(main))
