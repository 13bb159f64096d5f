"""Errors for bad user input: one class, one message shape, exit code 2.

Every file a user hands over (log, scenario, MJCF, gains) is validated on load. A problem
raises :class:`InputError` naming the file, the field (or line, or topic) and what was
expected. The CLI turns it into ``error: FILE: FIELD: message`` on stderr and exit code 2,
with no traceback (see ``pipeline.cli.main``).
"""

from __future__ import annotations

from os import PathLike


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


def read_toml(path: str | PathLike[str]) -> dict:
    """Parse a user's TOML file, or raise :class:`InputError` naming it and what is wrong."""
    import tomllib
    from pathlib import Path

    p = Path(path)
    if not p.exists():
        raise InputError(p, "", "no such file")
    try:
        return tomllib.loads(p.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise InputError(p, "", f"not valid TOML ({exc})") from None
    except UnicodeDecodeError:
        raise InputError(p, "", "not a UTF-8 text file") from None
