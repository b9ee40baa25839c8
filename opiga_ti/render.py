"""``python -m opiga_ti.render``: the render command at its first address (it lives in
`opiga_ti.tools.render`)."""

import sys

from .core.cli import run_cli
from .tools.render import main

__all__ = ["main"]

if __name__ == "__main__":
    sys.exit(run_cli(main))
