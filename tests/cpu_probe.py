"""A fixed CPU workload, to say how fast a machine is at the moment a timing is taken.

    python -m tests.cpu_probe      # median seconds of 5 runs of one fixed single-core loop

Test-suite and benchmark timings depend on the machine and on what else it runs; quote
this probe beside them (a slow sitting shows as a larger probe time).
"""

import statistics
import time


def probe_s(repeats: int = 5) -> float:
    """Median wall seconds of a fixed pure-Python loop (10^6 multiply-adds, one core)."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        total = 0
        for i in range(1_000_000):
            total += i * i % 7
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


if __name__ == "__main__":
    print(f"cpu probe: {probe_s():.3f} s")
