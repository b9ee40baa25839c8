"""Work counters of a counting build (`World(..., counting=True)`).

A counting world adds the field `work` (T, N, N_WORK) i32: per robot, how often each
costly piece of the step ran. The counts depend only on the trials (seeds, sizes,
config), not on the machine, the thread count or the timing, so a speed change can show
that it cut work rather than met a quiet moment. Ordinary worlds compile the counting
out (`ti.static(w.counting)`). One thread owns a robot: plain loads and stores.
"""

from .backend import ti

WORK_NAMES = (
    "ray_traces",  # proximity rays traced against static obstacles
    "ray_steps",  # sphere-trace steps of those rays (one clearance load each)
    "los_traces",  # camera line-of-sight traces against static obstacles
    "los_steps",  # sphere-trace steps of those traces
    "scans",  # robot-steps that scanned for objects
    "object_visits",  # objects the scans visited
    "in_reach",  # of them, within the pickup or camera range
    "draws",  # recognition draws evaluated (hashes)
    "pair_tests",  # robot pairs whose distance was tested
    "near_pairs",  # of them, within the interaction reach (rays, LED)
)
(
    WORK_RAY_TRACES,
    WORK_RAY_STEPS,
    WORK_LOS_TRACES,
    WORK_LOS_STEPS,
    WORK_SCANS,
    WORK_OBJECT_VISITS,
    WORK_IN_REACH,
    WORK_DRAWS,
    WORK_PAIR_TESTS,
    WORK_NEAR_PAIRS,
) = range(len(WORK_NAMES))
N_WORK = len(WORK_NAMES)


@ti.func
def _func_work(w: ti.template(), t, i, k: ti.template(), n):
    """Add n to robot i's work counter k (a `WORK_*`) in a counting build; nothing
    otherwise."""
    if ti.static(w.counting):
        w.work[t, i, k] = w.work[t, i, k] + n
