"""Atomic output: every file rinscov writes appears whole or not at all.

The data goes to a temporary file in the target's folder (same file system,
so :func:`os.replace` is atomic), is flushed to disk and then renamed over
the target; on any failure or interruption (including SIGTERM, which the
command line turns into an exception) the temporary file is removed and an
existing target is left as it was.  Errors name the target, never the
temporary file.
"""
import os
import tempfile
from collections.abc import Callable

from .errors import RinscovError


class OutputError(RinscovError):
    """An output file that cannot be written; the message names it."""


def _target(path: str | os.PathLike[str]) -> tuple[str, str]:
    """``(path, folder)`` after the checks that need no file created."""
    path = os.fspath(path)
    d = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(d):
        raise OutputError(f"cannot write: the folder {d} does not exist", file=path)
    if os.path.isdir(path):
        raise OutputError("cannot write: is a folder", file=path)
    if os.path.exists(path) and not os.access(path, os.W_OK):
        raise OutputError("cannot write: permission denied", file=path)
    return path, d


def check_writable(path: str | os.PathLike[str]) -> str:
    """Check, before any work starts, that ``path`` can be written.

    Parameters
    ----------
    path : str or path-like
        The output file; its folder must exist and be writable, and the path
        must not be a folder.

    Returns
    -------
    str, the path.
    """
    path, d = _target(path)
    try:    # the only sure test of a folder (read-only mounts, sysfs, ACLs) is to create a file in it
        fd, probe = tempfile.mkstemp(dir=d, prefix="." + os.path.basename(path) + ".", suffix=".probe")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise OutputError(f"cannot write in {d} ({exc.strerror or exc})", file=path) from None
    return path


def atomic_write(path: str | os.PathLike[str], write: Callable[[str], object]) -> str:
    """Call ``write(tmp_path)`` and move the result to ``path`` atomically.

    Parameters
    ----------
    path : str or path-like
        The target file.
    write : callable
        Writes the whole file to the temporary path it is given.

    Returns
    -------
    str, the target path.
    """
    path, d = _target(path)      # the temporary file below is itself the test of the folder
    ext = os.path.splitext(path)[1]
    try:
        fd, tmp = tempfile.mkstemp(dir=d, prefix="." + os.path.basename(path) + ".", suffix=".tmp" + ext)
    except OSError as exc:
        raise OutputError(f"cannot write ({exc.strerror or exc})", file=path) from None
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    try:
        os.chmod(tmp, 0o666 & ~umask)     # mkstemp makes 0600 files; give the usual permissions
        write(tmp)
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        _remove(tmp)
        raise OutputError(f"cannot write ({exc.strerror or exc})", file=path) from None
    except BaseException:
        _remove(tmp)
        raise
    return path


def write_atomic(path: str | os.PathLike[str], data: str | bytes) -> str:
    """Write ``data`` (text as UTF-8, or bytes) to ``path`` atomically.

    Parameters
    ----------
    path : str or path-like
        The target file; its folder must exist (never created silently).
    data : str or bytes
        The whole contents.

    Returns
    -------
    str, the target path.
    """
    raw = data.encode("utf-8") if isinstance(data, str) else data

    def write(tmp: str) -> None:
        with open(tmp, "wb") as fh:
            fh.write(raw)
    return atomic_write(path, write)


def _remove(tmp: str) -> None:
    try:
        os.unlink(tmp)
    except FileNotFoundError:
        pass
