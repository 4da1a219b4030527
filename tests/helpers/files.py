"""A folder's files and their digests: what a run wrote, changed or left alone."""

from __future__ import annotations

import hashlib
from pathlib import Path


def tree_bytes(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` (relative POSIX path -> bytes); ``{}`` when it is missing."""
    if not folder.exists():
        return {}
    return {
        p.relative_to(folder).as_posix(): p.read_bytes()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def sha256(path: Path) -> str:
    """The SHA-256 of one file (hex)."""
    return hashlib.sha256(path.read_bytes()).hexdigest()
