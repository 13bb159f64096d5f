"""Write outputs all-or-nothing, to regular files only, and say in one line when it fails.

:func:`atomic_write` picks the way by what the target *is* (:func:`classify`):

* ``-``, or a path that is this process's stdout or stderr (``/dev/stdout``, ``/dev/fd/1``,
  a file the shell redirected stdout to): written to that stream, never opened anew;
* a regular file, or nothing yet: a temporary file beside it (``.NAME.XXXX.tmp``),
  fsynced, then renamed over it — so a crash, a full disk or a signal never leaves a
  half-written output, and the old file stays as it was until the new one is complete. A
  symbolic link is followed: the file it points to is replaced, the link is kept;
* a character device or a FIFO (``/dev/null``, a named pipe): written straight through —
  never replaced by a regular file; a FIFO with no reader is refused at once instead of
  blocking;
* a directory, a block device, a socket, a path under a regular file: refused.

Inside :func:`staged` (the CLI runs every command in one) the renames wait for the end of
the block, so that a command leaves all its outputs or none.

Every failure — ENOSPC, EROFS, EACCES, EISDIR, EDQUOT, … — raises
:class:`twin.errors.InputError` naming the path (and the option, given ``field``) with the
system's reason: one line for the CLI, exit code 2. The temporary file is removed on any
exception, SIGTERM and SIGHUP included (:mod:`twin.interrupts`), and :func:`remove_temps`
removes any that a signal caught between two statements. A signal that was received but
swallowed by a library stops the rename (:func:`twin.interrupts.raise_if_pending`).
"""

from __future__ import annotations

import atexit
import contextlib
import errno
import os
import stat
import sys
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO

from wheelchair_twin.twin import interrupts
from wheelchair_twin.twin.errors import InputError

STDOUT = "-"

#: temporary files that exist right now (removed by :func:`remove_temps`)
_LIVE: set[str] = set()
#: FIFOs opened for writing ahead of the work (:func:`hold_fifo`): path → fd
_HELD: dict[str, int] = {}
class Stage:
    """Finished temp files waiting for their rename (:func:`staged`)."""

    def __init__(self) -> None:
        self.files: list[tuple[str, Path]] = []

    def commit(self) -> None:
        """Rename every waiting file into place, signals held back meanwhile."""
        with _signals_blocked():
            while self.files:
                tmp, real = self.files[0]
                try:
                    os.replace(tmp, real)
                except OSError as exc:
                    raise _write_error(real, "", exc) from None
                _LIVE.discard(tmp)
                self.files.pop(0)

    def discard(self) -> None:
        """Remove every waiting file."""
        for tmp, _ in self.files:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
            _LIVE.discard(tmp)
        self.files.clear()


_STAGE: dict = {"stage": None, "off": False}


@contextlib.contextmanager
def staged(commit: bool = True) -> Iterator[Stage]:
    """Inside, finished files wait: with ``commit``, they are all renamed into place when
    the block ends normally and no signal came in (all or none); whatever is still waiting
    on the way out — after an exception, a signal, or without ``commit`` unless the block
    called :meth:`Stage.commit` — is removed. The CLI runs each command so, and a command
    interrupted or failing while it writes its third output leaves none of them. Streams
    (stdout, devices, FIFOs) cannot wait and are written as they come. A nested block
    joins the outer one."""
    if _STAGE["stage"] is not None:
        yield _STAGE["stage"]
        return
    stage = _STAGE["stage"] = Stage()
    try:
        yield stage
        if commit:
            interrupts.raise_if_pending()
            stage.commit()
    finally:
        _STAGE["stage"] = None
        stage.discard()


@contextlib.contextmanager
def unstaged() -> Iterator[None]:
    """Inside, files are renamed into place as soon as they are complete, also within
    :func:`staged` (for a scratch file that is read back at once)."""
    old, _STAGE["off"] = _STAGE["off"], True
    try:
        yield
    finally:
        _STAGE["off"] = old


@dataclass(frozen=True)
class Target:
    """What a path to write is: ``kind`` is ``stdout``, ``stderr``, ``file`` (a regular
    file or nothing yet; ``path`` is where it really is, links followed), ``device`` or
    ``fifo`` (written straight through)."""

    kind: str
    path: Path | None


def _same_file(st: os.stat_result, fd: int) -> bool:
    try:
        other = os.fstat(fd)
    except OSError:
        return False
    return (st.st_dev, st.st_ino) == (other.st_dev, other.st_ino)


