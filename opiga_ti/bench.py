"""``python -m opiga_ti.bench``: the bench command at its first address (it lives in
`opiga_ti.tools.bench`)."""

import sys

from .tools.bench import main
from .tools.cli import run_cli

__all__ = ["main"]

if __name__ == "__main__":
    sys.exit(run_cli(main))
