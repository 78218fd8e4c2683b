"""Reading TOML model files safely, and the checks every loader shares.

Only regular files of bounded size are read (a FIFO, a device such as
``/dev/zero``, a directory or a multi-megabyte file is refused before
reading); the text must be UTF-8; nesting is bounded.  Every problem is a
:class:`ModelFileError` naming the file (and the key where there is one).
"""
import os
import stat
import tomllib
from collections.abc import Callable, Collection, Iterable, Mapping
from pathlib import Path
from typing import Any, TypeVar, overload

from ..errors import RinscovError

T = TypeVar("T")

MAX_FILE_BYTES = 1 << 20
"""Largest model file read (1 MiB; the built-in ones are a few kB)."""
MAX_DEPTH = 12
"""Deepest nesting of tables and arrays accepted in a model file."""
TOP_TABLES = ("imu", "scheme", "schedule", "scenario", "log")
"""The kinds of model file, each named by its one top table."""


class ModelFileError(RinscovError):
    """A model file that cannot be used; the message says where and why."""


def read_toml(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Parsed TOML of ``path``.

    Parameters
    ----------
    path : str or path-like
        A regular file of at most :data:`MAX_FILE_BYTES`, UTF-8 TOML.

    Returns
    -------
    dict, the parsed document.

    Raises
    ------
    ModelFileError
        Missing, not a regular file, too large, not UTF-8, broken TOML or
        nested deeper than :data:`MAX_DEPTH`.
    """
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise ModelFileError("no such file", file=path) from None
    except OSError as exc:
        raise ModelFileError(f"cannot read ({exc.strerror or exc})", file=path) from None
    if stat.S_ISDIR(st.st_mode):
        raise ModelFileError("is a directory, expected a TOML file", file=path)
    if not stat.S_ISREG(st.st_mode):
        raise ModelFileError("is not a regular file (a pipe, socket or device), expected a TOML file", file=path)
    if st.st_size > MAX_FILE_BYTES:
        raise ModelFileError(f"{st.st_size} bytes, larger than the {MAX_FILE_BYTES} bytes a model file may have",
                             file=path)
    try:
        with open(path, "rb") as fh:
            raw = fh.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise ModelFileError(f"cannot read ({exc.strerror or exc})", file=path) from None
    if len(raw) > MAX_FILE_BYTES:
        raise ModelFileError(f"larger than the {MAX_FILE_BYTES} bytes a model file may have", file=path)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ModelFileError(f"not UTF-8 text (byte {exc.start}): expected a TOML file", file=path) from None
    if "\x00" in text:
        raise ModelFileError("contains NUL bytes: a binary file, expected a TOML file", file=path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ModelFileError(f"broken TOML: {exc}", file=path) from None
    except RecursionError:
        raise ModelFileError(f"nested deeper than {MAX_DEPTH} levels", file=path) from None
    _check_depth(data, path)
    return data


def _check_depth(data: dict[str, Any], path: str | os.PathLike[str]) -> None:
    stack: list[tuple[object, int]] = [(data, 0)]
    while stack:
        node, depth = stack.pop()
        if depth > MAX_DEPTH:
            raise ModelFileError(f"nested deeper than {MAX_DEPTH} levels", file=path)
        if isinstance(node, dict):
            stack.extend((v, depth + 1) for v in node.values())
        elif isinstance(node, list):
            stack.extend((v, depth + 1) for v in node)


def kind_of_data(data: dict[str, Any], path: str | os.PathLike[str]) -> str:
    """The kind of a parsed model file: its one top table.

    Parameters
    ----------
    data : dict
        The parsed file (:func:`read_toml`).
    path : str or path-like
        The file, for the message.

    Returns
    -------
    str, one of :data:`TOP_TABLES`.
    """
    kinds = [k for k in TOP_TABLES if k in data]
    if len(kinds) != 1:
        raise ModelFileError(f"expected exactly one of the tables {', '.join('[' + k + ']' for k in TOP_TABLES)}; "
                             f"found {', '.join('[' + k + ']' for k in kinds) or 'none'}", file=path)
    if not isinstance(data[kinds[0]], dict):
        raise ModelFileError(f"{kinds[0]}: expected a table [{kinds[0]}], got {type(data[kinds[0]]).__name__}",
                             file=path)
    return kinds[0]


def kind_of(path: str | os.PathLike[str]) -> str:
    """``"imu"``, ``"scheme"``, ``"schedule"``, ``"scenario"`` or ``"log"``: the
    kind of the model file ``path`` (reads it; see :func:`kind_of_data`).

    Parameters
    ----------
    path : str or path-like
        A model file; it must hold exactly one of those top-level tables.
    """
    return kind_of_data(read_toml(path), path)


def expect_kind(data: dict[str, Any], path: str | os.PathLike[str], expected: str) -> None:
    """Raise when a parsed file that lacks the top table ``[expected]`` is a
    model file of another kind (a clearer message than its unknown keys).

    Parameters
    ----------
    data : dict
        The parsed file.
    path : str or path-like
        The file, for the message.
    expected : str
        The kind wanted (one of :data:`TOP_TABLES`).
    """
    if expected in data:
        return
    other = [k for k in TOP_TABLES if k in data]
    if other:
        raise ModelFileError(f"is a [{other[0]}] file, expected a [{expected}] file", file=path)


def check_keys(table: object, allowed: Collection[str], where: str, required: Iterable[str] = ()) -> None:
    """Raise unless ``table`` is a table with only ``allowed`` keys and every
    ``required`` one.

    Parameters
    ----------
    table : object
        The value found at ``where``.
    allowed, required : iterable of str
        Permitted and mandatory keys.
    where : str
        ``"FILE: key"`` of the table, for messages.
    """
    if not isinstance(table, dict):
        raise ModelFileError(f"{where}: expected a table, got {type(table).__name__} {table!r:.40}")
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        raise ModelFileError(f"{where}: unknown key(s) {', '.join(unknown)}; "
                             f"allowed: {', '.join(sorted(allowed))}")
    missing = [k for k in required if k not in table]
    if missing:
        raise ModelFileError(f"{where}: missing key(s) {', '.join(missing)}")


@overload
def string(table: dict[str, Any], key: str, where: str, default: str) -> str: ...
@overload
def string(table: dict[str, Any], key: str, where: str, default: None = None) -> str | None: ...
def string(table: dict[str, Any], key: str, where: str, default: str | None = None) -> str | None:
    """``table[key]`` as a string (or ``default``); another type is an error.

    Parameters
    ----------
    table : dict
        A checked table.
    key : str
        The key to read.
    where : str
        ``"FILE: table"`` for messages.
    default : str or None
        Returned when the key is absent.
    """
    v = table.get(key, default)
    if v is not None and not isinstance(v, str):
        raise ModelFileError(f"{where}.{key}: expected a string, got {v!r:.40}")
    return v


def at(fn: Callable[..., T], *args: Any) -> T:
    """``fn(*args)``, with any :class:`RinscovError` it raises turned into a
    :class:`ModelFileError` of the same text (the numerics' messages name
    the file and key the loader passed them).

    Parameters
    ----------
    fn : callable
        A parser or a dataclass constructor.
    *args
        Its arguments.
    """
    try:
        return fn(*args)
    except ModelFileError:
        raise
    except RinscovError as exc:
        raise ModelFileError(str(exc)) from None


def build(cls: type[T], kw: dict[str, Any], where: str, keys: Mapping[str, str] | None = None) -> T:
    """``cls(**kw)`` for a dataclass read from a file; an error that names a
    field (:attr:`RinscovError.key`) is reported at that key of ``where``,
    or where ``keys`` says the file gives that field.

    Parameters
    ----------
    cls : type
        The dataclass.
    kw : dict
        Its fields, already parsed.
    where : str
        ``"FILE: table"`` the fields come from.
    keys : mapping, optional
        ``field: "FILE: key"`` for fields (or the keys of nested checks)
        the file gives elsewhere than ``where.field``.
    """
    try:
        return cls(**kw)
    except RinscovError as exc:
        if exc.key and keys and exc.key in keys:
            raise ModelFileError(f"{keys[exc.key]}: {exc.message}") from None
        if exc.key:
            raise ModelFileError(f"{where}.{exc.key}: {exc.message}") from None
        raise ModelFileError(f"{where}: {exc}") from None


def resolve(base: str | os.PathLike[str], rel: str) -> str:
    """``rel`` relative to the folder of the file ``base`` (absolute paths stay).

    Parameters
    ----------
    base : str or path-like
        The file that names ``rel``.
    rel : str
        A file name as written in ``base``.
    """
    return rel if os.path.isabs(rel) else os.path.join(os.path.dirname(os.path.abspath(base)), rel)


def reference(base: str | os.PathLike[str], rel: object, where: str, expected: str) -> tuple[str, dict[str, Any]]:
    """A model file named inside another one: its path and parsed contents.

    Parameters
    ----------
    base : str or path-like
        The naming file.
    rel : object
        The value found (must be a file name).
    where : str
        ``"FILE: key"`` for messages.
    expected : str
        The kind the referenced file must be (``"imu"``, ``"scheme"``, ...).

    Returns
    -------
    (path, data): the resolved path and its parsed TOML.
    """
    if not isinstance(rel, str) or not rel:
        raise ModelFileError(f"{where}: expected a file name, got {rel!r:.40}")
    path = resolve(base, rel)
    if os.path.abspath(path) == os.path.abspath(base):
        raise ModelFileError(f"{where}: {rel!r} is this file itself, expected a [{expected}] file")
    if not os.path.exists(path):
        raise ModelFileError(f"{where}: no such file {rel!r} (looked for {Path(path)})")
    try:
        data = read_toml(path)
    except ModelFileError as exc:
        raise ModelFileError(f"{where}: {rel!r}: {exc.message}") from None
    kind = kind_of_data(data, path)
    if kind != expected:
        raise ModelFileError(f"{where}: {rel!r} is a [{kind}] file, expected [{expected}]")
    return path, data
