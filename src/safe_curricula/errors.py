"""User-facing errors: the CLI prints these as one line and exits with status 2."""


class UserError(Exception):
    """Bad input from the user (config, names, files); the message says what and how to fix it."""


class ConfigError(UserError):
    """A config field is unknown, mistyped or out of range; the message names the field."""


class CheckpointError(UserError):
    """A checkpoint is missing, corrupt or belongs to another config."""
