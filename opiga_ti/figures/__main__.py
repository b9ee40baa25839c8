"""``python -m opiga_ti.figures RUN_DIR``: draw a run folder's figures and report."""

import sys

from ..core.cli import run_cli
from .build import main

if __name__ == "__main__":
    sys.exit(run_cli(main))
