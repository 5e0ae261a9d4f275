"""The error every model loader raises for malformed input."""


class ModelError(ValueError):
    """A malformed or inconsistent model; the message says what and where."""
