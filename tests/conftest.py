from pathlib import Path

import pytest

from opiga_ti import kernels
from opiga_ti.controllers import load_plugin

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
SPIRAL = EXAMPLES / "spiral_search.py"
# A controller from outside the package goes through every shared controller test.
load_plugin(str(SPIRAL))


@pytest.fixture(scope="session", autouse=True)
def taichi_cpu():
    """One CPU runtime for the whole session (ti.init resets everything made before it)."""
    kernels.init("cpu")
    yield
