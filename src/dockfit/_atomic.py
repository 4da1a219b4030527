"""Atomic output: write to a temporary file beside the target, then rename.

An interrupted or failed run therefore leaves either the previous file or none, never
a partial one. Every file that dockfit writes goes through :func:`atomic_write_bytes`,
:func:`atomic_write_text` or :func:`atomic_path`.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from dockfit._interrupt import deferred
from dockfit.errors import OutputError

__all__ = [
    "atomic_folder",
    "atomic_path",
    "atomic_write_bytes",
    "atomic_write_json",
    "atomic_write_text",
    "check_folder_holds_no_input",
    "ensure_dir",
    "protect_inputs",
]


#: Real paths of this process's input files: no output may be written onto them.
_PROTECTED: set[str] = set()


def protect_inputs(*paths: str | os.PathLike[str] | None) -> None:
    """Register input files so that no output of this run can overwrite them.

    Parameters
    ----------
    *paths : path-like or None
        Input files (``None`` and paths that do not exist are ignored).
    """
    for path in paths:
        if path is None:
            continue
        p = Path(path)
        if p.is_file():
            _PROTECTED.add(os.path.realpath(p))


def _refuse_if_input(dst: Path) -> None:
    if os.path.realpath(dst) in _PROTECTED:
        raise OutputError(
            f"refusing to write {str(dst)!r}: it is an input of this run; choose another output path"
        )


def check_folder_holds_no_input(folder: str | os.PathLike[str]) -> None:
    """Refuse an output folder that will be replaced whole while it holds an input file.

    Parameters
    ----------
    folder : path-like
        Output folder (replaced as a whole by ``dockfit report``).

    Raises
    ------
    OutputError
        If a registered input lies inside ``folder``.
    """
    root = os.path.realpath(folder) + os.sep
    for inp in sorted(_PROTECTED):
        if inp.startswith(root):
            raise OutputError(
                f"output folder {str(folder)!r} holds the input {inp!r}, which the report "
                "would replace; choose another --out folder"
            )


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
    for parent in (p, *p.parents):
        if parent.exists() and not parent.is_dir():
            raise OutputError(
                f"cannot create output folder {str(p)!r}: {str(parent)!r} is a file, not a "
                "folder; choose another path"
            )
        if parent.exists():
            break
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
    _refuse_if_input(dst)
    if dst.is_symlink() or (dst.exists() and not dst.is_file()):
        real = Path(os.path.realpath(dst))
        if not real.exists() or real.is_file():
            # a symlink to a regular file (or to nothing yet): replace its target, keep the link
            dst = real
            _refuse_if_input(dst)
        else:
            # a FIFO, a device (/dev/stdout, /dev/null), ...: there is nothing to rename onto
            if real.is_dir():
                raise OutputError(f"{str(target)!r} is a folder; give a file name")
            try:
                yield real
            except OSError as exc:
                raise OutputError(f"cannot write {str(target)!r}: {exc.strerror or exc}") from exc
            return
    folder = dst.parent if str(dst.parent) else Path()
    ensure_dir(folder)
    tmp: Path | None = None
    try:
        with deferred():  # a Ctrl-C cannot fall between creating tmp and owning its removal
            try:
                fd, tmp_name = tempfile.mkstemp(prefix=f".{dst.name}.", suffix=".part", dir=folder)
            except OSError as exc:
                raise OutputError(
                    f"cannot write in {str(folder)!r}: {exc.strerror or exc}; "
                    "choose a writable folder"
                ) from exc
            tmp = Path(tmp_name)
        # mkstemp creates 0600; give the file the mode a plain open() would (0666 & ~umask)
        umask = os.umask(0)
        os.umask(umask)
        try:
            os.fchmod(fd, 0o666 & ~umask)
        finally:
            os.close(fd)
        yield tmp
        tmp.replace(dst)
    except OSError as exc:
        raise OutputError(f"cannot write {str(dst)!r}: {exc.strerror or exc}") from exc
    finally:
        with deferred(), contextlib.suppress(FileNotFoundError):
            if tmp is not None:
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
        if tmp.is_file():  # not for a FIFO or a device written through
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


def exchange_paths(a: str | os.PathLike[str], b: str | os.PathLike[str]) -> bool:
    """Swap two paths atomically (Linux ``renameat2(RENAME_EXCHANGE)``).

    Parameters
    ----------
    a, b : path-like
        Two existing paths on one file system.

    Returns
    -------
    bool
        True when swapped; False when the call is unsupported or refused (nothing changed).
    """
    import ctypes

    try:
        fn = ctypes.CDLL(None, use_errno=True).renameat2
    except (OSError, AttributeError):
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    fn.restype = ctypes.c_int
    at_fdcwd, rename_exchange = -100, 2
    return int(fn(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange)) == 0


@contextlib.contextmanager
def atomic_folder(
    target: str | os.PathLike[str],
    *,
    exchange: Callable[[Path, Path], bool] | None = None,
) -> Iterator[Path]:
    """Yield a new empty folder beside ``target``; on success it takes ``target``'s place.

    The swap is one step: a rename when ``target`` does not exist, an atomic exchange
    (``renameat2``) with the previous folder otherwise (then the previous folder is
    removed); without ``renameat2`` two renames (the previous folder is moved aside first).
    An interrupted run therefore leaves the old folder or the new one (or, in the fallback
    only, none), never a mixture. On an exception inside the block the new folder is
    removed and ``target`` is untouched. The caller checks what an existing ``target`` may
    hold: all of it is replaced.

    Parameters
    ----------
    target : path-like
        The final folder (its parent is created if needed).
    exchange : callable, optional
        ``exchange(a, b) -> bool`` swapping two paths (default :func:`exchange_paths`).

    Yields
    ------
    Path
        The temporary folder to fill (mode ``0777 & ~umask``, as ``mkdir`` would give).

    Raises
    ------
    OutputError
        When ``target`` exists and is not a folder, or a folder cannot be written.
    """
    swap = exchange if exchange is not None else exchange_paths
    out = Path(target)
    parent = out.parent if str(out.parent) else Path()
    ensure_dir(parent)
    if out.exists() and (not out.is_dir() or out.is_symlink()):
        raise OutputError(
            f"output path {str(out)!r} exists and is not a folder; choose another output folder"
        )
    tmp: Path | None = None
    try:
        with deferred():  # a Ctrl-C cannot fall between creating tmp and owning its removal
            try:
                tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".tmp", dir=parent))
            except OSError as exc:
                raise OutputError(
                    f"cannot write in {str(parent)!r}: {exc.strerror or exc}; "
                    "choose a writable folder"
                ) from exc
        try:
            umask = os.umask(0)
            os.umask(umask)
            tmp.chmod(0o777 & ~umask)
        except OSError as exc:
            raise OutputError(
                f"cannot write in {str(parent)!r}: {exc.strerror or exc}; choose a writable folder"
            ) from exc
        yield tmp
        try:
            with deferred():  # the swap and the bookkeeping of what tmp now holds
                if not out.exists():
                    tmp.replace(out)  # one atomic rename
                elif swap(tmp, out):
                    pass  # tmp now holds the previous folder, removed below
                else:  # no renameat2 (not Linux, or the file system refuses): two renames
                    old = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".old", dir=parent))
                    old.rmdir()
                    out.rename(old)
                    tmp.rename(out)
                    tmp = old
        except OSError as exc:
            raise OutputError(f"cannot write {str(out)!r}: {exc.strerror or exc}") from exc
    finally:
        with deferred(), contextlib.suppress(OSError):
            if tmp is not None and tmp.exists():
                shutil.rmtree(tmp)
