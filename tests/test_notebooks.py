"""The teaching notebooks: stored clean, public API only, executed (slow), and rendered.

``notebooks/*.ipynb`` are stored without outputs and with cell ids; CI executes every one
with nbclient (the slow set). ``notebooks/render.py`` executes them and writes
``reports/notebooks/<name>.html``; the committed pages must match the stored notebooks (the
same code cells, the digest of all cells), so a page cannot silently go stale.
"""

import ast
import importlib.util
import json
import os
import re
import subprocess
import sys
import warnings
from html.parser import HTMLParser
from pathlib import Path

import nbformat
import nbformat.validator
import pytest
from helpers.paths import ROOT

NB_DIR = ROOT / "notebooks"
PAGES = ROOT / "reports" / "notebooks"
NOTEBOOKS = sorted(NB_DIR.glob("*.ipynb"))
#: The teaching sequence of the README's "Notebooks" section.
TEACHING = (
    "01_analyze_one_run",
    "02_campaign_identification",
    "03_design_and_sweeps",
    "04_docking_probability",
    "05_custom_post_processing",
)
#: Names a notebook must not use: the testbed twin's low-level faces (their signatures are
#: changing; notebooks make twins through ``dockfit.twin.campaign`` or ``simulate``).
FORBIDDEN_NAMES = {"make_twin", "write_mcap"}
CELL_ID = re.compile(r"^[a-zA-Z0-9_-]{1,64}$")
#: HTML elements without an end tag.
VOID_TAGS = frozenset(
    ["area", "base", "br", "col", "embed", "hr", "img", "input", "link", "meta", "source", "wbr"]
)


