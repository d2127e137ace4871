"""The one exception of ``native``: C that could not be compiled or loaded."""

from __future__ import annotations


class CompilationError(Exception):
    """A C source could not be compiled, or its library not be loaded: the ``command`` run
    and the compiler's (or loader's) ``stderr``; ``what`` names the code in the message.
    Packages subclass it under their own base class (``solver.hybrid.CompilationError``)."""

    def __init__(self, command: str, stderr: str, what: str = "C") -> None:
        self.command = command
        self.stderr = stderr
        super().__init__(f"compiling {what} failed: {command}\n{stderr}")
