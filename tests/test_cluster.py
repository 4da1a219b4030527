"""Scale-out on real engines: local processes, a Dask cluster of separate processes, Ctrl-C.

The Dask tests start ``dask scheduler --host 127.0.0.1 --port 0`` and two ``dask worker``
processes (loopback only), each in its own process group, and always kill the groups at
the end, also on failure. They check that results equal a one-process run with the same
seed, that the work ran on the workers, that a worker killed mid-run loses nothing, and
that Ctrl-C leaves no task running.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from helpers.inputs import write_run_manifest
from helpers.params import WORKED_EXAMPLE as BASE
from helpers.procs import kill_group

from dockfit import parallel
from dockfit.params import Params
from dockfit.probability import engine as engine_mod
from dockfit.probability import montecarlo
from dockfit.sim import sweep

DASK = Path(sys.executable).parent / "dask"
MC_ARGS = ["--m-c", "23", "--m-t", "15.1", "--m-pt", "0.003", "--k-c", "147", "--d-dc",
           "0.0103", "--t-d", "1.5", "--dist", "u0=uniform:0.012:0.03"]  # fmt: skip


class _Cluster:
    """``dask scheduler`` + ``dask worker`` processes on 127.0.0.1."""

    def __init__(self, tmp: Path, n_workers: int = 2) -> None:
        self.procs: list[subprocess.Popen[bytes]] = []
        self.workers: list[subprocess.Popen[bytes]] = []
        sched_file = tmp / "scheduler.json"
        env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
        log = (tmp / "scheduler.log").open("wb")
        self.procs.append(
            subprocess.Popen(
                [
                    str(DASK),
                    "scheduler",
                    "--host",
                    "127.0.0.1",
                    "--port",
                    "0",
                    "--no-dashboard",
                    "--scheduler-file",
                    str(sched_file),
                ],
                stdout=log,
                stderr=subprocess.STDOUT,
                start_new_session=True,
                env=env,
            )
        )
        deadline = time.monotonic() + 60
        while not sched_file.exists() or not sched_file.read_text().strip():
            if time.monotonic() > deadline or self.procs[0].poll() is not None:
                self.close()
                raise RuntimeError("the dask scheduler did not start")
            time.sleep(0.1)
        time.sleep(0.2)
        self.address = json.loads(sched_file.read_text())["address"]
        for i in range(n_workers):
            wl = (tmp / f"worker{i}.log").open("wb")
            w = subprocess.Popen(
                [str(DASK), "worker", self.address, "--nthreads", "1", "--nworkers", "1",
                 "--no-nanny", "--no-dashboard", "--host", "127.0.0.1", "--name", f"w{i}"],
                stdout=wl, stderr=subprocess.STDOUT, start_new_session=True, env=env,
            )  # fmt: skip
            self.procs.append(w)
            self.workers.append(w)
        from distributed import Client

        self.client = Client(self.address, timeout=30)
        self.client.wait_for_workers(n_workers, timeout=120)

    def worker_pids(self) -> dict[str, int]:
        """Worker address -> its process id."""
        return dict(self.client.run(os.getpid))

    def tasks_run(self) -> dict[str, int]:
        """Worker address -> dockfit tasks it ran."""
        return dict(self.client.run(parallel.tasks_run_here))

    def dockfit_tasks(self) -> list[str]:
        def keys(dask_scheduler):  # type: ignore[no-untyped-def]
            return [str(k) for k in dask_scheduler.tasks if "dockfit" in str(k)]

        return list(self.client.run_on_scheduler(keys))

    def close(self) -> None:
        client = getattr(self, "client", None)
        if client is not None:
            with contextlib.suppress(Exception):
                client.close(timeout=5)
        for p in reversed(self.procs):
            kill_group(p)


@pytest.fixture
def cluster(tmp_path: Path) -> Iterator[_Cluster]:
    c = _Cluster(tmp_path)
    try:
        yield c
    finally:
        c.close()


def _twin_manifest(tmp: Path, n: int = 3) -> Path:
    from dockfit import theory as T
    from dockfit.twin.mcap_writer import write_mcap
    from dockfit.twin.recording import make_twin

    mu = float(T.two_body_mass(23.0, 15.1))
    runs = []
    for i, u0 in enumerate(np.linspace(0.019, 0.035, n)):
        kc = float(T.equivalent_stiffness_self_consistent(130.0, 0.002, u0, mu))
        prm = Params(m_c=23.0, m_t=15.1, m_pt=0.003, k_cp=130.0, k_c=kc, b_c=3.0, d_dc=0.0103)
        write_mcap(make_twin(prm, float(u0), seed=20 + i, mode="impedance"), tmp / f"run{i}.mcap")
        runs.append({"case": f"A-{i}", "file": f"run{i}.mcap"})
    return write_run_manifest(tmp / "campaign.toml", runs, defaults={"t_d": 1.5})


# ---------------------------------------------------------------------------------------
# local processes
# ---------------------------------------------------------------------------------------


@pytest.mark.slow
def test_manifest_runs_analysed_in_parallel_give_the_same_campaign(tmp_path: Path) -> None:
    from dockfit.pipeline.manifest import load_campaign

    m = _twin_manifest(tmp_path)
    one = load_campaign(m, progress=False, workers=1)
    two = load_campaign(m, progress=False, workers=2)
    pd.testing.assert_frame_equal(one.table, two.table, check_exact=True)
    assert list(two.runs) == list(one.runs) == ["A-0", "A-1", "A-2"]


@pytest.mark.slow
def test_a_dead_local_worker_is_replaced_and_nothing_is_lost() -> None:
    tasks = list(range(12))
    got = dict(parallel.run_tasks(_die_once, tasks, workers=2, window=4))
    assert got == {i: i * i for i in tasks}


def _die_once(i: int) -> int:
    """Kill this worker process the first time task 5 runs (a marker file remembers)."""
    marker = Path(os.environ.get("DOCKFIT_TEST_MARKER", "/nonexistent")) / "died"
    if i == 5 and marker.parent.exists() and not marker.exists():
        marker.write_text("x")
        os.kill(os.getpid(), signal.SIGKILL)
    time.sleep(0.05)
    return i * i


@pytest.fixture(autouse=True)
def _marker(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("DOCKFIT_TEST_MARKER", str(tmp_path))


def _children(pid: int) -> list[int]:
    import psutil

    try:
        return [c.pid for c in psutil.Process(pid).children(recursive=True)]
    except psutil.NoSuchProcess:
        return []


def _alive(pids: list[int]) -> list[int]:
    import psutil

    out = []
    for p in pids:
        try:
            if psutil.Process(p).status() != psutil.STATUS_ZOMBIE:
                out.append(p)
        except psutil.NoSuchProcess:
            pass
    return out


@pytest.mark.slow
def test_ctrl_c_stops_local_workers(tmp_path: Path) -> None:
    cmd = [sys.executable, "-m", "dockfit", "montecarlo", *MC_ARGS, "--samples", "400000",
           "--workers", "2", "--json", str(tmp_path / "r.json")]  # fmt: skip
    p = subprocess.Popen(cmd, stderr=subprocess.PIPE, start_new_session=True)
    try:
        kids: list[int] = []
        deadline = time.monotonic() + 60
        while len(kids) < 2 and time.monotonic() < deadline:
            time.sleep(0.2)
            kids = _children(p.pid)
        assert len(kids) >= 2, "the workers did not start"
        time.sleep(1.0)
        p.send_signal(signal.SIGINT)
        rc = p.wait(timeout=60)
        err = p.stderr.read().decode() if p.stderr else ""
        assert rc == 130, err
        assert "interrupted" in err and "Traceback" not in err
        deadline = time.monotonic() + 10
        while _alive(kids) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not _alive(kids), "worker processes left running"
        assert not (tmp_path / "r.json").exists()
    finally:
        kill_group(p)


@pytest.mark.slow
def test_progress_bar_on_a_terminal_only(tmp_path: Path) -> None:
    import pty

    cmd = [sys.executable, "-m", "dockfit", "montecarlo", *MC_ARGS, "--samples", "20000",
           "--workers", "1", "--json", str(tmp_path / "r.json")]  # fmt: skip
    master, slave = pty.openpty()
    p = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=slave)
    os.close(slave)
    chunks = []
    while True:
        try:
            b = os.read(master, 4096)
        except OSError:
            break
        if not b:
            break
        chunks.append(b)
    p.wait(timeout=120)
    os.close(master)
    out = b"".join(chunks).decode(errors="replace")
    assert p.returncode == 0
    assert "montecarlo" in out and ("%" in out or "━" in out), out[:500]
    q = subprocess.run(cmd, capture_output=True, timeout=120)
    assert q.returncode == 0 and q.stderr == b""  # nothing on a non-terminal


# ---------------------------------------------------------------------------------------
# a Dask cluster of separate processes
# ---------------------------------------------------------------------------------------


@pytest.mark.slow
def test_montecarlo_and_sweep_on_dask_equal_one_process(
    cluster: _Cluster, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(engine_mod, "TASK_SIMULATIONS", 4096)
    kw = dict(samples=10000, seed=11, grid={"k_c": [150.0, 250.0, 350.0]}, target=0.6)
    dists = ["u0=uniform:0.012:0.03", "b_c=uniform:0.3:2"]
    local = montecarlo(BASE, dists, workers=1, **kw)
    before = sum(cluster.tasks_run().values())
    remote = montecarlo(BASE, dists, scheduler=cluster.address, **kw)
    assert np.array_equal(remote.n_docked, local.n_docked)
    assert np.array_equal(remote.n_valid, local.n_valid)
    assert np.array_equal(remote.t_tot_q50, local.t_tot_q50)
    assert remote.target_met == local.target_met
    ran = cluster.tasks_run()
    assert sum(ran.values()) - before == 9  # 3 chunks x 3 points, each on a worker
    assert all(v > 0 for v in ran.values()), ran  # both workers took part
    assert parallel.tasks_run_here() == 0  # nothing ran in this process
    grid = {"k_c": np.linspace(130, 400, 9), "u0": np.linspace(0.015, 0.04, 5)}
    pd.testing.assert_frame_equal(
        sweep(BASE, grid), sweep(BASE, grid, scheduler=cluster.address), check_exact=True
    )


@pytest.mark.slow
def test_identify_manifest_on_dask_equals_one_process(cluster: _Cluster, tmp_path: Path) -> None:
    m = _twin_manifest(tmp_path)
    outs = []
    for extra in (["--workers", "1"], ["--scheduler", cluster.address]):
        p = subprocess.run(
            [sys.executable, "-m", "dockfit", "identify", str(m), "--json", "-", *extra],
            capture_output=True, text=True, timeout=300,
        )  # fmt: skip
        assert p.returncode == 0, p.stderr
        outs.append(json.loads(p.stdout))
    assert outs[0] == outs[1]
    assert sum(cluster.tasks_run().values()) == 3


@pytest.mark.slow
def test_a_killed_dask_worker_loses_nothing(
    cluster: _Cluster, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(engine_mod, "TASK_SIMULATIONS", 8192)
    kw = dict(
        samples=4 * engine_mod.CHUNK_SAMPLES, seed=5, grid={"k_c": [150.0, 200.0, 300.0, 400.0]}
    )
    dists = ["u0=uniform:0.012:0.03", "b_c=uniform:0.3:2"]
    local = montecarlo(BASE, dists, workers=1, **kw)
    box: dict[str, object] = {}

    def run() -> None:
        try:
            box["res"] = montecarlo(BASE, dists, scheduler=cluster.address, **kw)
        except BaseException as exc:  # pragma: no cover - reported below
            box["err"] = exc

    th = threading.Thread(target=run)
    th.start()
    pids = cluster.worker_pids()
    victim = None
    deadline = time.monotonic() + 120
    while victim is None and time.monotonic() < deadline:
        busy = {w: ks for w, ks in cluster.client.processing().items() if ks}
        done = sum(cluster.tasks_run().values())
        if done >= 1 and busy:
            victim = next(iter(busy))
        time.sleep(0.05)
    assert victim is not None, "no task was running"
    os.kill(pids[victim], signal.SIGKILL)  # mid-run, with a task in flight
    th.join(timeout=300)
    assert not th.is_alive() and "err" not in box, box.get("err")
    remote = box["res"]
    assert np.array_equal(remote.n_valid, local.n_valid)  # complete ...
    assert np.array_equal(remote.n_docked, local.n_docked)  # ... and unchanged
    assert np.array_equal(remote.t_tot_q95, local.t_tot_q95)
    assert len(cluster.client.scheduler_info()["workers"]) == 1


@pytest.mark.slow
def test_ctrl_c_cancels_the_dask_tasks(cluster: _Cluster, tmp_path: Path) -> None:
    cmd = [sys.executable, "-m", "dockfit", "montecarlo", *MC_ARGS, "--samples", "400000",
           "--vary", "k_c=130:400:6", "--scheduler", cluster.address,
           "--json", str(tmp_path / "r.json")]  # fmt: skip
    p = subprocess.Popen(cmd, stderr=subprocess.PIPE, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            if any(cluster.client.processing().values()):
                break
            time.sleep(0.1)
        else:
            pytest.fail("no task reached the workers")
        p.send_signal(signal.SIGINT)
        rc = p.wait(timeout=60)
        err = p.stderr.read().decode() if p.stderr else ""
        assert rc == 130 and "Traceback" not in err, err
        deadline = time.monotonic() + 30
        while (cluster.dockfit_tasks() or any(cluster.client.processing().values())) and (
            time.monotonic() < deadline
        ):
            time.sleep(0.2)
        assert not cluster.dockfit_tasks(), "tasks left on the scheduler"
        assert not any(cluster.client.processing().values()), "tasks still running"
    finally:
        kill_group(p)


@pytest.mark.slow
def test_local_cluster_with_processes(tmp_path: Path) -> None:
    from distributed import LocalCluster

    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as lc:
        grid = {"k_cp": np.linspace(130, 400, 7), "u0": np.linspace(0.015, 0.04, 4)}
        base = BASE.merged({"p": 0.002})
        a = sweep(base, grid, mode="passive")
        b = sweep(base, grid, mode="passive", scheduler=lc.scheduler_address)
        pd.testing.assert_frame_equal(a, b, check_exact=True)


@pytest.mark.slow
def test_unreachable_scheduler_on_the_command_line(tmp_path: Path) -> None:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    t0 = time.monotonic()
    p = subprocess.run(
        [sys.executable, "-m", "dockfit", "montecarlo", *MC_ARGS, "--scheduler",
         f"tcp://127.0.0.1:{port}"], capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert p.returncode == 4, p.stderr
    assert p.stderr.count("\n") == 1 and "cannot reach the Dask scheduler" in p.stderr
    assert time.monotonic() - t0 < 120  # bounded: no hang (the timeout is 10 s)