def _render_module():
    spec = importlib.util.spec_from_file_location("dockfit_notebook_render", NB_DIR / "render.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    keep, sys.dont_write_bytecode = sys.dont_write_bytecode, True  # no notebooks/__pycache__
    try:
        spec.loader.exec_module(mod)
    finally:
        sys.dont_write_bytecode = keep
    return mod


RENDER = _render_module()


class _CodeCellParser(HTMLParser):
    """Collect the source text of the code cells of an nbconvert (lab template) page."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.stack: list[tuple[str, set[str]]] = []
        self.cells: list[str] = []
        self.meta: dict[str, str] = {}
        self._pre: list[str] | None = None

    def _inside(self, cls: str) -> bool:
        return any(cls in classes for _, classes in self.stack)

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "meta" and a.get("name"):
            self.meta[a["name"]] = a.get("content") or ""
        if tag in VOID_TAGS:
            return
        self.stack.append((tag, set((a.get("class") or "").split())))
        if tag == "pre" and self._inside("jp-CodeCell") and self._inside("jp-InputArea-editor"):
            self._pre = []

    def handle_endtag(self, tag):
        if tag in VOID_TAGS:
            return
        while self.stack:
            open_tag, _ = self.stack.pop()
            if open_tag == tag:
                break
        if tag == "pre" and self._pre is not None:
            self.cells.append("".join(self._pre))
            self._pre = None

    def handle_data(self, data):
        if self._pre is not None:
            self._pre.append(data)


def _page(path: Path) -> _CodeCellParser:
    parser = _CodeCellParser()
    parser.feed(path.read_text(encoding="utf-8"))
    parser.close()
    return parser


def _code_sources(nb) -> list[str]:
    return [c.source for c in nb.cells if c.cell_type == "code"]


def _check_page(page: Path, notebook: Path) -> None:
    """The page holds exactly the notebook's code cells, its digest and figures."""
    nb = nbformat.read(notebook, as_version=4)
    parsed = _page(page)
    assert parsed.meta.get(RENDER.DIGEST_META) == RENDER.source_digest(nb), (
        f"{page.name} was rendered from other cells than {notebook.name}: run "
        "`.venv/bin/python notebooks/render.py` and commit reports/notebooks/"
    )
    shown = [c.rstrip("\n") for c in parsed.cells]
    assert shown == [s.rstrip("\n") for s in _code_sources(nb)]
    text = page.read_text(encoding="utf-8")
    assert text.count("data:image/png;base64,") >= 1, f"{page.name} embeds no figure"
    assert 'data-mime-type="application/vnd.jupyter.stderr"' not in text or "Traceback" not in text


# --- stored notebooks ---------------------------------------------------------------------


def test_the_teaching_notebooks_are_there():
    assert [p.stem for p in NOTEBOOKS if p.stem in TEACHING] == list(TEACHING)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_is_stored_without_outputs_and_with_cell_ids(path):
    raw = json.loads(path.read_text(encoding="utf-8"))
    assert raw["nbformat"] == 4 and raw["nbformat_minor"] >= 5
    assert raw["metadata"]["kernelspec"]["name"] == "python3"
    ids = [c.get("id") for c in raw["cells"]]
    assert all(isinstance(i, str) and CELL_ID.match(i) for i in ids), ids
    assert len(set(ids)) == len(ids)
    for cell in raw["cells"]:
        assert "execution" not in cell.get("metadata", {})
        if cell["cell_type"] == "code":
            assert cell["outputs"] == [] and cell["execution_count"] is None
    changes, _ = nbformat.validator.normalize(raw)
    assert changes == 0
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a MissingIDFieldWarning (or any other) fails
        nb = nbformat.read(path, as_version=4)
    nbformat.validate(nb)


def _strip_magics(source: str) -> str:
    return "\n".join(
        "" if line.lstrip().startswith(("%", "!")) else line for line in source.splitlines()
    )


def _private_uses(sources: list[str]) -> list[str]:
    """Private dockfit modules or names, and forbidden names, used by code cells."""
    problems = []
    for i, src in enumerate(sources):
        tree = ast.parse(_strip_magics(src))
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("dockfit"):
                parts = node.module.split(".")
                names = [a.name for a in node.names]
                if any(p.startswith("_") for p in parts) or any(n.startswith("_") for n in names):
                    problems.append(f"cell {i}: from {node.module} import {names}")
                if FORBIDDEN_NAMES & set(names) or node.module == "dockfit.twin.recording":
                    problems.append(f"cell {i}: from {node.module} import {names}")
            elif isinstance(node, ast.Import):
                for a in node.names:
                    if a.name.startswith("dockfit") and any(
                        p.startswith("_") for p in a.name.split(".")
                    ):
                        problems.append(f"cell {i}: import {a.name}")
            elif isinstance(node, ast.Attribute):
                private = node.attr.startswith("_") and not node.attr.startswith("__")
                if private or node.attr in FORBIDDEN_NAMES:
                    problems.append(f"cell {i}: .{node.attr}")
    return problems


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_uses_the_public_api_only(path):
    nb = nbformat.read(path, as_version=4)
    assert _private_uses(_code_sources(nb)) == []


def test_the_public_api_check_sees_private_uses():
    cells = [
        "%matplotlib inline\nimport dockfit",
        "from dockfit._atomic import atomic_write_text",
        "from dockfit.twin.recording import make_twin",
        "import dockfit.io._cdr",
        "x = run._require_recording('x')",
        "y = run.__class__",
    ]
    assert len(_private_uses(cells)) == 4


# --- rendered pages -----------------------------------------------------------------------


def test_reports_hold_one_page_per_notebook():
    assert sorted(p.stem for p in PAGES.glob("*.html")) == sorted(p.stem for p in NOTEBOOKS)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_page_shows_the_stored_notebook(path):
    _check_page(PAGES / f"{path.stem}.html", path)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_page_works_offline_with_its_math_typeset(path):
    """Math is MathML made at build time: no MathJax, no script from a CDN, no raw TeX."""
    page = (PAGES / f"{path.stem}.html").read_text(encoding="utf-8")
    assert "mathjax" not in page.lower()
    assert not re.search(r'<script[^>]+src="https?://', page), "a script from the network"
    nb = nbformat.read(path, as_version=4)
    has_math = any(
        c.cell_type == "markdown" and re.search(r"\$[^$\n]+\$", c.source) for c in nb.cells
    )
    if has_math:
        assert "<math " in page
    for m in re.finditer(r'<div class="[^"]*jp-MarkdownOutput[^"]*"[^>]*>(.*?)</div>', page, re.S):
        text = re.sub(r"<code>.*?</code>|<pre>.*?</pre>", "", m.group(1), flags=re.S)
        assert not re.search(r"\$[^$\s][^$\n]*\$", text), text[:200]


def test_math_is_typeset_outside_code_only():
    spec = importlib.util.spec_from_file_location("render", ROOT / "notebooks" / "render.py")
    render = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(render)
    out = render.math_to_mathml("a <code>$x$</code> b $t_{tot} \\ge t_d$ c $$k = 1$$")
    assert "<code>$x$</code>" in out
    assert out.count("<math ") == 2 and 'display="block"' in out and "<msub>" in out


def test_page_check_catches_a_stale_page(tmp_path):
    nb = nbformat.read(NOTEBOOKS[0], as_version=4)
    first = next(c for c in nb.cells if c.cell_type == "code")
    first.source += "\nprint('a line the page does not have')"
    changed = tmp_path / NOTEBOOKS[0].name
    nbformat.write(nb, changed)
    with pytest.raises(AssertionError):
        _check_page(PAGES / f"{NOTEBOOKS[0].stem}.html", changed)


def test_source_digest_ignores_outputs_and_sees_sources():
    nb = nbformat.read(NOTEBOOKS[0], as_version=4)
    d0 = RENDER.source_digest(nb)
    code = next(c for c in nb.cells if c.cell_type == "code")
    code.outputs = [nbformat.v4.new_output("stream", name="stdout", text="x")]
    code.execution_count = 3
    assert RENDER.source_digest(nb) == d0
    md = next(c for c in nb.cells if c.cell_type == "markdown")
    md.source += " (edited)"
    assert RENDER.source_digest(nb) != d0


def test_render_removes_only_pages_without_a_notebook(tmp_path):
    for name in ("kept.html", "gone.html", "notes.txt"):
        (tmp_path / name).write_text("x")
    removed = RENDER.remove_stale(tmp_path, [tmp_path / "kept.ipynb"])
    assert removed == [tmp_path / "gone.html"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["kept.html", "notes.txt"]


def test_render_refuses_what_is_not_a_notebook(tmp_path):
    with pytest.raises(SystemExit, match="not a notebook"):
        RENDER.notebooks([str(tmp_path / "missing.ipynb")])


# --- execution (slow) ---------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_runs(path, monkeypatch):
    from nbclient import NotebookClient

    monkeypatch.setenv("MPLBACKEND", "Agg")  # as in CI: the notebooks must still show figures
    nb = nbformat.read(path, as_version=4)
    client = NotebookClient(
        nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(NB_DIR)}}
    )
    client.execute()
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    assert any("image/png" in o.get("data", {}) for o in outputs)
    assert os.environ.get("MPLBACKEND") == "Agg"


