"""illume's exceptions and warnings: one family, each carrying where and what to do."""

from __future__ import annotations

from typing import Optional


class Error(Exception):
    """The base of every error illume raises.

    Attributes:
        message: what is wrong.
        file: the file at fault (a scene, mesh, texture or samples file), or
            None when the value came from Python (an assignment, an array).
        line: the 1-based line in ``file``, where the format has lines, else None.
        fix: what to do about it, or None.
        kind: a short name of the kind of problem (``out-of-range``,
            ``malformed``, ``missing``, ``undefined``, ``memory``, ``output``, ...).
        key: the scene key the error is about (``materials.gold.ks``), if known.
    """

    def __init__(
        self,
        message: str,
        file: Optional[str] = None,
        line: Optional[int] = None,
        fix: Optional[str] = None,
        kind: Optional[str] = None,
        key: Optional[str] = None,
    ) -> None:
        super().__init__(message)
        self.message = message
        self.file = file
        self.line = line
        self.fix = fix
        self.kind = kind
        self.key = key

    def __str__(self) -> str:
        where = ""
        if self.file is not None:
            where = self.file + (f":{self.line}" if self.line is not None else "") + ": "
        elif self.key is not None:
            where = self.key + ": "
        text = where + self.message
        if self.fix:
            text += "\n  fix: " + self.fix
        return text

    def __reduce__(self):
        return (type(self), (self.message, self.file, self.line, self.fix, self.kind, self.key))


class InputError(Error, ValueError):
    """Bad input: a scene file, a mesh, a samples file, an assigned value or
    a render setting that illume refuses (the command line exits 2 for these)."""


class ResourceError(Error):
    """Not enough memory for the render, or an output file that cannot be
    written (the command line exits 1 for these)."""


class IllumeWarning(UserWarning):
    """Something a loader repaired in a file another tool made (SPEC §6):
    the scene renders, with the repair the message describes."""
