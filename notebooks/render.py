"""Execute the notebooks and write them, outputs and figures included, as HTML pages.

From the repository root::

    .venv/bin/python notebooks/render.py                  # every notebooks/*.ipynb
    .venv/bin/python notebooks/render.py 05_custom_post_processing.ipynb --out /tmp/pages

Each notebook is read into memory (a copy: the stored ``.ipynb`` stays without outputs and
is never written), executed with nbclient in the ``python3`` kernel of the running Python,
with ``notebooks/`` as its working directory (as when a reader opens it in Jupyter there),
and exported by nbconvert's ``HTMLExporter`` (the ``lab`` template, figures embedded as PNG
data). Every page is written atomically (``dockfit._atomic``): an interrupted run leaves
the previous page or none. When every notebook is rendered, pages of notebooks that no
longer exist are removed from the output folder.

Each page carries, in ``<meta name="dockfit-notebook-sha256">``, the digest of the cells it
was executed from (:func:`source_digest`), so that ``tests/test_notebooks.py`` can tell a
page that no longer matches its notebook. A notebook whose cell raises is not written; the
script then exits 1 after the others. Exit 0: every page written.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import re
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

NB_DIR = Path(__file__).resolve().parent
DEFAULT_OUT = NB_DIR.parent / "reports" / "notebooks"
#: Longest a single cell may run, s (each notebook takes well under a minute in all).
CELL_TIMEOUT_S = 300
DIGEST_META = "dockfit-notebook-sha256"


def source_digest(nb: Any) -> str:
    """SHA-256 of a notebook's cells (type and source, in order), independent of outputs.

    Parameters
    ----------
    nb : nbformat.NotebookNode
        The notebook.

    Returns
    -------
    str
        Hex digest.
    """
    cells = [[c["cell_type"], c["source"]] for c in nb["cells"]]
    blob = json.dumps(cells, ensure_ascii=False, separators=(",", ":")).encode()
    return hashlib.sha256(blob).hexdigest()


def notebooks(names: Sequence[str] = ()) -> list[Path]:
    """The notebooks to render: the names given (in ``notebooks/`` or as paths), else all.

    Parameters
    ----------
    names : sequence of str, optional
        File names or paths of notebooks.

    Returns
    -------
    list of Path
        Existing ``.ipynb`` files.

    Raises
    ------
    SystemExit
        When a named notebook does not exist.
    """
    if not names:
        return sorted(NB_DIR.glob("*.ipynb"))
    out = []
    for n in names:
        p = Path(n)
        if not p.exists() and (NB_DIR / n).exists():
            p = NB_DIR / n
        if not p.is_file() or p.suffix != ".ipynb":
            raise SystemExit(f"render.py: error: {n!r} is not a notebook (.ipynb) in {NB_DIR}")
        out.append(p.resolve())
    return out


def execute(path: Path) -> Any:
    """Execute a notebook in memory and return it with its outputs.

    Parameters
    ----------
    path : Path
        The stored notebook (read, never written).

    Returns
    -------
    nbformat.NotebookNode
        The executed copy.

    Raises
    ------
    nbclient.exceptions.CellExecutionError
        When a cell raises.
    """
    import nbformat
    from nbclient import NotebookClient

    nb = nbformat.read(path, as_version=4)  # type: ignore[no-untyped-call]
    client = NotebookClient(
        nb,
        timeout=CELL_TIMEOUT_S,
        kernel_name="python3",
        resources={"metadata": {"path": str(NB_DIR)}},
    )
    client.execute()
    return nb


#: Inline ``$...$`` and display ``$$...$$`` math in a rendered markdown cell, and the code
#: spans and elements to leave alone.
_MATH = re.compile(r"(<code>.*?</code>|<pre>.*?</pre>)|\$\$(.+?)\$\$|\$([^$\n]+?)\$", flags=re.S)
#: A rendered markdown cell of nbconvert's lab template.
_MARKDOWN_CELL = re.compile(
    r'(<div class="[^"]*jp-MarkdownOutput[^"]*"[^>]*>)(.*?)(</div>)', flags=re.S
)
#: The CDN MathJax block nbconvert's template adds (the page must work offline).
_MATHJAX = re.compile(r"<!-- Load mathjax -->.*?<!-- End of mathjax configuration -->", flags=re.S)
#: The template's require.js from a CDN (for widgets, which these notebooks do not use).
_REQUIRE_JS = re.compile(r'<script src="https://[^"]*/require(\.min)?\.js"></script>\s*')


def math_to_mathml(html_text: str) -> str:
    """Typeset the TeX math of rendered markdown as MathML (browsers render it natively).

    Parameters
    ----------
    html_text : str
        HTML of a rendered markdown cell, its ``$...$`` / ``$$...$$`` left as text (as
        nbconvert leaves them for MathJax).

    Returns
    -------
    str
        The same HTML with every math span outside ``<code>`` and ``<pre>`` replaced by a
        ``<math>`` element (latex2mathml).
    """
    import html

    from latex2mathml.converter import convert

    def one(m: re.Match[str]) -> str:
        if m.group(1):
            return m.group(1)
        display = m.group(2) is not None
        tex = html.unescape(m.group(2) if display else m.group(3)).strip()
        return str(convert(tex, display="block" if display else "inline"))

    return _MATH.sub(one, html_text)


def to_html(nb: Any, digest: str) -> str:
    """The executed notebook as one self-contained HTML page.

    Parameters
    ----------
    nb : nbformat.NotebookNode
        The executed notebook.
    digest : str
        :func:`source_digest` of the stored notebook, put in a ``<meta>`` tag.

    Returns
    -------
    str
        The page.
    """
    from nbconvert import HTMLExporter

    exporter = HTMLExporter(template_name="lab", embed_images=True)  # type: ignore[no-untyped-call]
    body, _ = exporter.from_notebook_node(nb)
    body = _MARKDOWN_CELL.sub(lambda m: m.group(1) + math_to_mathml(m.group(2)) + m.group(3), body)
    body = _MATHJAX.sub("<!-- math typeset as MathML at build time: no script, works offline -->", body)
    body = _REQUIRE_JS.sub("", body)
    meta = f'<meta name="{DIGEST_META}" content="{digest}">'
    return body.replace("<head>", "<head>\n" + meta, 1)


def render(path: Path, out_dir: Path) -> Path:
    """Execute one notebook and write ``out_dir/<name>.html`` atomically.

    Parameters
    ----------
    path : Path
        The notebook.
    out_dir : Path
        Output folder (created).

    Returns
    -------
    Path
        The page written.
    """
    import nbformat

    from dockfit._atomic import atomic_write_text

    before = path.read_bytes()
    digest = source_digest(nbformat.reads(before.decode(), as_version=4))  # type: ignore[no-untyped-call]
    executed = execute(path)
    if path.read_bytes() != before:
        raise RuntimeError(f"{path} changed while it was rendered; render it again")
    out_dir.mkdir(parents=True, exist_ok=True)
    return atomic_write_text(out_dir / f"{path.stem}.html", to_html(executed, digest))


def remove_stale(out_dir: Path, kept: Sequence[Path]) -> list[Path]:
    """Remove pages in ``out_dir`` whose notebook no longer exists.

    Parameters
    ----------
    out_dir : Path
        Output folder.
    kept : sequence of Path
        The notebooks rendered.

    Returns
    -------
    list of Path
        The pages removed.
    """
    names = {p.stem for p in kept}
    stale = [h for h in sorted(out_dir.glob("*.html")) if h.stem not in names]
    for h in stale:
        h.unlink()
    return stale


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: render the notebooks named (default all) into ``--out``.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        0 when every page was written, 1 when a notebook failed.
    """
    ap = argparse.ArgumentParser(
        prog="render.py", description="Execute notebooks and write them as HTML pages."
    )
    ap.add_argument("notebook", nargs="*", help="notebooks to render (default: all)")
    ap.add_argument(
        "--out", type=Path, default=DEFAULT_OUT, help=f"output folder (default {DEFAULT_OUT})"
    )
    args = ap.parse_args(argv)
    paths = notebooks(args.notebook)
    failed = []
    for p in paths:
        t0 = time.perf_counter()
        try:
            page = render(p, args.out)
        except Exception as exc:  # a failing cell: report, go on with the others
            failed.append(p.name)
            print(f"render.py: error: {p.name}: {type(exc).__name__}: {exc}", file=sys.stderr)
            continue
        print(f"{p.name} -> {page} ({time.perf_counter() - t0:.1f} s)")
    if not args.notebook and not failed:
        for h in remove_stale(args.out, paths):
            print(f"removed {h} (its notebook is gone)")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