def _run_render(*args, cwd=ROOT):
    env = {**os.environ, "MPLBACKEND": "Agg"}
    return subprocess.run(
        [sys.executable, str(NB_DIR / "render.py"), *args],
        cwd=cwd, env=env, capture_output=True, text=True, timeout=600,
    )  # fmt: skip


@pytest.mark.slow
def test_render_script_writes_a_page_and_leaves_the_notebook_alone(tmp_path):
    nb_path = NB_DIR / "01_analyze_one_run.ipynb"
    before = nb_path.read_bytes()
    listing = sorted(p.name for p in NB_DIR.iterdir())
    out = tmp_path / "pages"
    r = _run_render(nb_path.name, "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in out.iterdir()) == ["01_analyze_one_run.html"]
    _check_page(out / "01_analyze_one_run.html", nb_path)
    assert nb_path.read_bytes() == before
    assert sorted(p.name for p in NB_DIR.iterdir()) == listing


@pytest.mark.slow
def test_render_script_writes_no_page_for_a_failing_notebook(tmp_path):
    nb = nbformat.v4.new_notebook(
        cells=[nbformat.v4.new_code_cell("raise ValueError('broken on purpose')")],
        metadata={
            "kernelspec": {"name": "python3", "display_name": "Python 3", "language": "python"}
        },
    )
    bad = tmp_path / "bad.ipynb"
    nbformat.write(nb, bad)
    out = tmp_path / "pages"
    r = _run_render(str(bad), "--out", str(out))
    assert r.returncode == 1
    assert "render.py: error: bad.ipynb" in r.stderr and "broken on purpose" in r.stderr
    assert not (out / "bad.html").exists()
