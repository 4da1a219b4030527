"""A library import binds names and nothing else: no signal handler changes.

The command line's Ctrl-C handling belongs to its console entry point
(:func:`dockfit._console.main`); a program or notebook that imports dockfit, or calls
:func:`dockfit.cli.main` itself, keeps its own handlers.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

# Runs in a fresh interpreter: the handlers of every catchable signal before and after the
# imports, as reprs (a handler function's repr names it).
_PROBE = r"""
import json, signal, sys
def handlers():
    out = {}
    for s in signal.valid_signals():
        try:
            out[str(int(s))] = repr(signal.getsignal(s))
        except (OSError, ValueError):
            pass
    return out
before = handlers()
import importlib
for name in sys.argv[1:]:
    importlib.import_module(name)
after = handlers()
print(json.dumps({"before": before, "after": after}))
"""

MODULES = [
    ["dockfit"],
    ["dockfit", "dockfit.cli", "dockfit.pipeline", "dockfit._interrupt"],
    ["dockfit.pipeline.analyze", "dockfit.pipeline.simulate", "dockfit.pipeline.montecarlo"],
]


@pytest.mark.parametrize("modules", MODULES, ids=lambda m: "+".join(m))
def test_import_changes_no_signal_handler(modules: list[str]) -> None:
    out = subprocess.run(
        [sys.executable, "-c", _PROBE, *modules], capture_output=True, text=True, check=True
    )
    seen = json.loads(out.stdout)
    changed = {k: (v, seen["after"][k]) for k, v in seen["before"].items() if seen["after"][k] != v}
    assert not changed, f"importing {modules} changed signal handlers: {changed}"


def test_lazy_top_level_names_install_nothing() -> None:
    """Touching the top-level names (which import their modules) installs nothing either."""
    code = (
        "import signal\n"
        "signal.signal(signal.SIGINT, signal.default_int_handler)  # as in a terminal\n"
        "import dockfit\n"
        "h = signal.getsignal(signal.SIGINT)\n"
        "dockfit.Params, dockfit.open_recording, dockfit.simulate, dockfit.analyze\n"
        "assert signal.getsignal(signal.SIGINT) is h is signal.default_int_handler, h\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_console_entry_point_installs_the_start_up_handler() -> None:
    """The console entry point (and only it) takes over Ctrl-C, before importing the CLI."""
    code = (
        "import signal, sys\n"
        "signal.signal(signal.SIGINT, signal.default_int_handler)  # as in a terminal\n"
        "import dockfit._interrupt as I\n"
        "import dockfit.cli\n"
        "assert signal.getsignal(signal.SIGINT) is signal.default_int_handler\n"
        "assert not I.is_command_line()\n"
        "I.install_early()\n"
        "assert I.is_command_line()\n"
        "assert signal.getsignal(signal.SIGINT) is not signal.default_int_handler\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
