"""Reading an input file with one clear error for each way it can fail."""

from __future__ import annotations

from pathlib import Path

from dockfit.errors import InputError

__all__ = ["read_input_bytes"]


def read_input_bytes(
    path: Path, name: str, *, missing_hint: str = "check the path", folder_hint: str
) -> bytes:
    """Read a whole input file, turning every OS failure into one :class:`InputError` line.

    Parameters
    ----------
    path : Path
        The file.
    name : str
        What the file is, for messages (``"parameter file"``, ``"chaser file"``).
    missing_hint : str, optional
        What to do when it does not exist.
    folder_hint : str
        What to say when it is a folder (appended after ``is a folder``).

    Returns
    -------
    bytes
        The content.
    """
    try:
        return path.read_bytes()
    except FileNotFoundError:
        raise InputError(f"{name} {str(path)!r} does not exist; {missing_hint}") from None
    except IsADirectoryError:
        raise InputError(f"{name} {str(path)!r} is a folder{folder_hint}") from None
    except OSError as exc:
        raise InputError(f"cannot read {name} {str(path)!r}: {exc.strerror or exc}") from None
