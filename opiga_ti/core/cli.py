"""Command-line plumbing shared by every command: one-line errors with exit code 2, the
`--arch`, `--profile` and `--no-progress` options, closed sets of values as `choices=`, old
flag spellings kept as hidden aliases, output paths checked before any work, a closed pipe
ended quietly. (`--plugin` and `--layout` are in `opiga_ti.tools.cli`.)"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from .errors import ArchUnavailable, ConfigError
from .values import ARCHES

ARCH_ENV = "OPIGA_ARCH"
EXIT_USAGE = 2
EXIT_PIPE = 141  # 128 + SIGPIPE, as a C tool killed by a closed pipe reports


class UsageError(Exception):
    """Raised by `fail`: a bad flag or value, reported without a traceback."""


def fail(message: str):
    raise UsageError(message)


class HelpWithDefaults(argparse.HelpFormatter):
    """`--help` gives each option's default where it has one its help does not state."""

    def _get_help_string(self, action):
        text = action.help or ""
        default = action.default
        if default is None or default is False or default in ([], argparse.SUPPRESS):
            return text
        if "default" in text:
            return text
        return f"{text} (default: %(default)s)"


class CommaSeparated(tuple):
    """`choices=` for a flag that takes a comma-separated list ("paper,ideal"): a value is
    in it when every item of its list is."""

    def __contains__(self, value) -> bool:
        return isinstance(value, str) and all(
            tuple.__contains__(self, item.strip()) for item in value.split(",")
        )


NOUNS = {"env": "environment"}  # a flag's name in "unknown ..." messages, where not its own


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose value outside `choices=` is the project's one-line error,
    worded as the Python API words it ("unknown arch 'gpu'; choose one of cpu, cuda, vulkan"),
    the same on every Python version."""

    def _check_value(self, action, value):
        choices = action.choices
        if choices is None or value in choices:
            return
        items = value.split(",") if isinstance(choices, CommaSeparated) else [value]
        bad = next(item.strip() for item in items if item.strip() not in tuple(choices))
        noun = NOUNS.get(action.dest, action.dest.replace("_", " "))
        fail(f"unknown {noun} {bad!r}; choose one of {', '.join(map(str, choices))}")


def make_parser(prog: str, description: str) -> argparse.ArgumentParser:
    """A command's parser: defaults in `--help`, `--version`, and bad flags as one-line
    errors (through `run_cli`)."""
    from .version import __version__

    parser = Parser(prog=prog, description=description, formatter_class=HelpWithDefaults)
    parser.add_argument("--version", action="version", version=f"opiga-ti {__version__}")
    parser.error = fail
    return parser


def add_alias(parser, old: str, dest: str, **kwargs) -> None:
    """Keep `old`, a flag's former spelling, working as a hidden alias of the option
    stored in `dest` (not in `--help` or docs/cli.md); `kwargs` as the option's own."""
    parser.add_argument(old, dest=dest, help=argparse.SUPPRESS, **kwargs)


def add_progress_option(parser) -> None:
    """`--no-progress`: no tqdm bar (bars go to stderr)."""
    parser.add_argument(
        "--no-progress", action="store_true", help="no progress bar (it goes to stderr)"
    )


def add_arch_option(parser) -> None:
    """`--arch`, defaulting to $OPIGA_ARCH or cpu (a bad $OPIGA_ARCH: `check_arch`)."""
    parser.add_argument(
        "--arch",
        default=os.environ.get(ARCH_ENV, "cpu"),
        choices=ARCHES,
        help=f"Taichi backend; a missing GPU is an error (default: ${ARCH_ENV} or cpu)",
    )


def add_profile_option(parser) -> None:
    """`--profile FILE.toml`: the paper regime's profile (`config.regimes.load_profile`)."""
    parser.add_argument(
        "--profile",
        metavar="FILE.toml",
        help="the paper regime's profile (default: the shipped opiga_ti/profiles/paper.toml)",
    )


def add_plugin_option(
    parser, what: str = "register the controllers of this file or module (repeatable)"
) -> None:
    """`--plugin FILE.py|MODULE` (repeatable), imported by `core.plugins.load_plugin`;
    `what` is its help (what the command's plugins register)."""
    parser.add_argument(
        "--plugin", action="append", default=[], metavar="FILE.py|MODULE", help=what
    )


def check_arch(arch: str) -> str:
    """`arch` if Taichi has such a backend; else a UsageError that names $OPIGA_ARCH when
    the value came from it."""
    if arch not in ARCHES:
        source = f" (from ${ARCH_ENV})" if os.environ.get(ARCH_ENV) == arch else ""
        fail(f"unknown arch {arch!r}{source}; choose one of {', '.join(ARCHES)}")
    return arch


def check_output(path, *, folder: bool = False, make_parents: bool = True) -> Path:
    """Fail unless `path` can be written, before any work is done; creates nothing.

    Args:
        path: a file (or, with `folder`, a folder) the command will write.
        folder: the path is a folder (its parents are made when it is written).
        make_parents: missing parent folders will be made; if False they must exist.
    """
    path = Path(path)
    if path.exists():
        if folder != path.is_dir():
            fail(f"{path} exists and is not a {'folder' if folder else 'file'}")
        if not os.access(path, os.W_OK):
            fail(f"{path} cannot be written")
        return path
    ancestor = path.parent
    while not ancestor.exists():
        if not make_parents:
            fail(f"folder {path.parent} does not exist")
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        fail(f"{path} cannot be made: {ancestor} is not a folder")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        fail(f"{path} cannot be made: folder {ancestor} is not writable")
    return path


def run_cli(main, argv=None) -> int:
    """Call main(argv); user errors (bad config, flags, arch, unwritable paths) become one
    'error: ...' line on stderr and exit 2; a closed stdout ends quietly (exit 141)."""
    try:
        code = main(argv)
        sys.stdout.flush()  # inside the try: a reader gone at exit is a closed pipe too
        return code
    except (ConfigError, UsageError, ArchUnavailable) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except BrokenPipeError:
        # The reader went away (`| head`): no message, and no second error when Python
        # flushes stdout at exit.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_PIPE
    except OSError as exc:  # an output folder that cannot be written, a full disk, ...
        print(f"error: {exc.strerror or exc}: {exc.filename or ''}".rstrip(": "), file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(
            "interrupted; finished chunks are kept, run the same command to resume", file=sys.stderr
        )
        return 130
