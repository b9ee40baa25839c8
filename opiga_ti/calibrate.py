"""``python -m opiga_ti.calibrate``: the calibrate command at its first address (it lives in
`opiga_ti.tools.calibrate`)."""

import sys

from .core.cli import run_cli
from .tools.calibrate import main

__all__ = ["main"]

if __name__ == "__main__":
    sys.exit(run_cli(main))
