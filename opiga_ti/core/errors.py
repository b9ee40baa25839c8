"""The exceptions that user-facing commands turn into a one-line error."""


class ConfigError(ValueError):
    """Bad user input: a config value, flag, layout, seed, profile or plugin that cannot
    be used.

    Raised by `SimConfig` (and its sections), `simulate`, `in_regime`,
    `register_controller` and the sweep; its message names the field or flag and what it
    accepts (docs/bad-inputs.md lists them). The commands print it as one
    ``error: <message>`` line and exit with status 2. A `ValueError` subclass.
    """


class ArchUnavailable(RuntimeError):
    """The requested backend cannot start on this machine."""
