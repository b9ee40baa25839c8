"""The one place that imports Taichi and starts its runtime.

Keeping `import taichi as ti` here keeps a switch to a maintained fork small.
"""

import os

os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "0")
os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")

import taichi as ti  # noqa: E402
from taichi.lang.field import Field  # noqa: E402, F401
from taichi.lang.matrix import MatrixField  # noqa: E402, F401

ARCHES = ("cpu", "cuda", "vulkan")
_state = {"arch": None, "threads": None}


class ArchUnavailable(RuntimeError):
    """The requested backend cannot start on this machine."""


def init(arch: str = "cpu", threads: int | None = None) -> None:
    """Start the Taichi runtime once per process (a second call with the same arch is free).

    Args:
        arch: "cpu", "cuda" or "vulkan"; never a silent fallback to another backend.
        threads: CPU worker threads (None: Taichi's default, all cores).
    """
    if arch not in ARCHES:
        raise ValueError(f"unknown arch {arch!r}; choose one of {', '.join(ARCHES)}")
    if _state["arch"] == arch and _state["threads"] == threads:
        return
    if _state["arch"] is not None:
        raise RuntimeError(
            f"Taichi already runs on {_state['arch']} with threads={_state['threads']}; "
            "one backend per process"
        )
    kwargs = {"offline_cache": True, "random_seed": 0, "default_fp": ti.f32}
    if threads is not None:
        kwargs["cpu_max_num_threads"] = int(threads)
    target = {"cpu": ti.cpu, "cuda": ti.cuda, "vulkan": ti.vulkan}[arch]
    try:
        ti.init(arch=target, enable_fallback=False, log_level=ti.ERROR, **kwargs)
    except RuntimeError as exc:
        raise ArchUnavailable(
            f"arch {arch!r} is not available on this machine ({exc}); use --arch cpu"
        ) from None
    actual = ti.lang.impl.current_cfg().arch
    if actual != target:
        raise ArchUnavailable(f"arch {arch!r} is not available on this machine; use --arch cpu")
    _state.update(arch=arch, threads=threads)


def current_arch() -> str | None:
    """The arch the runtime was started with, or None before `init`."""
    return _state["arch"]
