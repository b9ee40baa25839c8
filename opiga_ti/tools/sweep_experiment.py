"""One experiment of a sweep into its run folder, resumable: plan its chunks, run those
not finished (in this process, as Dask tasks, or one shard of them), assemble the tables
and write the manifest (`run_experiment`; `Execution` says how chunks run)."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import shutil
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from .. import kernels
from ..config.sim import SimConfig, to_dict
from ..core import labels as algorithm_labels
from ..core.errors import ConfigError
from ..core.version import __version__
from ..experiments.chunks import assemble, load_start_state, plan_chunks, run_chunk, write_chunk
from ..experiments.spec import GRID_SET_KEYS, SweepConfig, build
from ..results.folder import chunk_file, git_revision, write_json, write_tables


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
