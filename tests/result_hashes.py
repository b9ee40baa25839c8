"""Hashes of simulate()'s result tables over a fixed set of check configs.

A refactor or a speed change must leave them unchanged. The check configs select the
model's first readings (`opiga_ti/profiles/paper-per-second.toml`), so a new default
elsewhere leaves them unchanged too; `tests/data/first_version_hashes.json` holds their
hashes as the first version computed them (a test compares). Run from the project root:

    python -m tests.result_hashes                # print {config: {table: sha256}} as JSON
    python -m tests.result_hashes --check FILE   # compare with a saved print; exit 1 if any differ
    python -m tests.result_hashes --set per_sighting --check tests/data/per_sighting_hashes.json

The check configs ("first" set) are every built-in algorithm in RN and Urban (10 robots,
2 trials, 120 s), in that profile's paper regime and in the ideal regime on top of it.
The "per_sighting" set is every built-in algorithm in RN and Urban (10 robots, 2 trials,
60 s) in the paper regime of `opiga_ti/profiles/paper-per-sighting.toml`, the paper
profile shipped before per-viewpoint detection became the default;
`tests/data/per_sighting_hashes.json` holds their hashes as computed before that change.

The per-robot and per-trial counters of what robots see (`COUNTER_COLUMNS`) are new
columns, left out of the hashes of those two sets: every column the tables had keeps its
values.

The "default" set runs the current defaults and hashes every column, counters included:
every built-in algorithm in RN, PL and Urban (10 robots, 2 trials, 60 s) in the paper
regime of the shipped profile and in the ideal regime, plus spatial worlds, several
nests and cars (`default_configs`). `tests/data/default_hashes.json` holds their hashes
as computed before the step's exact speed cuts; a change that means to keep results
must keep them.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import pandas as pd

from opiga_ti.results.hashing import frame_hash

FIRST_VERSION = Path(__file__).resolve().parent / "data" / "first_version_hashes.json"
PER_SIGHTING = Path(__file__).resolve().parent / "data" / "per_sighting_hashes.json"
ALGORITHMS = ("crw", "levy", "opiga", "las", "scaam")
ENVS = ("rn", "urban")
TABLES = ("trials", "robots", "objects", "generations")
TIMING_COLUMNS = ("kernel_s", "python_s", "total_s", "cpu_s", "throughput_robot_steps_per_s")
COUNTER_COLUMNS = (
    "search_path_m",
    "heading_changes",
    "views",
    "draws",
    "turn_draws",
    "recognitions",
)


def check_configs(which: str = "first"):
    """{name: SimConfig} of the check configs of set `which` ("first" or "per_sighting")."""
    if which == "per_sighting":
        return per_sighting_configs()
    if which == "default":
        return default_configs()
    from opiga_ti import SimConfig
    from opiga_ti.config.regimes import PROFILES, in_regime

    first = PROFILES / "paper-per-second.toml"
    configs = {}
    for regime in ("paper", "ideal"):
        for env in ENVS:
            for alg in ALGORITHMS:
                base = SimConfig(
                    env=env, algorithm=alg, n_robots=10, n_trials=2, duration_s=120.0, seed=5
                )
                config = in_regime(base, "paper", first)
                if regime == "ideal":
                    config = in_regime(config, "ideal")
                configs[f"{regime}/{env}/{alg}"] = config
    return configs


def per_sighting_configs():
    """{name: SimConfig}: every built-in algorithm in RN and Urban in the paper regime of
    the per-sighting profile (10 robots, 2 trials, 60 s)."""
    from opiga_ti import SimConfig
    from opiga_ti.config.regimes import PROFILES, in_regime

    profile = PROFILES / "paper-per-sighting.toml"
    return {
        f"paper/{env}/{alg}": in_regime(
            SimConfig(env=env, algorithm=alg, n_robots=10, n_trials=2, duration_s=60.0, seed=5),
            "paper",
            profile,
        )
        for env in ENVS
        for alg in ALGORITHMS
    }


def default_configs():
    """{name: SimConfig}: the current defaults, every built-in algorithm in RN, PL and
    Urban in the paper and ideal regimes (10 robots, 2 trials, 60 s), and wider worlds:
    spatial (RN and Urban, 300 robots), two nests, cars."""
    import dataclasses

    from opiga_ti import SimConfig
    from opiga_ti.config.regimes import in_regime

    configs = {}
    for regime in ("paper", "ideal"):
        for env in ("rn", "pl", "urban"):
            for alg in ALGORITHMS:
                base = SimConfig(
                    env=env, algorithm=alg, n_robots=10, n_trials=2, duration_s=60.0, seed=5
                )
                configs[f"{regime}/{env}/{alg}"] = in_regime(base, regime)
    from opiga_ti.experiments.spec import scaled_layout
    from opiga_ti.world.layouts import LayoutSpec

    wide = scaled_layout(LayoutSpec(), (300 / 15) ** 0.5)  # the paper's density
    for env in ("rn", "urban"):
        for alg in ("crw", "opiga"):
            base = SimConfig(
                env=env, algorithm=alg, n_robots=300, n_trials=1, duration_s=20.0, seed=5,
                spatial="on", start="spread", layout=wide,
            )  # fmt: skip
            configs[f"spatial/{env}/{alg}"] = in_regime(base, "paper")
    urban = SimConfig(env="urban", n_robots=10, n_trials=2, duration_s=60.0, seed=5)
    configs["nests/urban/las"] = in_regime(
        urban.replace(algorithm="las", layout=dataclasses.replace(urban.layout, nests_per_side=2)),
        "paper",
    )
    configs["cars/urban/levy"] = in_regime(
        urban.replace(algorithm="levy", layout=dataclasses.replace(urban.layout, cars=4)), "paper"
    )
    return configs


def table_hash(frame: pd.DataFrame | None, counters: bool = False) -> str:
    if frame is None:
        return "none"
    skip = TIMING_COLUMNS + (() if counters else COUNTER_COLUMNS)
    frame = frame.drop(columns=[c for c in skip if c in frame.columns])
    return frame_hash(frame)


def hashes(which: str = "first") -> dict:
    """{config name: {table: hash}} of every check config of set `which`."""
    from opiga_ti import kernels, simulate

    kernels.init("cpu")
    out = {}
    for name, config in check_configs(which).items():
        result = simulate(config)
        out[name] = {t: table_hash(getattr(result, t), which == "default") for t in TABLES}
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", help="a saved print to compare with")
    parser.add_argument("--set", default="first", choices=("first", "per_sighting", "default"))
    args = parser.parse_args(argv)
    now = hashes(args.set)
    if args.check is None:
        print(json.dumps(now, indent=1, sort_keys=True))
        return 0
    differ = differences(now, json.loads(Path(args.check).read_text()))
    print("\n".join(differ) if differ else f"all {len(now)} configs identical")
    return 1 if differ else 0


def differences(now: dict, saved: dict) -> list[str]:
    """ "config: table" of every table whose hash differs from (or is missing in) `saved`."""
    return [
        f"{name}: {table}"
        for name in sorted(saved)
        for table in TABLES
        if now.get(name, {}).get(table) != saved[name][table]
    ]


if __name__ == "__main__":
    sys.exit(main())
