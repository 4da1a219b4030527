"""The layering rule: a package imports only packages below it.

Physics (``theory``, ``sim``) knows nothing of files or of what is built on it; ``io`` holds
the readers and knows nothing of simulation or analysis; the testbed twin (``twin``) sits on
both; I/O and computation meet only in ``pipeline``. The import graph of ``src/dockfit`` is
read with :mod:`ast` (every ``import`` and ``from ... import`` anywhere in a module: at the
top, inside functions, under ``TYPE_CHECKING``; and ``importlib.import_module("...")`` with a
literal name) and checked against :data:`LAYERS`:

- ``allowed``: the only dockfit modules a module of the layer may import directly;
- ``forbidden``: what it must not reach, directly or through the modules it imports.

Entries are module-name prefixes (``dockfit.analysis`` is ``dockfit.analysis`` and everything
under it), so the rule holds whether a subject is one module or a package.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

import pytest
from helpers.paths import ROOT

SRC = ROOT / "src"

#: Everything above the physics.
ABOVE_PHYSICS = (
    "dockfit.io",
    "dockfit.twin",
    "dockfit.campaign",
    "dockfit.analysis",
    "dockfit.identification",
    "dockfit.probability",
    "dockfit.pipeline",
    "dockfit.report",
    "dockfit.plotting",
    "dockfit.cli",
)
#: Everything above the readers.
ABOVE_IO = (
    "dockfit.sim",
    "dockfit.twin",
    "dockfit.analysis",
    "dockfit.identification",
    "dockfit.probability",
    "dockfit.campaign",
    "dockfit.pipeline",
    "dockfit.report",
    "dockfit.plotting",
    "dockfit.cli",
)


@dataclass(frozen=True)
class Layer:
    """What the modules of one package may import (``allowed``) and must never reach."""

    allowed: tuple[str, ...]
    forbidden: tuple[str, ...]


#: The layers checked, by package prefix.
LAYERS: dict[str, Layer] = {
    "dockfit.theory": Layer(
        allowed=("dockfit.theory", "dockfit.errors", "dockfit._optimize"),
        forbidden=ABOVE_PHYSICS,
    ),
    "dockfit.sim": Layer(
        allowed=(
            "dockfit.sim",
            "dockfit.theory",
            "dockfit.params",
            "dockfit.errors",
            "dockfit.warn",
            "dockfit._optimize",
            "dockfit.parallel",
            "dockfit._result",
            "dockfit.printfuncs",
        ),
        forbidden=ABOVE_PHYSICS,
    ),
    "dockfit.io": Layer(
        allowed=(
            "dockfit.io",
            "dockfit.params",
            "dockfit.errors",
            "dockfit.warn",
            "dockfit._files",
        ),
        forbidden=ABOVE_IO,
    ),
    "dockfit.campaign": Layer(
        allowed=(
            "dockfit.campaign",
            "dockfit.params",
            "dockfit.errors",
            "dockfit.warn",
            "dockfit._files",
        ),
        # the campaign table is data: the runs of a manifest are opened and analysed by
        # the pipeline (dockfit.pipeline.manifest)
        forbidden=(
            "dockfit.io",
            "dockfit.sim",
            "dockfit.twin",
            "dockfit.analysis",
            "dockfit.identification",
            "dockfit.probability",
            "dockfit.pipeline",
            "dockfit.report",
            "dockfit.plotting",
            "dockfit.cli",
        ),
    ),
    "dockfit.twin": Layer(
        allowed=(
            "dockfit.twin",
            "dockfit.sim",
            "dockfit.io",
            "dockfit.theory",
            "dockfit.params",
            "dockfit.campaign",
            "dockfit.errors",
            "dockfit.warn",
            "dockfit._atomic",
        ),
        forbidden=(
            "dockfit.analysis",
            "dockfit.identification",
            "dockfit.probability",
            "dockfit.pipeline",
            "dockfit.report",
            "dockfit.plotting",
            "dockfit.cli",
        ),
    ),
}

#: Imports that break the rule on purpose, each with its reason (and each must still exist).
EXCEPTIONS: dict[tuple[str, str], str] = {
    ("dockfit._result", "dockfit.plotting"): (
        "every result's plot(kind) forwards to dockfit.plotting.plot_result (as python-control's "
        "TimeResponseData.plot does): a lazy import inside the method, made only when it is "
        "called"
    ),
}


def _under(name: str, prefix: str) -> bool:
    return name == prefix or name.startswith(prefix + ".")


def _modules(src: Path) -> dict[str, Path]:
    out = {}
    for f in sorted((src / "dockfit").rglob("*.py")):
        parts = list(f.relative_to(src).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = f
    return out


def _imports(name: str, path: Path, known: set[str]) -> set[str]:
    """The dockfit modules ``name`` imports anywhere in its text."""
    is_pkg = path.name == "__init__.py"
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".") if is_pkg else name.split(".")[:-1]
                base = base[: len(base) - (node.level - 1)]
                mod = ".".join([*base, *([node.module] if node.module else [])])
            else:
                mod = node.module or ""
            for a in node.names:
                sub = f"{mod}.{a.name}"
                found.add(sub if sub in known else mod)
        elif (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Attribute | ast.Name)
            and (getattr(node.func, "attr", None) or getattr(node.func, "id", None))
            in ("import_module", "__import__")
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)
        ):
            found.add(node.args[0].value)
    return {m for m in found if _under(m, "dockfit")}


def import_graph(src: Path = SRC) -> dict[str, set[str]]:
    """Module -> the dockfit modules it imports (anywhere in it), for every module of ``src``.

    Parameters
    ----------
    src : Path
        The folder holding the ``dockfit`` package.

    Returns
    -------
    dict
        The graph.
    """
    mods = _modules(src)
    known = set(mods)
    return {name: _imports(name, path, known) for name, path in mods.items()}


def _layer(name: str, layers: dict[str, Layer]) -> str | None:
    hits = [p for p in layers if _under(name, p)]
    return max(hits, key=len) if hits else None


def violations(
    graph: dict[str, set[str]],
    layers: dict[str, Layer] = LAYERS,
    exceptions: dict[tuple[str, str], str] = EXCEPTIONS,
) -> list[str]:
    """Every import that breaks ``layers``, as ``"importer -> imported (why)"`` lines.

    Parameters
    ----------
    graph : dict
        From :func:`import_graph`.
    layers : dict
        The rule.
    exceptions : dict
        Edges allowed all the same.

    Returns
    -------
    list of str
        Empty when the rule holds.
    """
    edges = {m: {d for d in deps if (m, d) not in exceptions} for m, deps in graph.items()}
    out = []
    for m in sorted(edges):
        lay = _layer(m, layers)
        if lay is None:
            continue
        rule = layers[lay]
        for d in sorted(edges[m]):
            if d == "dockfit":
                continue  # the root package binds names lazily and imports nothing
            if not any(_under(d, a) for a in rule.allowed):
                out.append(f"{m} -> {d} (not in the allowed list of {lay})")
        seen: set[str] = set()
        todo = [(d, [m, d]) for d in sorted(edges[m])]
        while todo:
            d, path = todo.pop()
            if d in seen:
                continue
            seen.add(d)
            if any(_under(d, f) for f in rule.forbidden):
                out.append(f"{m} -> {d} (above {lay}: {' -> '.join(path)})")
                continue
            todo += [(e, [*path, e]) for e in sorted(edges.get(d, ()))]
    return out


GRAPH = import_graph()


def test_every_layer_imports_only_below_it() -> None:
    assert violations(GRAPH) == []


@pytest.mark.parametrize("layer", sorted(LAYERS))
def test_the_rule_names_modules_that_exist(layer: str) -> None:
    rule = LAYERS[layer]
    names = set(GRAPH)
    assert any(_under(n, layer) for n in names), layer
    for p in (*rule.allowed, *rule.forbidden):
        assert any(_under(n, p) for n in names), f"{layer}: {p} names no module"
    assert not set(rule.allowed) & set(rule.forbidden)


def test_each_exception_is_still_needed() -> None:
    for (importer, imported), why in EXCEPTIONS.items():
        assert imported in GRAPH.get(importer, set()), f"{importer} -> {imported}: {why}"
        assert violations(GRAPH, exceptions={}) != []  # without it the rule would fail


def test_the_check_sees_imports_anywhere_in_a_module(tmp_path: Path) -> None:
    """A fake tree that breaks the rule in every way the check must see."""
    pkg = tmp_path / "dockfit"
    for sub in ("sim", "io", "twin", "analysis", "plotting"):
        (pkg / sub).mkdir(parents=True)
        (pkg / sub / "__init__.py").write_text("")
    (pkg / "__init__.py").write_text("")
    (pkg / "theory.py").write_text("import numpy\n")
    (pkg / "errors.py").write_text("import dockfit.twin.recording\n")  # reached through
    (pkg / "twin" / "recording.py").write_text("from dockfit.analysis import fit\n")
    (pkg / "analysis" / "fit.py").write_text("")
    (pkg / "plotting" / "sim.py").write_text("")
    (pkg / "sim" / "lazy.py").write_text(
        "def f():\n    from dockfit.twin import recording\n"  # inside a function
    )
    (pkg / "sim" / "typed.py").write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import dockfit.io\n"
    )
    (pkg / "sim" / "relative.py").write_text("from ..plotting import sim\n")
    (pkg / "sim" / "dynamic.py").write_text(
        "import importlib\nm = importlib.import_module('dockfit.analysis.fit')\n"
    )
    (pkg / "sim" / "fine.py").write_text("from dockfit import theory\nfrom . import lazy\n")
    (pkg / "io" / "reader.py").write_text("from dockfit.sim.fine import x\n")
    (pkg / "io" / "through.py").write_text("from dockfit import errors\n")
    graph = import_graph(tmp_path)
    assert graph["dockfit.sim.fine"] == {"dockfit.theory", "dockfit.sim.lazy"}
    found = violations(graph, exceptions={})
    for bad in (
        "dockfit.sim.lazy -> dockfit.twin.recording",
        "dockfit.sim.typed -> dockfit.io",
        "dockfit.sim.relative -> dockfit.plotting.sim",
        "dockfit.sim.dynamic -> dockfit.analysis.fit",
        "dockfit.io.reader -> dockfit.sim.fine",
        "dockfit.twin.recording -> dockfit.analysis.fit",
    ):
        assert any(v.startswith(bad + " (") for v in found), (bad, found)
    # ... and through the modules it imports: io.through -> errors -> twin.recording
    assert any(
        v.startswith("dockfit.io.through -> dockfit.twin.recording (above") for v in found
    ), found
    assert not any(v.startswith("dockfit.sim.fine ->") and "allowed" in v for v in found)
