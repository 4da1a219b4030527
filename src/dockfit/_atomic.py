"""Atomic output: write to a temporary file beside the target, then rename.

An interrupted or failed run therefore leaves either the previous file or none, never
a partial one. Every file that dockfit writes goes through :func:`atomic_write_bytes`,
:func:`atomic_write_text` or :func:`atomic_path`.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from dockfit.errors import OutputError

__all__ = [
    "atomic_path",
    "atomic_write_bytes",
    "atomic_write_json",
    "atomic_write_text",
    "ensure_dir",
]


def ensure_dir(path: str | os.PathLike[str]) -> Path:
    """Create a folder (and parents) if needed, or raise :class:`OutputError`.

    Parameters
    ----------
    path : path-like
        The folder.

    Returns
    -------
    Path
        The folder as a :class:`~pathlib.Path`.
    """
    p = Path(path)
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(
            f"cannot create output folder {str(p)!r}: {exc.strerror or exc}; "
            "choose a folder you can write to"
        ) from exc
    if not p.is_dir():
        raise OutputError(f"output path {str(p)!r} exists and is not a folder; choose another")
    if not os.access(p, os.W_OK):
        raise OutputError(f"output folder {str(p)!r} is not writable; choose another")
    return p


@contextlib.contextmanager
def atomic_path(target: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``target``; rename it onto ``target`` on success.

    Parameters
    ----------
    target : path-like
        Final file name.

    Yields
    ------
    Path
        Temporary file to write (it does not exist yet when yielded, but its folder does).
    """
    dst = Path(target)
    folder = dst.parent if str(dst.parent) else Path()
    ensure_dir(folder)
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{dst.name}.", suffix=".part", dir=folder)
    except OSError as exc:
        raise OutputError(
            f"cannot write in {str(folder)!r}: {exc.strerror or exc}; choose a writable folder"
        ) from exc
    # mkstemp creates 0600; give the file the mode a plain open() would (0666 & ~umask)
    umask = os.umask(0)
    os.umask(umask)
    os.fchmod(fd, 0o666 & ~umask)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        tmp.replace(dst)
    except OSError as exc:
        raise OutputError(f"cannot write {str(dst)!r}: {exc.strerror or exc}") from exc
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


def atomic_write_bytes(target: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``target`` atomically.

    Parameters
    ----------
    target : path-like
        Destination file.
    data : bytes
        Content.

    Returns
    -------
    Path
        The destination.
    """
    with atomic_path(target) as tmp, tmp.open("wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    return Path(target)


def atomic_write_text(target: str | os.PathLike[str], text: str) -> Path:
    """Write UTF-8 ``text`` to ``target`` atomically.

    Parameters
    ----------
    target : path-like
        Destination file.
    text : str
        Content.

    Returns
    -------
    Path
        The destination.
    """
    return atomic_write_bytes(target, text.encode("utf-8"))


def atomic_write_json(target: str | os.PathLike[str], obj: Any) -> Path:
    """Write ``obj`` as indented JSON (NaN as null) to ``target`` atomically.

    Parameters
    ----------
    target : path-like
        Destination file.
    obj : object
        JSON-able object (see :func:`dockfit._jsonutil.to_jsonable`).

    Returns
    -------
    Path
        The destination.
    """
    from dockfit._jsonutil import dumps

    return atomic_write_text(target, dumps(obj) + "\n")
