"""Locks across processes: a stale sweep lock has one new owner, and one model is compiled once.

Before: two processes taking over one stale sweep lock both got it in 64 of 200 trials
(each removed the lock file and created its own, the second removing the first's);
two processes building one model file at once failed in 3 of 5 ``build --model``
trials and 7 of 10 first-use builds (ranlib "unable to copy", CMake errors).
"""

from __future__ import annotations

import multiprocessing
import os
import socket
import stat
import subprocess
import sys
import textwrap

import pytest

from codegen.sweep.journal import SweepLock

fcntl = pytest.importorskip("fcntl")


def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def _contender(out: str, start, results, release) -> None:
    start.wait(10)
    lock = SweepLock(out)
    try:
        lock.acquire()
    except ValueError as e:
        results.put(("refused", str(e)))
        return
    results.put(("owner", os.getpid()))
    release.wait(10)     # hold the lock until every contender has tried
    lock.release()


TRIALS = 50


def stale_lock_trial(out: str) -> int:
    """Two processes take over one stale sweep lock at once; returns the number that got it (1 is right).

    The one that got it is named in the lock file while it holds it; the other is refused
    with a message naming the lock file; the lock file is gone once released.
    """
    ctx = multiprocessing.get_context("fork")
    with open(out + ".lock", "w") as fh:    # left by a killed run on this host
        fh.write(f"{socket.gethostname()} {_dead_pid()}\n")
    start, release, results = ctx.Barrier(2), ctx.Event(), ctx.Queue()
    procs = [ctx.Process(target=_contender, args=(out, start, results, release)) for _ in range(2)]
    for p in procs:
        p.start()
    try:
        got = [results.get(timeout=20) for _ in procs]
        owners = [g for g in got if g[0] == "owner"]
        if len(owners) == 1:
            # the lock file names the owner while it holds it
            host, pid = open(out + ".lock").read().split()
            assert (host, int(pid)) == (socket.gethostname(), owners[0][1])
            refused = [g[1] for g in got if g[0] == "refused"][0]
            assert "is being written by" in refused and "lock file" in refused
    finally:
        release.set()
        for p in procs:
            p.join(20)
    for p in procs:
        assert p.exitcode == 0
    assert not os.path.exists(out + ".lock")
    return len(owners)


def test_two_processes_taking_over_one_stale_lock_get_one_owner(tmp_path):
    out = str(tmp_path / "sweep.nc")
    counts = [stale_lock_trial(out) for _ in range(TRIALS)]
    assert counts == [1] * TRIALS


def test_lock_naming_a_live_process_or_another_host_is_refused(tmp_path):
    out = str(tmp_path / "sweep.nc")
    live = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        for owner in (f"{socket.gethostname()} {live.pid}", f"other-host.invalid {_dead_pid()}"):
            with open(out + ".lock", "w") as fh:
                fh.write(owner + "\n")
            with pytest.raises(ValueError, match=r"out .* is being written by process \d+ on .*lock file"):
                SweepLock(out).acquire()
            assert open(out + ".lock").read().strip() == owner    # left as it was
    finally:
        live.kill()
        live.wait()


# -- two processes building one user model at once --------------------------------------

RL_MODEL = '''
from codegen.model import DDEModel, Param, delayed_symbol, param_symbol, state_symbol

y = state_symbol("y")
MODEL = DDEModel("rl_race", states=["y"], params=[Param("a", 0.5), Param("T", 1.0)],
                 delays=["T"], rhs=[-param_symbol("a") * delayed_symbol("y", "T")])
'''

FIRST_USE = textwrap.dedent("""
    import sys, codegen
    r = codegen.integrate(sys.argv[1], {"a": 0.5}, (0, 20), [1.0], dense_output=True)
    # y' = -a y(t - T) with a T = 0.5 < pi/2 decays; y(1) = 1 - a exactly
    print(r.status, r.sol(1.0)[0])
""")


def _counting_cmake(tmp_path) -> dict:
    """PATH with a ``cmake`` that logs each call (one line per call) and runs the real one."""
    real = subprocess.run(["which", "cmake"], capture_output=True, text=True).stdout.strip()
    if not real:
        pytest.skip("cmake not on PATH")
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    wrapper = bin_dir / "cmake"
    wrapper.write_text(f'#!/bin/sh\necho "$$ $*" >> "{tmp_path / "cmake.log"}"\nexec "{real}" "$@"\n')
    wrapper.chmod(wrapper.stat().st_mode | stat.S_IXUSR)
    return {"PATH": f"{bin_dir}{os.pathsep}{os.environ['PATH']}"}


def _compiles(tmp_path) -> int:
    log = tmp_path / "cmake.log"
    return sum(" --build " in f" {ln} " for ln in log.read_text().splitlines()) if log.exists() else 0


def build_race(tmp_path, how: str) -> None:
    """Two processes build one model file at once (``how``: ``build --model`` or ``first use``).

    Both succeed, CMake builds once, and the results are right (assertions).
    """
    src = tmp_path / "rl_race.py"
    src.write_text(RL_MODEL)
    env = dict(os.environ, CODEGEN_LIB_DIR=str(tmp_path / "lib"), **_counting_cmake(tmp_path))
    if how == "build --model":
        cmd = [sys.executable, "-m", "codegen", "build", "--model", str(src), "--out", str(tmp_path / "gen"),
               "--build-dir", str(tmp_path / "cmake")]
    else:
        cmd = [sys.executable, "-c", FIRST_USE, str(src)]
    procs = [subprocess.Popen(cmd, cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True) for _ in range(2)]
    outs = [p.communicate(timeout=300) for p in procs]
    for p, (_, se) in zip(procs, outs):
        assert p.returncode == 0, se
    assert _compiles(tmp_path) == 1
    if how == "build --model":
        said = sorted(so.strip().splitlines()[-1].split()[0] for so, _ in outs)
        assert said == ["compiled", "up"]        # the one that waited: "up to date: ..."
    else:
        for so, _ in outs:
            status, y1 = so.split()
            assert status == "0" and abs(float(y1) - 0.5) < 1e-4


@pytest.mark.parametrize("how", ["build --model", "first use"])
def test_two_processes_building_one_model_compile_it_once(tmp_path, how):
    build_race(tmp_path, how)


HOLDER = textwrap.dedent("""
    import sys, time
    from pathlib import Path
    from codegen.build.compile import build_lock
    with build_lock(Path(sys.argv[1])):
        print("held", flush=True)
        time.sleep(60)
""")


def test_build_lock_waits_for_its_holder_and_is_free_once_the_holder_is_killed(tmp_path):
    import signal
    import threading
    import time

    from codegen.build.compile import build_lock

    holder = subprocess.Popen([sys.executable, "-c", HOLDER, str(tmp_path / "b")], stdout=subprocess.PIPE,
                              text=True)
    assert holder.stdout.readline().strip() == "held"
    got = threading.Event()

    def take():
        with build_lock(tmp_path / "b"):
            got.set()

    th = threading.Thread(target=take, daemon=True)
    th.start()
    assert not got.wait(1.0)              # serialised: the holder (alive, mid-"build") keeps it
    holder.send_signal(signal.SIGKILL)    # killed mid-build: the kernel drops its flock
    holder.wait()
    t0 = time.monotonic()
    assert got.wait(10) and time.monotonic() - t0 < 2
    th.join(5)
