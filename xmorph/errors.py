"""User-facing errors.

Everything a user can get wrong (a name that does not exist, a malformed YAML, an MJCF that does not compile,
a dataset that does not fit) raises an `XmorphError` with one line that says what and where. The CLI prints that
line and exits with code 2 instead of showing a traceback.
"""

from __future__ import annotations

from collections.abc import Iterable


class XmorphError(Exception):
    """An error caused by the user's input, reported as one clear line."""


class UnknownNameError(XmorphError, KeyError):
    """A registry lookup for a name that is not registered."""

    def __init__(self, kind: str, name: str, known: Iterable[str], plural: str | None = None):
        self.kind, self.name, self.known = kind, name, sorted(known)
        plural = plural or (kind[:-1] + "ies" if kind.endswith("y") else kind + "s")
        super().__init__(f"unknown {kind} {name!r}; registered {plural}: {', '.join(self.known) or '(none)'}")

    def __str__(self) -> str:  # KeyError would otherwise quote the message
        return self.args[0]

    def __reduce__(self):  # pickled by its own arguments, so that a Ray worker's error reaches the driver
        return XmorphError, (self.args[0],)


class SpecError(XmorphError, ValueError):
    """A morphology or maze specification that is malformed; names the file and the field."""

    def __init__(self, source: str, field: str, problem: str):
        self.source, self.field = source, field
        super().__init__(f"{source}: field '{field}': {problem}")

    def __reduce__(self):
        return XmorphError, (self.args[0],)
