"""Values every layer uses: strict config values and TOML, the counter-based random
streams' numpy twin, `ConfigError`, the version. Imports nothing else of the package."""
