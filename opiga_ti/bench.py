"""``python -m opiga_ti.bench``: the bench command at its first address (it lives in
`opiga_ti.tools.bench`)."""

import sys

from .core.cli import run_cli
from .tools.bench import main

__all__ = ["main"]

if __name__ == "__main__":
    sys.exit(run_cli(main))
