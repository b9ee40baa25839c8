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
import os
import shutil
import subprocess
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import pandas as pd

from . import __version__, controllers, kernels
from .cli import (
    add_arch_option,
    add_layout_option,
    add_plugin_option,
    check_arch,
    check_output,
    fail,
    load_layouts,
    load_plugins,
    run_cli,
)
from .config import SimConfig, merge, to_dict
from .environments import generate_layout
from .errors import ConfigError
from .experiments import (
    EXPERIMENTS,
    PAPER_EXPERIMENTS,
    PRESET_REGIME,
    PRESETS,
    Cell,
    SweepConfig,
    build,
    preset,
    scaled_layout,
)
from .regimes import REGIMES, check_regime, in_regime, load_profile
from .rng import string_key, trial_seeds
from .simulator import simulate
from .values import read_toml

ROBOT_BYTES = 400  # per robot slot: ~70 four-byte fields plus sensing buffers
OBJECT_BYTES = 24


# ---------------------------------------------------------------- files
def write_atomic(path: Path, write) -> None:
    """Call write(tmp_path), then rename onto `path` (no half-written files)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    write(tmp)
    os.replace(tmp, path)


def write_parquet(df: pd.DataFrame, path: Path) -> None:
    write_atomic(path, lambda p: df.to_parquet(p, index=False))


def write_json(obj, path: Path) -> None:
    write_atomic(path, lambda p: p.write_text(json.dumps(obj, indent=1, default=str) + "\n"))


def git_revision() -> str:
    try:
        out = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            cwd=Path(__file__).resolve().parent,
            capture_output=True,
            text=True,
            timeout=5,
        )
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


# ---------------------------------------------------------------- chunks
@dataclasses.dataclass
class Chunk:
    """Trials of several cells that run in one world.

    `name` holds letters, digits and dashes only, so `<name>.<table>.parquet` can never
    be cut at a dot; `source` names the chunk whose end states this one starts from.
    """

    name: str
    cells: list  # of (Cell, first trial index within the cell, n trials)
    config: SimConfig
    source: str | None = None

    @property
    def n_trials(self) -> int:
        return sum(n for _, _, n in self.cells)

    @property
    def robot_steps(self) -> int:
        return self.n_trials * self.config.n_robots * self.config.n_steps


def cell_key(cell: Cell) -> tuple:
    """Integers naming a grid cell, for its trials' seeds. The recognition rate is left
    out: the sensitivity experiment's rates share seeds (common random numbers)."""
    return (
        string_key(cell.experiment),
        string_key(cell.algorithm),
        string_key(cell.env),
        cell.population,
        int(round(cell.learning_time_s * 1000)),
        cell.env_seed,
        int(round(cell.arena_side_m * 1000)),
        string_key(cell.phase),
    )


def chunk_name(alg, n, side, phase, scale, duration, rate, piece: int) -> str:
    """A chunk's file stem: readable, free of dots, and distinct for every group key
    (the digest covers the exact side, scale, duration and recognition rate that the
    rounded parts hide)."""
    exact = repr((alg, n, float(side), phase, float(scale), duration, rate)).encode()
    digest = hashlib.sha256(exact).hexdigest()[:8]
    return f"{alg}-n{n}-side{round(side * 1000)}mm-{phase}-{digest}-{piece}"


def chunk_file(out: Path, name: str, table: str) -> Path:
    """Where a chunk's `table` ("trials", "generations", "trace", "state") is written."""
    suffix = "npz" if table == "state" else "parquet"
    return out / "chunks" / f"{name}.{table}.{suffix}"


