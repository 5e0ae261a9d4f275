"""The error every model loader raises for malformed input."""

from ltlrl.errors import LtlrlError


class ModelError(LtlrlError, ValueError):
    """A malformed or inconsistent model; the message says what and where."""


class MissingConstantsError(ModelError):
    """A PRISM model with constants left undefined; ``names`` lists them, ``where`` is
    the file. The message gives the Python syntax; the command line says ``--const``."""

    def __init__(self, where: str, names: list[str]):
        self.where, self.names = where, list(names)
        super().__init__(
            f"{where}: {self.what()}: give {self.pronoun()} a value (constants='{self.example()}')"
        )

    def what(self) -> str:
        return f"undefined constant{'s' * (len(self.names) > 1)} {', '.join(self.names)}"

    def pronoun(self) -> str:
        return "them" if len(self.names) > 1 else "it"

    def example(self) -> str:
        return ",".join(f"{n}=..." for n in self.names)
