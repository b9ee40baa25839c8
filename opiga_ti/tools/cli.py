"""The command-line options that load extensions: `--plugin` (controllers from a file or
module) and `--layout` (a layout file run as an environment). The rest of the plumbing is
`opiga_ti.core.cli`."""

from __future__ import annotations

from ..controllers import load_plugins
from ..world.environments import environment_from_file


def add_plugin_option(parser) -> None:
    """`--plugin` (repeatable): modules that register controllers (`load_plugins`)."""
    parser.add_argument(
        "--plugin",
        action="append",
        default=[],
        metavar="FILE.py|MODULE",
        help="register the controllers of this file or module (repeatable)",
    )


def add_extension_options(parser) -> None:
    """`--plugin` and `--layout FILE.json` (repeatable): a layout file run as an
    environment named after it (`load_extensions`)."""
    add_plugin_option(parser)
    parser.add_argument(
        "--layout",
        action="append",
        default=[],
        metavar="FILE.json",
        help="run on this layout file, an environment named after the file (repeatable)",
    )


def load_extensions(args) -> tuple[list[str], list[str]]:
    """Import the plugins and register the layout files of `add_extension_options`;
    returns the plugins as a manifest records them and the layouts' environment names."""
    layouts = [environment_from_file(path).name for path in args.layout]
    return load_plugins(args.plugin), layouts
