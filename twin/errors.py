"""Errors for bad user input: one class, one message shape, exit code 2.

Every file a user hands over (log, scenario, MJCF, gains) is validated on load. A problem
raises :class:`InputError` naming the file, the field (or line, or topic) and what was
expected. The CLI turns it into ``error: FILE: FIELD: message`` on stderr and exit code 2,
with no traceback (see ``pipeline.cli.main``).
"""

from __future__ import annotations

from os import PathLike
from pathlib import Path


class InputError(Exception):
    """A user-supplied file or value is malformed.

    Args:
        source: the file (or ``"<argument>"``) that is wrong.
        field: the field, column, line (``"line 12"``) or topic that is wrong; may be empty.
        message: what was found and what was expected.
    """

    def __init__(self, source: str | PathLike[str], field: str, message: str) -> None:
        self.source = str(source)
        self.field = field
        self.message = message
        super().__init__(str(self))

    def __str__(self) -> str:
        where = f"{self.source}: {self.field}" if self.field else self.source
        return f"{where}: {self.message}"


def input_file(path: str | PathLike[str], field: str = "") -> Path:
    """``path`` as an input file that can be read: it exists, is not a folder, and this
    process may read it; else :class:`InputError` naming it (and ``field``, the option or
    file field that named it)."""
    import os

    p = Path(path)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise InputError(p, field, "no such file") from None
    except NotADirectoryError:
        raise InputError(p, field, "no such file (a part of the path is a file)") from None
    except OSError as exc:
        raise InputError(p, field, f"cannot read: {exc.strerror or exc}") from None
    import stat

    if stat.S_ISDIR(st.st_mode):
        raise InputError(p, field, "is a folder, expected a file")
    if not os.access(p, os.R_OK):
        raise InputError(p, field, "cannot read: permission denied")
    return p


def read_text(path: str | PathLike[str], field: str = "") -> str:
    """The UTF-8 text of an input file, or :class:`InputError` naming it."""
    p = input_file(path, field)
    try:
        return p.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise InputError(p, field, "not a UTF-8 text file") from None
    except OSError as exc:
        raise InputError(p, field, f"cannot read: {exc.strerror or exc}") from None


def read_toml(path: str | PathLike[str], field: str = "") -> dict:
    """Parse a user's TOML file, or raise :class:`InputError` naming it and what is wrong."""
    import tomllib

    text = read_text(path, field)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(path, field, f"not valid TOML ({exc})") from None
