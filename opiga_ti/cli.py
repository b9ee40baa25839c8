"""Command-line plumbing: user errors become one line on stderr and exit code 2."""

from __future__ import annotations

import sys

from .errors import ConfigError
from .kernels import ArchUnavailable


class UsageError(Exception):
    """Raised by `fail`: a bad flag or value, reported without a traceback."""


def fail(message: str):
    raise UsageError(message)


def run_cli(main, argv=None) -> int:
    """Call main(argv); user errors (bad config, flags, arch, unwritable paths) become one
    'error: ...' line on stderr and exit 2."""
    try:
        return main(argv)
    except (ConfigError, UsageError, ArchUnavailable) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # an output folder that cannot be written, a full disk, ...
        print(f"error: {exc.strerror or exc}: {exc.filename or ''}".rstrip(": "), file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(
            "interrupted; finished chunks are kept, run the same command to resume", file=sys.stderr
        )
        return 130
