"""The tests' compile setting (tests/conftest.py: Taichi's CFG passes off) changes no
result: a run compiled with Taichi's default, in a process of its own, gives the tables
this process gives."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from opiga_ti import SimConfig, simulate

from .result_hashes import table_hash

TABLES = ("trials", "robots", "objects", "generations")
CONFIG = {"env": "urban", "algorithm": "crw", "n_robots": 10, "n_trials": 2, "duration_s": 30.0}
SCRIPT = f"""
import json
from opiga_ti import SimConfig, simulate
from tests.result_hashes import table_hash
r = simulate(SimConfig.paper(**{CONFIG!r}))
print(json.dumps({{t: table_hash(getattr(r, t)) for t in {TABLES!r}}}))
"""


@pytest.mark.slow
def test_the_default_compile_gives_the_tests_tables(tmp_path):
    assert os.environ["TI_CFG_OPTIMIZATION"] == "0"
    ours = simulate(SimConfig.paper(**CONFIG))
    env = {**os.environ, "TI_CFG_OPTIMIZATION": "1", "TI_OFFLINE_CACHE_FILE_PATH": str(tmp_path)}
    out = subprocess.run(
        [sys.executable, "-c", SCRIPT],
        capture_output=True, text=True, env=env, check=True, cwd=Path(__file__).parent.parent,
    )  # fmt: skip
    theirs = json.loads(out.stdout.strip().splitlines()[-1])
    assert theirs == {t: table_hash(getattr(ours, t)) for t in TABLES}
    assert ours.trials["collisions"].sum() > 0 and ours.trials["pickups"].sum() > 0
