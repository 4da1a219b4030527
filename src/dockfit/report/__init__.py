"""Reports: the per-run HTML page and the campaign report."""
