"""The execution engine: independent tasks on local processes or a Dask cluster.

:func:`run_tasks` evaluates ``fn(task)`` for every task and yields ``(index, result)`` as
results arrive, in any order; callers aggregate order-independently (integer counts) or
put results back in task order, so the outcome never depends on the engine, the number
of workers or the arrival order. The task list is fixed by the caller from the inputs
alone (never from the worker count): that, and per-task seeds, make results identical
for any ``--workers`` or ``--scheduler``.

Engines
-------
* in this process: ``workers == 1`` or a single task;
* local processes (``--workers N``, default the machine's cores): a
  :class:`concurrent.futures.ProcessPoolExecutor`; a worker that dies takes its pool with
  it, so the unfinished tasks are resubmitted to a new pool (at most
  :data:`MAX_RETRIES` times each);
* a running Dask distributed scheduler (``--scheduler tcp://HOST:PORT``, the extra
  ``pip install 'dockfit[dask]'``): tasks are submitted as futures; the scheduler
  recomputes a task whose worker was lost. An unreachable scheduler fails within
  :data:`CONNECT_TIMEOUT_S` seconds with :class:`~dockfit.errors.SchedulerError` (exit 4).

At most a window of tasks is in flight at once (results stream in and are released), so
memory stays bounded for any number of tasks. Ctrl-C cancels every outstanding task (Dask
futures are cancelled; local workers are terminated) and re-raises ``KeyboardInterrupt``.
A progress bar is shown on stderr when it is a terminal, nothing otherwise.
"""

from __future__ import annotations

import contextlib
import os
import re
from collections.abc import Callable, Iterator, Sequence
from typing import Any, TypeVar

from dockfit._progress import Progress, progress_enabled
from dockfit.errors import FeatureUnavailableError, SchedulerError, UsageError

__all__ = [
    "CONNECT_TIMEOUT_S",
    "MAX_RETRIES",
    "default_workers",
    "run_tasks",
    "tasks_run_here",
]

T = TypeVar("T")
R = TypeVar("R")

#: Seconds to wait for a Dask scheduler before giving up.
CONNECT_TIMEOUT_S = 10.0

#: Times a local task is resubmitted after its worker process died.
MAX_RETRIES = 3

_ADDRESS = re.compile(r"^(tcp|tls)://(\[[0-9a-fA-F:.]+\]|[A-Za-z0-9_.-]+):(\d{1,5})$")

#: Tasks this process has run as a worker (for tests: did the work run on the workers?).
_TASKS_RUN = 0


def default_workers() -> int:
    """Local worker processes when ``--workers`` is not given: the machine's cores.

    Returns
    -------
    int
        ``os.cpu_count()`` (at least 1).
    """
    return max(1, os.cpu_count() or 1)


def tasks_run_here() -> int:
    """Number of tasks this process has run through :func:`run_tasks` as a worker.

    Returns
    -------
    int
        The count (0 in a process that only submitted work).
    """
    return _TASKS_RUN


def _call(fn: Callable[[Any], Any], task: Any) -> Any:
    """Run one task in a worker (counted)."""
    global _TASKS_RUN
    _TASKS_RUN += 1
    return fn(task)


def _worker_init() -> None:
    """Local pool workers ignore SIGINT: the parent handles Ctrl-C and stops them."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def check_scheduler_address(address: str) -> str:
    """Validate a ``--scheduler`` address.

    Parameters
    ----------
    address : str
        ``tcp://HOST:PORT`` (or ``tls://HOST:PORT``).

    Returns
    -------
    str
        The address, stripped.

    Raises
    ------
    UsageError
        When it is not of that form.
    """
    a = address.strip()
    m = _ADDRESS.match(a)
    if not m or not (0 < int(m.group(3)) < 65536):
        raise UsageError(
            f"--scheduler {address!r} is not a Dask scheduler address; give tcp://HOST:PORT "
            "(the address 'dask scheduler' prints)"
        )
    return a


def _bar(show: bool, total: int, label: str) -> Progress:
    """The engine's bar: drawn at once, when shown and there is more than one task."""
    return Progress(total, enabled=show and total > 1, description=label or "working")


def run_tasks(
    fn: Callable[[T], R],
    tasks: Sequence[T],
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool | None = None,
    label: str = "",
    window: int | None = None,
    ordered: bool = False,
) -> Iterator[tuple[int, R]]:
    """Evaluate ``fn(task)`` for every task; yield ``(index, result)`` as results arrive.

    Parameters
    ----------
    fn : callable
        A module-level function (it is pickled by reference to the workers).
    tasks : sequence
        Picklable task descriptions.
    workers : int, optional
        Local worker processes (default :func:`default_workers`; 1 runs in this process).
        Ignored with ``scheduler``.
    scheduler : str, optional
        Address of a running Dask distributed scheduler, ``tcp://HOST:PORT``.
    progress : bool, optional
        Progress bar on stderr (default: when stderr is a terminal).
    label : str, optional
        Text of the progress bar.
    window : int, optional
        Most tasks in flight at once (default: 4 per worker, at least 8).
    ordered : bool, optional
        Yield in task order (results that arrive early wait in a buffer of at most
        ``window`` results; no task beyond the window is started).

    Yields
    ------
    (int, object)
        Task index and its result, in completion order.

    Raises
    ------
    UsageError
        On ``workers < 1`` or a malformed scheduler address.
    FeatureUnavailableError
        ``scheduler`` without Dask installed (exit 7).
    SchedulerError
        The scheduler cannot be reached (exit 4).
    """
    n = len(tasks)
    if scheduler is not None:
        addr = check_scheduler_address(scheduler)
        yield from _run_dask(fn, tasks, addr, progress_enabled(progress), label, window, ordered)
        return
    w = default_workers() if workers is None else int(workers)
    if w < 1:
        raise UsageError(f"--workers {w} must be at least 1")
    if w == 1 or n <= 1:
        bar = _bar(progress_enabled(progress), n, label)
        try:
            for i, t in enumerate(tasks):
                yield i, fn(t)
                bar.advance()
        finally:
            bar.close()
        return
    yield from _run_local(fn, tasks, min(w, n), progress_enabled(progress), label, window, ordered)


