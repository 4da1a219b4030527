"""Plain helpers shared by the tests, one idea per module.

- :mod:`helpers.paths`: the repository's files the tests read (bundled data, sources).
- :mod:`helpers.params`: the paper's masses and the parameter sets several tests use.
- :mod:`helpers.cli`: ``dockfit`` in process or as a subprocess; its JSON and error line.
- :mod:`helpers.compare`: JSON numbers within a tolerance; a recording's series exactly.
- :mod:`helpers.inputs`: small CSV / TOML inputs (texts, parameter files, run manifests).
- :mod:`helpers.files`: a folder's files and digests, to see what a run changed.
- :mod:`helpers.procs`: process groups of subprocesses (alive, killed).
- :mod:`helpers.twins`: a testbed twin analysed in memory (the truth beside the JSON).
- :mod:`helpers.cases`: the corpus's cases as pytest parameters, their expected messages.
- :mod:`helpers.cdr`: the tests' own little-endian CDR encoder and raw MCAP writer.
- :mod:`helpers.writers`: a twin run as other software records it (rosbags, official mcap).

The tests import them as ``from helpers.cli import cli_json``: ``tests/`` has no
``__init__.py``, so pytest's default ``prepend`` import mode puts ``tests/`` itself on
``sys.path`` (as it does for ``corpus`` and ``fuzz``). Shared *fixtures* live in
``tests/conftest.py``; these are plain functions and constants.
"""
