"""Exceptions that reach the user as one clear line (the CLI prints them, exit 2)."""


class RubdynError(Exception):
    """Base of every error rubdyn reports to a user."""


class ConfigError(RubdynError, ValueError):
    """Bad input: names the field and the allowed range."""
