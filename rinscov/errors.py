"""The one root of every error rinscov raises for bad input.

:class:`RinscovError` is a :class:`ValueError`; every module's own error
class (``UnitError``, ``SchemeError``, ``ModelFileError``, ``ScenarioError``,
...) derives from it.  The command line turns exactly this class into one
line on stderr and exit status 2; anything else is a bug and shows as one.

Where the problem sits in a file, the error carries the file, the key (a
dotted path such as ``scenario.duration`` or ``segment[2].angle``) and what
was expected; its text is ``"FILE: KEY: message"``.
"""
import os


class RinscovError(ValueError):
    """Bad input: a file, a key, an option or a value rinscov cannot use.

    Parameters
    ----------
    message : str
        What is wrong and what was expected.
    file : str or path-like, optional
        The file the problem is in.
    key : str, optional
        Dotted key inside the file (``vehicle.pitch``) or an option name
        (``--rate``).
    expected : str, optional
        What would have been accepted, for programs that read the error.
    """

    def __init__(self, message: str, *, file: str | os.PathLike[str] | None = None, key: str | None = None,
                 expected: str | None = None) -> None:
        super().__init__(message)
        self.message = message
        self.file = None if file is None else str(file)
        self.key = key
        self.expected = expected

    def __str__(self) -> str:
        parts = [p for p in (self.file, self.key) if p]
        return ": ".join(parts + [self.message])
