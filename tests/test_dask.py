"""Sweeps on a real Dask cluster: a scheduler and two workers as separate processes on 127.0.0.1.

Before, ``run_sweep(..., scheduler="tcp://HOST:PORT")``, the form the README shows,
always failed with ``ValueError: No clients found`` unless the caller had opened a
default ``Client`` (the sweep's own client is never made the default one).
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

distributed = pytest.importorskip("dask.distributed")

from codegen.sweep import SimulationTask, journal_path, run_sweep  # noqa: E402

# each point a few hundred milliseconds, so that a worker can be killed while it computes
TASK = SimulationTask(model="friction_lugre", t_end=1500.0, perturb={"x": 1.0}, window=100.0, rtol=1e-6)
GRID = {"v_b": list(np.linspace(0.5, 1.0, 6)), "Kc": [0.0, 0.5]}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)


def _no_default_client() -> bool:
    try:
        distributed.default_client()
    except ValueError:
        return True
    return False


@pytest.fixture
def cluster(tmp_path):
    """``dask scheduler`` and two ``dask worker`` processes (no nanny: the PID is the worker)."""
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = dict(os.environ)
    logs = [open(tmp_path / f"{n}.log", "w") for n in ("scheduler", "worker0", "worker1")]
    procs = [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                               "--port", str(port), "--no-dashboard"], cwd=tmp_path, env=env,
                              stdout=logs[0], stderr=subprocess.STDOUT)]
    try:
        for k in (0, 1):
            procs.append(subprocess.Popen(
                [sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1",
                 "--no-nanny", "--no-dashboard", "--name", f"w{k}", "--local-directory",
                 str(tmp_path / f"w{k}")], cwd=tmp_path, env=env, stdout=logs[k + 1],
                stderr=subprocess.STDOUT))
        deadline = time.monotonic() + 30
        while True:  # both workers registered; the probe client is closed again before the test
            try:
                with distributed.Client(address, timeout=5, set_as_default=False) as c:
                    if len(c.scheduler_info()["workers"]) == 2:
                        break
            except OSError:
                pass
            if time.monotonic() > deadline:
                raise RuntimeError("the Dask cluster did not start: "
                                   + (tmp_path / "scheduler.log").read_text()[-2000:])
            time.sleep(0.3)
        yield address, procs
    finally:
        for p in reversed(procs):
            _stop(p)
        for f in logs:
            f.close()


def test_address_sweep_survives_a_killed_worker(cluster, tmp_path):
    address, procs = cluster
    local = run_sweep(TASK, GRID, workers=2, progress=False)
    assert _no_default_client()
    out = tmp_path / "sweep.nc"
    box: dict = {}

    def run():
        try:
            box["ds"] = run_sweep(TASK, GRID, scheduler=address, chunk=1, out=out, progress=False)
        except BaseException as e:  # reported by the main thread
            box["error"] = e

    th = threading.Thread(target=run)
    th.start()
    jp = journal_path(out)
    deadline = time.monotonic() + 60
    # kill worker 1 once two points are journaled and the sweep is still running
    while th.is_alive() and time.monotonic() < deadline:
        if os.path.exists(jp) and sum(1 for _ in open(jp)) >= 3:  # header + two records
            break
        time.sleep(0.05)
    killed_while_running = th.is_alive()
    procs[2].send_signal(signal.SIGKILL)
    procs[2].wait(timeout=10)
    th.join(timeout=120)
    assert not th.is_alive()
    assert "error" not in box, repr(box.get("error"))
    assert killed_while_running, "the sweep finished before a worker could be killed"
    ds = box["ds"]
    assert ds.identical(local)                    # same dataset, no point lost
    n = len(GRID["v_b"]) * len(GRID["Kc"])
    assert ds["status"].size == n and np.all(ds["status"].values == 0)
    assert np.isfinite(ds["ptp_x"].values).sum() == n
    assert _no_default_client()


def test_cluster_object_and_client_work_without_a_default_client():
    grid = {"v_b": [0.6, 0.9], "Kc": [0.0]}
    task = SimulationTask(model="friction_lugre", t_end=30.0, perturb={"x": 1.0}, window=10.0)
    local = run_sweep(task, grid, workers=1, progress=False)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as lc:
        assert _no_default_client()
        assert run_sweep(task, grid, scheduler=lc, progress=False).identical(local)
        with distributed.Client(lc, set_as_default=False) as client:
            assert run_sweep(task, grid, scheduler=client, progress=False).identical(local)
        assert _no_default_client()
