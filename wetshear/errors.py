"""Error types that the command line turns into one clear sentence (exit status 2 or 1)."""

from __future__ import annotations


class WetshearError(Exception):
    """Base class of the errors wetshear reports without a traceback."""

    exit_code = 1


class InputError(WetshearError):
    """Bad user input (campaign file, parameter, command-line value): exit status 2.

    Parameters
    ----------
    message : str
        What is wrong, in one sentence.
    file : str, optional
        The file the input came from.
    key : str, optional
        Dotted key path inside the file, e.g. ``grid.I.logspace``.
    value : object, optional
        The offending value.
    allowed : str, optional
        What would be accepted.
    hint : str, optional
        e.g. a did-you-mean suggestion.
    """

    exit_code = 2

    def __init__(self, message: str, *, file: str | None = None, key: str | None = None,
                 value: object = None, allowed: str | None = None, hint: str | None = None):
        self.message = message
        self.file = file
        self.key = key
        self.value = value
        self.allowed = allowed
        self.hint = hint
        super().__init__(self.sentence())

    def sentence(self) -> str:
        where = []
        if self.file:
            where.append(str(self.file))
        if self.key:
            where.append(f"key '{self.key}'")
        text = (": ".join([", ".join(where), self.message]) if where else self.message)
        if self.value is not None:
            text += f" (got {self.value!r})"
        if self.allowed:
            text += f"; allowed: {self.allowed}"
        if self.hint:
            text += f"; {self.hint}"
        return text if text.endswith((".", "?", "!")) else text + "."


class RunFailure(WetshearError):
    """A simulation failed physically or numerically (NaN, blow-up, overlap beyond a bound)."""

    exit_code = 1
