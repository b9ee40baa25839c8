"""Shared test helpers: small configs and exact geometry in numpy."""

import numpy as np

from opiga_ti import SimConfig
from opiga_ti.world.grids import distance_to_obstacles


def small(**kw) -> SimConfig:
    base = dict(env="urban", n_robots=10, n_trials=2, duration_s=60.0, seed=3)
    base.update(kw)
    return SimConfig(**base)


def body_clearance(layout, trace) -> np.ndarray:
    """Exact distance (m) from each traced robot centre to the nearest wall or building."""
    return distance_to_obstacles(layout, np.asarray(trace["x"]), np.asarray(trace["y"]))


def assert_inside_and_out_of_buildings(result, radius: float = 0.0704) -> None:
    """Every traced robot centre is at least a radius from every wall and building."""
    layout = result.layouts[0]
    assert body_clearance(layout, result.trace).min() >= radius - 1e-5
    for axis in ("x", "y"):
        assert result.trace[axis].between(radius, layout.side_m - radius).all()


def assert_objects_conserved(trials) -> None:
    """Each object taken once; deliveries are pickups minus what is still carried."""
    assert (trials["pickups"] == trials["objects_taken"]).all()
    assert (trials["collected"] == trials["pickups"] - trials["carrying_at_end"]).all()
    assert (trials["objects_taken"] <= trials["objects"]).all()
    assert trials["collected"].sum() > 0


def ray_to_rectangles(origin, direction, layout, max_dist) -> float:
    """Exact distance along a ray to the arena walls and buildings (slab method), capped."""
    best = max_dist
    side = layout.side_m
    boxes = [tuple(b) for b in layout.buildings]
    for k in range(2):  # walls: the inside of [0, side]^2
        if direction[k] > 1e-12:
            best = min(best, (side - origin[k]) / direction[k])
        elif direction[k] < -1e-12:
            best = min(best, -origin[k] / direction[k])
    for x0, y0, x1, y1 in boxes:
        lo, hi = -np.inf, np.inf
        for k, (a, b) in enumerate(((x0, x1), (y0, y1))):
            if abs(direction[k]) < 1e-12:
                if not a <= origin[k] <= b:
                    lo, hi = np.inf, -np.inf
            else:
                t1, t2 = (a - origin[k]) / direction[k], (b - origin[k]) / direction[k]
                lo, hi = max(lo, min(t1, t2)), min(hi, max(t1, t2))
        if lo <= hi and hi >= 0:
            best = min(best, max(lo, 0.0))
    return best


def ray_to_disc(origin, direction, centre, radius, max_dist) -> float:
    m = np.asarray(origin) - np.asarray(centre)
    b = m @ direction
    c = m @ m - radius * radius
    if c <= 0:
        return 0.0
    disc = b * b - c
    if b >= 0 or disc < 0:
        return max_dist
    return min(-b - np.sqrt(disc), max_dist)


def small_comparison(folder, algorithms, trials, *flags):
    """Run the quick comparison at population 5 into folder/run with `flags` (a plugin, a
    layout); returns the run folder."""
    from opiga_ti.tools import sweep

    config = folder / "small.toml"
    names = ", ".join(f'"{a}"' for a in algorithms)
    config.write_text(
        f"[sweep]\nalgorithms = [{names}]\ncomparison_populations = [5]\n"
        f"comparison_trials = {trials}\n"
    )
    args = [*flags, "--config", str(config), "--experiment", "comparison", "--preset", "quick"]
    assert sweep.main([*args, "--out", str(folder / "run"), "--no-progress"]) == 0
    return folder / "run"
