"""Process groups of the subprocesses a test starts (each in a session of its own)."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
from typing import Any


def group_alive(pgid: int) -> bool:
    """Whether any process of the group ``pgid`` is left."""
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


def kill_group(p: subprocess.Popen[Any], timeout: float = 10) -> None:
    """SIGKILL the process group led by ``p`` and reap ``p`` (gone already is fine)."""
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(p.pid, signal.SIGKILL)
    with contextlib.suppress(subprocess.TimeoutExpired):
        p.wait(timeout=timeout)