class _Order:
    """Deliver results as they come, or in task order with a bounded buffer."""

    def __init__(self, ordered: bool, win: int) -> None:
        self.ordered = ordered
        self.win = win
        self.next = 0  # next index to deliver (ordered)
        self.buf: dict[int, Any] = {}

    def may_submit(self, i: int) -> bool:
        return not self.ordered or i < self.next + self.win

    def deliver(self, i: int, res: Any) -> Iterator[tuple[int, Any]]:
        if not self.ordered:
            yield i, res
            return
        self.buf[i] = res
        while self.next in self.buf:
            yield self.next, self.buf.pop(self.next)
            self.next += 1


def _run_local(
    fn: Callable[[T], R],
    tasks: Sequence[T],
    workers: int,
    show: bool,
    label: str,
    window: int | None,
    ordered: bool,
) -> Iterator[tuple[int, R]]:
    import bisect
    from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    from dockfit._interrupt import deferred

    n = len(tasks)
    win = window or max(8, 4 * workers)
    order = _Order(ordered, win)
    todo = list(range(n))  # sorted: the next task is todo[0]
    tries = [0] * n
    bar: Progress | None = None
    ex: Any = None

    def stop(pool: Any) -> None:
        procs = list((getattr(pool, "_processes", None) or {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for proc in procs:
            proc.terminate()
        for proc in procs:
            proc.join(timeout=2.0)

    try:
        running: dict[Future[Any], int] = {}
        while todo or running:
            if ex is None:
                ex = ProcessPoolExecutor(max_workers=workers, initializer=_worker_init)
            with deferred():  # the workers fork inside submit: no Ctrl-C in at-fork hooks
                while todo and len(running) < win and order.may_submit(todo[0]):
                    i = todo.pop(0)
                    running[ex.submit(_call, fn, tasks[i])] = i
            if bar is None:  # after the first submit: the processes fork before this thread
                bar = _bar(show, n, label)
            done, _ = wait(list(running), return_when=FIRST_COMPLETED)
            broken = False
            for f in done:
                i = running.pop(f)
                try:
                    res = f.result()
                except BrokenProcessPool:
                    broken = True
                    tries[i] += 1
                    if tries[i] > MAX_RETRIES:
                        raise
                    bisect.insort(todo, i)
                    continue
                for item in order.deliver(i, res):
                    yield item
                    bar.advance()
            if broken:  # a worker died: its pool is gone; resubmit what was in flight
                for i in running.values():
                    bisect.insort(todo, i)
                running.clear()
                stop(ex)
                ex = None
        if ex is not None:
            ex.shutdown(wait=True)
            ex = None
    except BaseException:
        # Ctrl-C (or any failure): drop the queued tasks and stop the workers now
        if ex is not None:
            stop(ex)
        raise
    finally:
        if bar is not None:
            bar.close()


def _distributed() -> Any:
    """The ``distributed`` module (untyped: used through ``Any``)."""
    import importlib

    return importlib.import_module("distributed")


def _connect(address: str) -> Any:
    try:
        dist = _distributed()
    except ImportError:
        raise FeatureUnavailableError(
            "--scheduler needs Dask distributed, which is not installed; "
            "pip install 'dockfit[dask]' (or run without --scheduler)"
        ) from None
    import logging

    for name in ("distributed", "distributed.client", "distributed.comm"):
        logging.getLogger(name).setLevel(logging.CRITICAL)
    try:
        return dist.Client(address, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise SchedulerError(
            f"cannot reach the Dask scheduler at {address} within {CONNECT_TIMEOUT_S:g} s "
            f"({type(exc).__name__}); start it with 'dask scheduler' or check the address"
        ) from None


def _run_dask(
    fn: Callable[[T], R],
    tasks: Sequence[T],
    address: str,
    show: bool,
    label: str,
    window: int | None,
    ordered: bool,
) -> Iterator[tuple[int, R]]:
    import uuid

    client = _connect(address)
    as_completed = _distributed().as_completed
    n = len(tasks)
    try:
        n_workers = max(1, len(client.scheduler_info().get("workers", {})))
    except Exception:  # pragma: no cover - an old or odd scheduler
        n_workers = 1
    win = window or max(8, 4 * n_workers)
    order = _Order(ordered, win)
    tag = uuid.uuid4().hex[:12]
    futures: dict[Any, int] = {}
    bar = _bar(show, n, label)
    nxt = 0
    ac = as_completed(loop=client.loop)  # this client's loop: never a default client

    def fill() -> None:
        nonlocal nxt
        while nxt < n and len(futures) < win and order.may_submit(nxt):
            key = f"dockfit-{label or 'task'}-{tag}-{nxt}"
            f = client.submit(_call, fn, tasks[nxt], key=key, pure=False)
            futures[f] = nxt
            ac.add(f)
            nxt += 1

    try:
        fill()
        while futures:
            f = next(ac)
            i = futures.pop(f)
            res = f.result()
            f.release()
            for item in order.deliver(i, res):
                yield item
                bar.advance()
            fill()
    except BaseException:
        # Ctrl-C (or a failed task): cancel everything still queued or running
        with contextlib.suppress(Exception):  # the scheduler may be gone already
            client.cancel(list(futures), force=True)
        raise
    finally:
        bar.close()
        with contextlib.suppress(Exception):  # closing a broken connection
            client.close(timeout=5)
