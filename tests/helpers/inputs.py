"""Small inputs written by the tests: text files, TOML documents, parameter files, manifests."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any


def write_text(folder: Path, name: str, text: str) -> Path:
    """Write ``text`` to ``folder / name`` and return the path."""
    p = folder / name
    p.write_text(text)
    return p


def write_toml(path: Path, doc: Mapping[str, Any]) -> Path:
    """Write a TOML document (tomli_w) and return the path."""
    import tomli_w

    path.write_text(tomli_w.dumps(dict(doc)))
    return path


def write_params_toml(path: Path, params: Any) -> Path:
    """A ``--params`` file holding the known values of a :class:`dockfit.params.Params`."""
    return write_toml(path, params.known())


def write_run_manifest(
    path: Path,
    runs: Sequence[Mapping[str, Any]],
    *,
    defaults: Mapping[str, Any] | None = None,
) -> Path:
    """A campaign manifest: ``[defaults]`` and one ``[[run]]`` table per run (``case``,
    ``file`` and any parameter keys)."""
    doc: dict[str, Any] = {}
    if defaults:
        doc["defaults"] = dict(defaults)
    doc["run"] = [dict(r) for r in runs]
    return write_toml(path, doc)
