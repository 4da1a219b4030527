"""Numpydoc docstrings on the public API (checked with numpydoc's validator)."""

from __future__ import annotations

import importlib
import inspect
import pkgutil

import pytest

numpydoc_validate = pytest.importorskip("numpydoc.validate")

import dockfit  # noqa: E402

#: numpydoc checks that must hold for every public object.
CHECKS = {"GL08", "PR01", "PR02", "RT01", "SS01", "SS03"}


def _public_modules() -> list[str]:
    names = ["dockfit"]
    for info in pkgutil.walk_packages(dockfit.__path__, "dockfit."):
        if any(part.startswith("_") for part in info.name.split(".")[1:]):
            continue
        names.append(info.name)
    return sorted(names)


def _public_objects() -> list[str]:
    out: list[str] = []
    for modname in _public_modules():
        if modname in {"dockfit", "dockfit.__main__"}:
            continue
        mod = importlib.import_module(modname)
        names = getattr(mod, "__all__", None)
        if names is None:
            names = [n for n in vars(mod) if not n.startswith("_")]
        for name in names:
            obj = getattr(mod, name, None)
            if obj is None or getattr(obj, "__module__", None) != modname:
                continue
            if inspect.isfunction(obj):
                out.append(f"{modname}.{name}")
            elif inspect.isclass(obj):
                out.append(f"{modname}.{name}")
                for mname, member in vars(obj).items():
                    if mname.startswith("_") or not inspect.isfunction(member):
                        continue
                    out.append(f"{modname}.{name}.{mname}")
    return out


OBJECTS = _public_objects()


def test_public_api_is_found():
    assert "dockfit.theory.impact_time" in OBJECTS
    assert len(OBJECTS) > 40


@pytest.mark.parametrize("name", OBJECTS)
def test_numpydoc(name: str) -> None:
    result = numpydoc_validate.validate(name)
    errors = [(code, msg) for code, msg in result["errors"] if code in CHECKS]
    doc = result.get("docstring") or ""
    if result.get("type") == "type":
        modname, _, clsname = name.rpartition(".")
        cls = getattr(importlib.import_module(modname), clsname)
        if "Attributes" in doc or "__init__" not in vars(cls):
            # dataclass-style classes document their fields as Attributes; subclasses
            # that inherit __init__ are documented by their base
            errors = [(c, m) for c, m in errors if c != "PR01"]
    assert not errors, f"{name}: {errors}"
