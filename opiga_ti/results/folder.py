"""Reading and writing a run folder (docs/outputs.md): atomic writes, chunk files, the
experiment tables in grid order, and the tables of complete experiments read back
(used by the sweep, the analysis and the figures; it knows no experiment registry, no
controller and no Taichi).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from ..core import labels
from ..core.errors import ConfigError
from ..world import environments
from ..world.layouts import Layout

# The paper's five experiments: a run folder without one of them has it `missing`.
PAPER_EXPERIMENTS = ("learning-time", "comparison", "generalization", "behaviour", "encounters")
NOT_EXPERIMENTS = ("figures",)  # folders of a run that hold no experiment


def setting_column(key: str) -> str:
    """The table column of a cell setting: "layout.cars" -> "layout_cars"."""
    return key.replace(".", "_")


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


def chunk_file(out: Path, name: str, table: str) -> Path:
    """Where a chunk's `table` ("trials", "generations", "trace", "state") is written."""
    suffix = "npz" if table == "state" else "parquet"
    return out / "chunks" / f"{name}.{table}.{suffix}"


SORT_KEYS = [
    "experiment",
    "phase",
    "env",
    "algorithm",
    "population",
    "learning_time_s",
    "recognition",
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


@dataclass
class RunData:
    """What a run directory holds: complete experiments' tables, manifests and what is missing."""

    root: Path
    trials: dict[str, pd.DataFrame] = field(default_factory=dict)
    generations: dict[str, pd.DataFrame] = field(default_factory=dict)
    manifests: dict[str, dict] = field(default_factory=dict)
    missing: dict[str, str] = field(default_factory=dict)

    def layout(self, env: str, env_seed: int) -> Layout | None:
        """The saved layout ``env-env_seed`` from any experiment, or None."""
        for path in sorted(self.root.glob(f"*/layouts/{env}-{int(env_seed)}.json")):
            return Layout.load(path)
        return None


def experiment_folders(root: Path, expected=PAPER_EXPERIMENTS) -> list[str]:
    """The experiments of a run folder: `expected` first, then every other folder that
    holds a ``manifest.json`` (sorted)."""
    found = sorted(
        d.name
        for d in root.iterdir()
        if d.is_dir() and d.name not in NOT_EXPERIMENTS and (d / "manifest.json").exists()
    )
    return list(dict.fromkeys([*expected, *found]))


def load_run(run_dir, expected=PAPER_EXPERIMENTS) -> RunData:
    """Read every experiment of ``run_dir``; raise ConfigError if it holds none. An
    `expected` experiment (default: the paper's five) that is absent or incomplete is
    `missing`, as is any other whose folder holds an incomplete one."""
    root = Path(run_dir)
    if not root.is_dir():
        what = "is not a folder" if root.exists() else "does not exist"
        raise ConfigError(f"run directory {root} {what}")
    names = experiment_folders(root, expected)
    if not any((root / name).is_dir() for name in names):
        raise ConfigError(
            f"{root} holds no experiment (expected folders {', '.join(expected)}, or any "
            "folder with a manifest.json)"
        )
    data = RunData(root)
    for name in names:
        manifest, tables, reason = read_experiment(root / name)
        if manifest is not None:
            data.manifests[name] = manifest
        if tables is None:
            if name in expected or (root / name).is_dir():  # one not asked for is not missing
                data.missing[name] = reason
        else:
            data.trials[name] = tables["trials"]
            if "generations" in tables:
                data.generations[name] = tables["generations"]
    load_recorded_labels(data.manifests.values())
    return data


def load_recorded_labels(manifests) -> None:
    """Label the algorithms the manifests recorded (titles and colours) and register the
    layout files the sweep ran with (environment titles); a layout file no longer found
    leaves its environment under its name."""
    manifests = list(manifests)
    for m in manifests:
        labels.add_table(m.get("algorithms"))
    for path in dict.fromkeys(f for m in manifests for f in m.get("layout_files", [])):
        try:
            environments.environment_from_file(path)
        except ConfigError as exc:
            print(f"note: {exc}", file=sys.stderr)


def read_experiment(folder: Path, wanted=("trials", "generations")):
    """(manifest or None, tables or None, why the tables are None) of one experiment.

    Tables come only from a complete manifest with row counts, each holding the rows it
    says (else ConfigError); `wanted` names the tables to read (trials always).
    """
    try:
        manifest = json.loads((folder / "manifest.json").read_text())
    except (OSError, ValueError):
        manifest = None
    if not isinstance(manifest, dict):
        return None, None, "no folder" if not folder.is_dir() else "no readable manifest.json"
    if manifest.get("status") != "complete":
        return manifest, None, f"manifest status {manifest.get('status')!r}, not complete"
    rows = manifest.get("rows")
    if not isinstance(rows, dict):
        return manifest, None, "manifest without row counts (an older sweep); run it again"
    tables = {}
    for table in wanted:
        if table not in rows and table != "trials":
            continue
        path = folder / f"{table}.parquet"
        if not path.is_file():
            raise ConfigError(
                f"{path} is missing though its manifest says complete; rerun the sweep"
            )
        tables[table] = pd.read_parquet(path)
        if len(tables[table]) != rows.get(table):
            raise ConfigError(
                f"{path} holds {len(tables[table])} rows, its manifest says {rows.get(table)}: "
                "the run is damaged; rerun the sweep"
            )
    return manifest, tables, None
