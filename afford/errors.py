"""User-facing errors. The CLI prints these as one line (no traceback) and exits with status 2."""


class AffordError(Exception):
    """A user mistake or unusable input: bad config, bad argument, unreadable file.

    The message must be one line naming the file / key / argument and what was expected.
    """


class ConfigError(AffordError):
    """A config file failed validation."""


class LogError(AffordError):
    """An experience log is missing, not MCAP, or of an unknown schema / version."""
