"""A plain ``pip install .`` (no extras) gives the whole tool: the report as HTML and PDF."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from helpers.paths import PAPER_CAMPAIGN, ROOT

pytestmark = pytest.mark.slow


def test_plain_install_writes_html_and_a_valid_pdf(tmp_path: Path) -> None:
    src = tmp_path / "src"
    shutil.copytree(
        ROOT, src, ignore=shutil.ignore_patterns(".venv", ".git", "__pycache__", "*.egg-info")
    )
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    env = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "PYTHONPATH")}
    pip = [str(venv / "bin/python"), "-m", "pip", "install", "--quiet", str(src)]
    subprocess.run(pip, check=True, env=env, timeout=1200)
    out = tmp_path / "report"
    p = subprocess.run(
        [str(venv / "bin/dockfit"), "report", str(PAPER_CAMPAIGN), "--out", str(out)],
        capture_output=True,
        text=True,
        env={**env, "MPLBACKEND": "Agg"},
        timeout=600,
        check=False,
    )
    assert p.returncode == 0, p.stderr
    assert "warning" not in p.stderr.lower() or "pdf" not in p.stderr.lower(), p.stderr
    html = (out / "report.html").read_text(encoding="utf-8")
    assert "Table 1" in html
    pdf = (out / "report.pdf").read_bytes()
    assert pdf.startswith(b"%PDF-") and pdf.rstrip().endswith(b"%%EOF")
    pages = len(re.findall(rb"/Type\s*/Page[^s]", pdf))
    assert pages >= 2, pages
