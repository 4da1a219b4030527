"""The atomic-write helpers every output goes through.

Why this tests an internal: ``dockfit._atomic`` is the Ctrl-C and failure machinery of the
outputs (write beside, rename, deferring Ctrl-C through ``dockfit._interrupt``) and has no
public name in src; the commands' side of it is tests/test_atomic.py (real SIGKILLs).
"""

import os

import pytest

from dockfit._atomic import atomic_path, atomic_write_json, atomic_write_text, ensure_dir
from dockfit.errors import OutputError


def test_write_replaces_and_leaves_no_temp(tmp_path):
    f = tmp_path / "a.txt"
    atomic_write_text(f, "one")
    atomic_write_text(f, "two")
    assert f.read_text() == "two"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"]


def test_mode_follows_umask(tmp_path):
    f = atomic_write_text(tmp_path / "m.txt", "x")
    umask = os.umask(0)
    os.umask(umask)
    assert (f.stat().st_mode & 0o777) == (0o666 & ~umask)


def test_failure_keeps_old_file(tmp_path):
    f = tmp_path / "r.json"
    atomic_write_json(f, {"a": 1})
    with pytest.raises(RuntimeError), atomic_path(f) as tmp:
        tmp.write_text("partial")
        raise RuntimeError("crash mid-write")
    assert f.read_text().strip().startswith("{")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.json"]


def test_json_nan_is_null(tmp_path):
    f = atomic_write_json(tmp_path / "n.json", {"x": float("nan")})
    assert '"x": null' in f.read_text()


def test_unwritable_destination(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(OutputError, match="cannot create output folder"):
        ensure_dir(blocker / "sub")
    with pytest.raises(OutputError):
        atomic_write_text(blocker / "sub" / "a.txt", "x")