def _reason(exc: OSError) -> str:
    name = errno.errorcode.get(exc.errno or 0, "")
    text = exc.strerror or str(exc)
    return f"{text} ({name})" if name else text


def classify(path: str | os.PathLike[str], field: str = "", *, check_parent: bool = True
             ) -> Target:
    """What writing to ``path`` would do, or :class:`InputError` if it cannot be written.

    Nothing is created. With ``check_parent``, a path that does not exist yet must lie in
    a folder that exists or can be made (its first existing ancestor is a folder that this
    process may write), so that an unwritable place fails now, not after the work.
    """
    raw = os.fspath(path)
    if raw == STDOUT:
        return Target("stdout", None)
    p = Path(raw)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        st = None
    except NotADirectoryError:
        raise InputError(p, field, f"cannot write: {_first_file_ancestor(p)} is a file, "
                         "not a folder") from None
    except OSError as exc:
        raise InputError(p, field, f"cannot write: {_reason(exc)}") from None
    if st is not None:
        if _same_file(st, 1):
            return Target("stdout", None)
        if _same_file(st, 2):
            return Target("stderr", None)
        mode = st.st_mode
        if stat.S_ISDIR(mode):
            raise InputError(p, field, "cannot write: it is a folder; name a file in it")
        if stat.S_ISCHR(mode):
            return Target("device", p)
        if stat.S_ISFIFO(mode):
            return Target("fifo", p)
        if not stat.S_ISREG(mode):
            what = "a block device" if stat.S_ISBLK(mode) else "a socket" if \
                stat.S_ISSOCK(mode) else "not a regular file"
            raise InputError(p, field, f"cannot write: it is {what}; outputs go to regular "
                             "files, character devices or FIFOs")
        real = Path(os.path.realpath(p))
        if not os.access(real, os.W_OK):
            raise InputError(p, field, f"cannot write: {_access_reason(real)}")
        _check_folder(p, real.parent, field)
        return Target("file", real)
    real = Path(os.path.realpath(p))  # a dangling link: its target is what gets made
    if check_parent:
        _check_folder(p, real.parent, field)
    return Target("file", real)


def _first_file_ancestor(p: Path) -> Path:
    for a in [p, *p.parents]:
        if a.exists() and not a.is_dir():
            return a
    return p.parent


def _access_reason(p: Path) -> str:
    """Why ``p`` is not writable: a read-only file system, or permissions."""
    try:
        st = os.statvfs(p)
        if st.f_flag & os.ST_RDONLY:
            return "Read-only file system (EROFS)"
    except OSError:
        pass
    return "Permission denied (EACCES)"


def _check_folder(p: Path, folder: Path, field: str) -> None:
    """``folder`` exists and is writable, or can be made: its first existing ancestor is
    a writable folder."""
    a = folder
    while not a.exists():
        if a.parent == a:
            break
        a = a.parent
    if not a.is_dir():
        raise InputError(p, field, f"cannot write: {a} is a file, not a folder")
    if not os.access(a, os.W_OK | os.X_OK):
        raise InputError(p, field, f"cannot write in {a}: {_access_reason(a)}")


def check_folder(path: str | os.PathLike[str], field: str = "") -> Path:
    """An output folder (``--report DIR``): it exists and is writable, or can be made.
    Nothing is created. Returns the path."""
    p = Path(path)
    if os.fspath(path) == STDOUT:
        raise InputError("<argument>", field, "names a folder; '-' (stdout) cannot hold "
                         "several files")
    if p.exists():
        if not p.is_dir():
            raise InputError(p, field, "cannot write: it is a file, not a folder")
        if not os.access(p, os.W_OK | os.X_OK):
            raise InputError(p, field, f"cannot write in it: {_access_reason(p)}")
        return p
    try:
        _check_folder(p, p, field)
    except InputError:
        raise
    except OSError as exc:
        raise InputError(p, field, f"cannot write: {_reason(exc)}") from None
    return p


def _signals_blocked():
    """SIGINT/SIGTERM/SIGHUP held back, delivered at the end (:func:`interrupts.held`)."""
    return interrupts.held()


def remove_temps() -> None:
    """Remove the temporary files of writes that did not finish (the CLI calls it on the
    way out; it is also registered with :mod:`atexit`)."""
    for tmp in list(_LIVE):
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        _LIVE.discard(tmp)


