"""Dask's overhead per chunk: the time from submitting a chunk to its result on the
client, minus the chunk's own compute time, over one-trial chunks run one after another
on a 1-worker LocalCluster (after a warm-up chunk that compiles the kernels).

    python examples/dask_overhead.py
"""

import statistics
import time

from distributed import Client, LocalCluster

from opiga_ti.experiments.distributed import _task
from opiga_ti.tools import sweep


def main() -> None:
    base, grid, _, _ = sweep.configure("paper", trials=2)
    cells = sweep.build("comparison", base, grid).cells
    chunks = sweep.plan_chunks(cells, base, grid.memory_budget_mb, chunk_trials=1)
    chunks = [c for c in chunks if c.config.algorithm == "crw"][:20]
    with LocalCluster(n_workers=1, threads_per_worker=1, dashboard_address=":0") as cluster:
        with Client(cluster) as client:
            client.submit(_task, chunks[0], None, "cpu", {}, 0, (), (), pure=False).result()
            overhead = []
            for chunk in chunks:
                t0 = time.perf_counter()
                future = client.submit(_task, chunk, None, "cpu", {}, 0, (), (), pure=False)
                output = future.result()
                overhead.append(time.perf_counter() - t0 - output.wall_s)
    print(
        f"{len(overhead)} chunks of {chunks[0].n_trials} trial: overhead per chunk median "
        f"{1e3 * statistics.median(overhead):.1f} ms, max {1e3 * max(overhead):.1f} ms"
    )


if __name__ == "__main__":
    main()
