"""The tests' compile settings (tests/conftest.py: Taichi's CFG passes off, brief
compile-error notes) change no result: a run compiled with Taichi's defaults, in a
process of its own, gives the tables this process gives."""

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


# Full runs only: tests/config/test_regimes.py covers the same in CI, comparing 30 configs
# (every built-in algorithm, RN and Urban, both regimes) run under the tests' settings
# with hashes `python -m tests.result_hashes` saved under Taichi's defaults.
@pytest.mark.long
@pytest.mark.slow
def test_the_default_compile_gives_the_tests_tables(tmp_path):
    assert os.environ["TI_CFG_OPTIMIZATION"] == "0"
    ours = simulate(SimConfig.paper(**CONFIG))
    defaults = {"TI_CFG_OPTIMIZATION": "1", "OPIGA_TAICHI_EXCERPTS": "1"}
    env = {**os.environ, **defaults, "TI_OFFLINE_CACHE_FILE_PATH": str(tmp_path)}
    out = subprocess.run(
        [sys.executable, "-c", SCRIPT],
        capture_output=True, text=True, env=env, check=True, cwd=Path(__file__).parent.parent,
    )  # fmt: skip
    theirs = json.loads(out.stdout.strip().splitlines()[-1])
    assert theirs == {t: table_hash(getattr(ours, t)) for t in TABLES}
    assert ours.trials["collisions"].sum() > 0 and ours.trials["pickups"].sum() > 0


@pytest.mark.skipif(
    os.environ.get("OPIGA_TAICHI_EXCERPTS") != "0", reason="Taichi's full notes asked for"
)
def test_a_compile_error_still_names_its_file_line_and_kernel():
    from opiga_ti.kernels.backend import ti

    @ti.kernel
    def broken() -> ti.i32:
        return no_such_name  # noqa: F821

    with pytest.raises(Exception, match="no_such_name") as raised:
        broken()
    source = Path(__file__).read_text().splitlines()
    line = next(k for k, text in enumerate(source, 1) if "return no_such_name" in text)
    message = str(raised.value)
    assert f'File "{__file__}", line {line}, in broken:' in message
    assert "^" not in message  # the brief note: no source excerpt under it


def test_a_bad_excerpts_setting_is_refused(monkeypatch):
    from opiga_ti.kernels import backend

    from opiga_ti.core.errors import ArchUnavailable

    monkeypatch.setenv("OPIGA_TAICHI_EXCERPTS", "yes")
    with pytest.raises(ArchUnavailable, match="OPIGA_TAICHI_EXCERPTS must be 0 or 1"):
        backend.brief_source_notes()
