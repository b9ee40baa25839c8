"""The one exception type that user-facing commands turn into a one-line error."""


class ConfigError(ValueError):
    """Bad user input: a config value, flag or layout that cannot be used."""
