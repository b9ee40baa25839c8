"""Importing a plugin: a Python file or an importable module whose import registers
what it defines (controllers, features, experiments, figures, environments)."""

from __future__ import annotations

import importlib
import importlib.util
import sys
from pathlib import Path

from .errors import ConfigError


def load_plugin(spec: str) -> None:
    """Import a plugin: a path to a .py file or an importable module name (once; a file
    becomes the module ``opiga_plugin_<stem>``). Importing it registers what it defines
    (it calls `register_controller`, `register_feature`, `register_experiment`, ...).

    Raises:
        ConfigError: the file is missing, or the module cannot be imported or fails.
    """
    path = Path(spec)
    if spec.endswith(".py"):
        if not path.is_file():
            raise ConfigError(f"plugin {spec} not found")
        name = f"opiga_plugin_{path.stem}"
        if name in sys.modules:
            return
        module_spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(module_spec)
        sys.modules[name] = module
        try:
            module_spec.loader.exec_module(module)
        except ConfigError:
            del sys.modules[name]
            raise
        except Exception as exc:
            del sys.modules[name]
            raise ConfigError(f"plugin {spec} failed to load: {exc}") from None
        return
    try:
        importlib.import_module(spec)
    except ImportError as exc:
        raise ConfigError(f"plugin {spec!r} cannot be imported: {exc}") from None
