import pytest

from opiga_ti import kernels


@pytest.fixture(scope="session", autouse=True)
def taichi_cpu():
    """One CPU runtime for the whole session (ti.init resets everything made before it)."""
    kernels.init("cpu")
    yield