def plan_chunks(cells, base: SimConfig, budget_mb: float) -> list[Chunk]:
    """Group cells into chunks and split each to fit the memory budget."""
    groups: dict = {}
    for cell in cells:
        key = (
            cell.algorithm,
            cell.population,
            cell.arena_side_m,
            cell.phase,
            cell.layout_scale,
            cell.duration_s,
            cell.recognition_per_s,
        )
        groups.setdefault(key, []).append(cell)
    chunks = []
    for (alg, n, side, phase, scale, duration, rate), members in groups.items():
        layout = scaled_layout(base.layout, scale)
        robot = base.robot
        if rate is not None:
            robot = dataclasses.replace(robot, recognition_per_s=rate)
        config = base.replace(
            algorithm=alg,
            n_robots=n,
            env=members[0].env,
            layout=dataclasses.replace(layout, side_m=side),
            duration_s=duration or base.duration_s,
            robot=robot,
        )
        objects = max(128, 2 * layout.n_objects, 10 * layout.n_clusters)
        per_trial = ROBOT_BYTES * n + OBJECT_BYTES * objects
        per_trial += controllers.get(alg)(config).memory_bytes(n)
        max_trials = max(1, int(budget_mb * 2**20 // per_trial))
        pieces, current, used = [], [], 0
        for cell in members:
            first = 0
            while first < cell.n_trials:
                take = min(cell.n_trials - first, max_trials - used)
                current.append((cell, first, take))
                used += take
                first += take
                if used == max_trials:
                    pieces.append(current)
                    current, used = [], 0
        if current:
            pieces.append(current)
        start_from = members[0].start_from_phase
        for k, piece in enumerate(pieces):
            name = chunk_name(alg, n, side, phase, scale, duration, rate, k)
            source = start_from and chunk_name(alg, n, side, start_from, scale, duration, rate, k)
            config_k = config.replace(n_trials=sum(p[2] for p in piece))
            chunks.append(Chunk(name, piece, config_k, source))
    names = [c.name for c in chunks]
    if len(set(names)) != len(names):  # pragma: no cover - the digest makes this a bug
        raise RuntimeError(f"chunk names collide: {sorted(names)}")
    return chunks


def planned_rows(chunk: Chunk, trace_every: int) -> dict[str, int]:
    """Rows each of the chunk's tables must hold: one per trial; OPI-GA, one per robot
    and generation record (each generation boundary and the end); with a trace, one per
    robot and frame (step 0, every `trace_every` steps, the end)."""
    config = chunk.config
    n_steps, robots = config.n_steps, config.n_robots
    rows = {"trials": chunk.n_trials}
    if config.algorithm == "opiga":
        rows["generations"] = 0
        for cell, _, n in chunk.cells:
            every = max(1, round(cell.learning_time_s / config.dt_s))
            rows["generations"] += n * robots * (len(range(every, n_steps, every)) + 1)
    if trace_every:
        frames = len(range(trace_every, n_steps, trace_every)) + 2
        rows["trace"] = chunk.n_trials * robots * frames
    return rows


# Columns that name a trial's grid cell, copied onto its per-robot tables.
GRID_KEYS = [
    "experiment",
    "phase",
    "env",
    "env_seed",
    "algorithm",
    "population",
    "learning_time_s",
    "recognition_per_s",
    "trial",
]


def _with_grid_keys(trials: pd.DataFrame, table: pd.DataFrame, keys: list) -> pd.DataFrame:
    """`table` (indexed by the chunk's trial, column `trial`) with the trials' `keys`."""
    table = table.rename(columns={"trial": "batch_trial"})
    labelled = trials[["batch_trial", *keys]].merge(table, on="batch_trial")
    return labelled.drop(columns=["batch_trial"])


def run_chunk(chunk: Chunk, out: Path, arch: str, trace_every: int, progress) -> float:
    """Simulate one chunk and write its tables; returns wall seconds."""
    t0 = time.perf_counter()
    layouts, index_of = [], {}
    layout_index, seeds, learning, trial_in_cell = [], [], [], []
    for cell, first, n in chunk.cells:
        key = (cell.env, cell.env_seed)
        if key not in index_of:
            index_of[key] = len(layouts)
            layouts.append(generate_layout(cell.env, cell.env_seed, chunk.config.layout))
        layout_index += [index_of[key]] * n
        seeds.append(trial_seeds(chunk.config.seed, cell_key(cell), n, first=first))
        learning += [cell.learning_time_s] * n
        trial_in_cell += list(range(first, first + n))
    initial = None
    if chunk.source is not None:
        source = chunk_file(out, chunk.source, "state")
        if not source.exists():
            raise ConfigError(f"missing end states {source.name} for {chunk.name}")
        with np.load(source) as data:
            initial = {k: data[k] for k in data.files} or None
    result = simulate(
        chunk.config.replace(trace_every=trace_every),
        seeds=np.concatenate(seeds),
        initial_state=initial,
        arch=arch,
        layouts=layouts,
        layout_index=np.array(layout_index),
        learning_time_s=np.array(learning, dtype=np.float64),
        progress=progress,
    )
    labels = pd.DataFrame(
        {
            "experiment": [c.experiment for c, _, n in chunk.cells for _ in range(n)],
            "phase": [c.phase for c, _, n in chunk.cells for _ in range(n)],
            "batch_trial": np.arange(chunk.n_trials),
            "trial_index": trial_in_cell,
            "recognition_per_s": chunk.config.robot.recognition_per_s,
        }
    )
    trials = pd.concat([labels, result.trials.drop(columns=["trial"])], axis=1)
    trials["throughput_robot_steps_per_s"] = result.timing["robot_steps"] / result.timing["total_s"]
    trials = trials.rename(columns={"trial_index": "trial"})
    if result.generations is not None:
        gen = _with_grid_keys(trials, result.generations, [*GRID_KEYS, "seed"])
        write_parquet(gen, chunk_file(out, chunk.name, "generations"))
    if result.trace is not None:
        tr = _with_grid_keys(trials, result.trace, GRID_KEYS)
        write_parquet(tr, chunk_file(out, chunk.name, "trace"))
    if any(c.phase != "main" and c.start_from_phase is None for c, _, _ in chunk.cells):
        # A phase others start from: keep its end states (empty for memoryless controllers).
        def save_state(p):
            with open(p, "wb") as fh:
                np.savez(fh, **result.end_state)

        write_atomic(chunk_file(out, chunk.name, "state"), save_state)
    for layout in result.layouts:
        path = out / "layouts" / f"{layout.env}-{layout.env_seed}.json"
        if not path.exists():
            write_atomic(path, lambda p, lay=layout: p.write_text(lay.to_json()))
    wall = time.perf_counter() - t0
    trials["chunk"] = chunk.name
    trials["chunk_wall_s"] = wall
    # The trials table is written last: its presence marks the chunk finished.
    write_parquet(trials.drop(columns=["batch_trial"]), chunk_file(out, chunk.name, "trials"))
    return wall


# Top-level config keys that the grids set per cell: refused in a sweep config, left out of
# the manifest's config, with where to set them instead.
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


def assemble(out: Path, chunks: list[Chunk], trace_every: int) -> dict[str, pd.DataFrame]:
    """Every chunk's tables, in plan order, each checked against `planned_rows`.

    Raises:
        ConfigError: a chunk table is missing or holds another number of rows than planned.
    """
    parts: dict[str, list] = {}
    for chunk in chunks:
        for table, rows in planned_rows(chunk, trace_every).items():
            path = chunk_file(out, chunk.name, table)
            redo = f"delete {path.parent}/{chunk.name}.* and run the same command again"
            if not path.is_file():
                raise ConfigError(f"{path} is missing; {redo}")
            df = pd.read_parquet(path)
            if len(df) != rows:
                raise ConfigError(
                    f"{path} holds {len(df)} rows where the plan needs {rows}; {redo}"
                )
            parts.setdefault(table, []).append(df)
    return {table: pd.concat(dfs, ignore_index=True) for table, dfs in parts.items()}


SORT_KEYS = [
    "experiment",
    "phase",
    "env",
    "algorithm",
    "population",
    "learning_time_s",
    "recognition_per_s",
    "trial",
]
TIMING_COLUMNS = ["chunk", "chunk_wall_s", "throughput_robot_steps_per_s"]


def write_tables(out: Path, tables: dict[str, pd.DataFrame]) -> dict[str, int]:
    """Write an experiment's tables sorted in grid order; returns their row counts."""
    rows = {}
    for kind, df in tables.items():
        extra = {"trials": [], "generations": ["generation", "robot"], "trace": ["step", "robot"]}
        df = df.sort_values(SORT_KEYS + extra[kind], kind="stable").reset_index(drop=True)
        if kind == "trials":
            write_parquet(df.drop(columns=TIMING_COLUMNS), out / "trials.parquet")
            # Timings differ between runs; they live apart from the results.
            timing = df.groupby(["chunk", "algorithm", "population"], as_index=False).agg(
                trials=("trial", "size"),
                chunk_wall_s=("chunk_wall_s", "first"),
                throughput_robot_steps_per_s=("throughput_robot_steps_per_s", "first"),
            )
            write_parquet(timing, out / "timing.parquet")
        else:
            write_parquet(df, out / f"{kind}.parquet")
        rows[kind] = len(df)
    return rows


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
    add_plugin_option(p)
    add_layout_option(p)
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
    plugins = load_plugins(args.plugin)  # before any config: they add sections and names
    layout_envs = load_layouts(args.layout)
    base, sweep = preset(args.preset)
    if layout_envs:  # the grids run over the layout files; [sweep] envs may still say otherwise
        sweep = dataclasses.replace(sweep, envs=tuple(layout_envs))
    regime = check_regime(args.regime or PRESET_REGIME[args.preset])
    profile = load_profile(args.profile) if regime == "paper" else None
    base = in_regime(base, regime, args.profile)
    if args.list:
        for name in EXPERIMENTS:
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
    names = args.experiment or list(PAPER_EXPERIMENTS)
    for name in names:
        if name not in EXPERIMENTS:
            fail(f"unknown experiment {name!r}; choose from {', '.join(EXPERIMENTS)}")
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
