"""The random streams: one table (opiga_ti.core.rng), no two kinds of draw on one stream."""

import pytest
from opiga_ti.kernels import codes

from opiga_ti import ConfigError, SimConfig
from opiga_ti.controllers.opiga import GENES
from opiga_ti.core import rng


def _streams() -> dict[str, int]:
    return {k: v for k, v in vars(rng).items() if k.startswith("S_") and isinstance(v, int)}


def test_every_stream_is_its_own_and_the_kernels_read_the_same_table():
    streams = _streams()
    kernel = {k: v for k, v in vars(codes).items() if k.startswith("S_")}
    assert kernel and all(streams[k] == v for k, v in kernel.items())
    # The ranges each base opens (a base plus a gene or a bit index) do not meet.
    max_bits = 30  # the most bits a gene may have (config.validate)
    with pytest.raises(ConfigError, match="2..30"):
        SimConfig(opiga={"speed_bits": max_bits + 1})
    taken = []
    for name, base in streams.items():
        if name in ("S_GA_INIT", "S_GA_MUTATE"):
            taken.append(range(base, base + 100 * (len(GENES) - 1) + max_bits))
        elif name == "S_GA_CUT":
            taken.append(range(base, base + len(GENES)))
        elif name == "S_RECOGNISE":
            taken.append(range(base, 2**32))  # + object index
        else:
            taken.append(range(base, base + 1))
    taken.sort(key=lambda r: r.start)
    assert all(a.stop <= b.start for a, b in zip(taken, taken[1:], strict=False))