atexit.register(remove_temps)


class _Unclosed:
    """A standard stream handed to a ``with`` body that must not close it."""

    def __init__(self, stream: IO) -> None:
        self._s = stream

    def __getattr__(self, name):
        return getattr(self._s, name)

    def write(self, data):
        return self._s.write(data)

    def close(self) -> None:
        self._s.flush()


def _write_error(path, field: str, exc: OSError) -> InputError:
    return InputError(path, field, f"cannot write: {_reason(exc)}")


def _ours(exc: BaseException) -> bool:
    """An OSError of writing to the file object (those carry no file name), not one of
    the body reading some other file."""
    return isinstance(exc, OSError) and exc.errno is not None and exc.filename is None


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike[str], mode: str = "w", *, field: str = "",
                 **kwargs) -> Iterator[IO]:
    """Open ``path`` for writing the way its kind asks (module doc); on success the output
    is complete, on any exception nothing of it is left (a stream may have received part).

    Args:
        path: the target, ``-`` for stdout.
        mode: ``"w"`` (text) or ``"wb"``.
        field: the option that named the path (``--json``), for the error message.
        kwargs: passed to :func:`open` (``encoding``, ``newline``).
    """
    target = classify(path, field, check_parent=False)
    if target.kind in ("stdout", "stderr"):
        stream = sys.stdout if target.kind == "stdout" else sys.stderr
        stream.flush()
        out = stream.buffer if "b" in mode else stream
        try:
            yield _Unclosed(out)
            out.flush()
        except OSError as exc:
            if _ours(exc):
                raise _write_error(path, field, exc) from None
            raise
        return
    if target.kind in ("device", "fifo"):
        with _open_stream(target.path, mode, field, **kwargs) as fh:
            yield fh
        return
    real = target.path
    try:
        real.parent.mkdir(parents=True, exist_ok=True)
        with _signals_blocked():
            fd, tmp = tempfile.mkstemp(prefix=f".{real.name}.", suffix=".tmp", dir=real.parent)
            _LIVE.add(tmp)
    except OSError as exc:
        raise _write_error(path, field, exc) from None
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; a log or report is for sharing
        with os.fdopen(fd, mode, **kwargs) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        interrupts.raise_if_pending()  # a signal that a library swallowed: no output
        if _STAGE["stage"] is not None and not _STAGE["off"]:
            _STAGE["stage"].files.append((tmp, real))
            return
        os.replace(tmp, real)
        _LIVE.discard(tmp)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        _LIVE.discard(tmp)
        if _ours(exc) or (isinstance(exc, OSError) and exc.filename in (tmp, str(real))):
            raise _write_error(path, field, exc) from None
        raise


def _open_nonblocking(path: Path, field: str) -> int:
    try:
        return os.open(path, os.O_WRONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        if exc.errno == errno.ENXIO:
            raise InputError(path, field, "cannot write: a FIFO with no reader") from None
        raise _write_error(path, field, exc) from None


def hold_fifo(path: str | os.PathLike[str], field: str = "") -> None:
    """Open the FIFO ``path`` for writing now — before the work — and keep it open for the
    write at the end: a FIFO that nobody reads fails at once (opening and closing it to
    test would send its reader an end of file)."""
    key = os.path.realpath(path)
    if key not in _HELD:
        _HELD[key] = _open_nonblocking(Path(path), field)


@contextlib.contextmanager
def _open_stream(path: Path, mode: str, field: str, **kwargs) -> Iterator[IO]:
    """A character device or FIFO opened for writing as it is (no temp file, no rename)."""
    fd = _HELD.pop(os.path.realpath(path), None)
    if fd is None:
        fd = _open_nonblocking(path, field)
    try:
        os.set_blocking(fd, True)
        fh = os.fdopen(fd, mode, **kwargs)
    except OSError as exc:
        os.close(fd)
        raise _write_error(path, field, exc) from None
    try:
        with fh:
            yield fh
            fh.flush()
    except OSError as exc:
        if _ours(exc):
            raise _write_error(path, field, exc) from None
        raise


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes, *, field: str = "") -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_write(path, "wb", field=field) as fh:
        fh.write(data)


def atomic_write_text(path: str | os.PathLike[str], text: str, *, field: str = "") -> None:
    """Write ``text`` to ``path`` atomically (UTF-8)."""
    with atomic_write(path, "w", encoding="utf-8", field=field) as fh:
        fh.write(text)
