"""Chunks as Dask tasks: a `LocalCluster` of worker processes on this machine
(`--workers N`), or an existing cluster (`--scheduler ADDRESS`), Slurm and PBS included
through dask-jobqueue (docs/distributed.md). Imported only when one of them is asked for.

Each worker process starts Taichi once, on the sweep's arch, at its first chunk
(`_task`). A worker computes a chunk and returns its tables; the client writes every
finished chunk into the run folder, atomically, in whatever order chunks finish, so
workers need no shared filesystem. A chunk that starts from another's end states (the
generalization study's second layout) takes that chunk's task as a Dask dependency. A
worker lost mid-task has its chunk re-run elsewhere by the scheduler; a client killed
mid-run resumes from the chunks it wrote, as without Dask.
"""

from __future__ import annotations

import logging
import math
import os
import warnings

from ..core.errors import ConfigError

CONNECT_TIMEOUT_ENV = "OPIGA_DASK_TIMEOUT_S"  # seconds to reach a scheduler (default 10)


def _connect_timeout_s() -> float:
    """$OPIGA_DASK_TIMEOUT_S as seconds > 0 (default 10); ConfigError if it is not."""
    text = os.environ.get(CONNECT_TIMEOUT_ENV, "10")
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise ConfigError(f"${CONNECT_TIMEOUT_ENV} must be seconds > 0, got {text!r}")
    return value


def open_client(workers: int | None = None, scheduler: str | None = None):
    """A `distributed.Client` on a new LocalCluster of `workers` processes, or on the
    scheduler at `scheduler`; ConfigError (one line) if Dask is missing or the
    scheduler cannot be reached within $OPIGA_DASK_TIMEOUT_S seconds (default 10)."""
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise ConfigError(
            "Dask is not installed: pip install -e '.[dask]' (or '.[test]')"
        ) from None
    if scheduler is not None:
        timeout = _connect_timeout_s()
        quiet = logging.getLogger("distributed")
        level, quiet.level = quiet.level, logging.CRITICAL  # the one error line is ours
        try:
            return Client(scheduler, timeout=f"{timeout}s")
        except (OSError, TimeoutError, ValueError) as exc:
            why = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise ConfigError(f"cannot reach the Dask scheduler at {scheduler}: {why}") from None
        finally:
            quiet.setLevel(level)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the dashboard's port notice, when 8787 is taken
        cluster = LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0"
        )
    return Client(cluster)


def workers_per_host(client) -> dict[str, int]:
    """How many of the cluster's workers run on each host."""
    per_host: dict = {}
    for info in client.scheduler_info().get("workers", {}).values():
        per_host[info.get("host")] = per_host.get(info.get("host"), 0) + 1
    return per_host


def taichi_threads(per_host: dict) -> int:
    """Taichi CPU threads for this worker: its machine's cores over the workers there
    (>= 1), unless OPIGA_THREADS sets it. Runs on the worker, whose cores count."""
    if os.environ.get("OPIGA_THREADS"):
        return max(1, int(os.environ["OPIGA_THREADS"]))
    from distributed import get_worker
    from distributed.comm import get_address_host

    here = per_host.get(get_address_host(get_worker().address), 1)
    return max(1, (os.cpu_count() or 1) // here)


def _task(chunk, start, arch: str, per_host: dict, trace_every: int, plugins, layout_files):
    """One chunk on a worker: Taichi started once per process (`taichi_threads`), the
    run's plugins and layout files registered there too."""
    from .. import kernels
    from ..controllers import load_plugins
    from ..world.environments import environment_from_file
    from .chunks import compute_chunk

    try:
        kernels.init(arch, taichi_threads(per_host))
    except RuntimeError:  # started by an earlier task with other threads: keep those
        kernels.init(arch)
    load_plugins(plugins)
    for path in layout_files:
        environment_from_file(path)
    return compute_chunk(chunk, start, arch, trace_every)


def submit(client, chunks, starts: dict, arch: str, trace_every: int, plugins, layout_files):
    """Futures of every chunk, keyed by name. `starts`: end states already on disk for the
    chunks whose source finished earlier; a chunk whose source runs now depends on it."""
    per_host = workers_per_host(client)
    futures: dict = {}
    for chunk in sorted(chunks, key=lambda c: c.source is not None):
        start = futures.get(chunk.source, starts.get(chunk.name))
        futures[chunk.name] = client.submit(
            _task, chunk, start, arch, per_host, trace_every, plugins, layout_files,
            key=f"chunk-{chunk.name}", pure=False, retries=2,
        )  # fmt: skip
    return futures


def as_completed(futures: dict):
    """(name, ChunkOutput) as the tasks finish."""
    from distributed import as_completed as finished

    name_of = {f.key: name for name, f in futures.items()}
    for future in finished(list(futures.values())):
        yield name_of[future.key], future.result()
