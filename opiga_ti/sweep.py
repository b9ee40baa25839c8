"""``python -m opiga_ti.sweep``: the sweep command at its first address (it lives in
`opiga_ti.tools.sweep`)."""

import sys

from .core.cli import run_cli
from .tools.sweep import main, run

__all__ = ["main", "run"]

if __name__ == "__main__":
    sys.exit(run_cli(main))
