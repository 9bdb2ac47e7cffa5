"""Work that can be stopped, and loops with bounds.

Before: Ctrl-C during a long ``integrate`` had no effect (still running 16 s after
SIGINT); a KeyboardInterrupt raised in a history callable was swallowed into
status -6; ``hopf_curves(..., h=inf)`` and ``hopf_continue(h0=inf)`` never
returned; ``hopf_points(grid=10**9)`` ran for minutes.  The Lyapunov tangent loop
did not poll for signals (Ctrl-C had no effect until the end of the span), and a
command stopped by Ctrl-C printed a traceback.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import codegen
from codegen.build.extension import load_extension

LONG_INTEGRATION = """
import sys, time, codegen
m = codegen.get_model("friction_lugre")
u0 = codegen.equilibrium(m, {"v_b": 0.76}) + [1.0, 0.0, 0.0]
print("start", flush=True)
t0 = time.perf_counter()
try:
    codegen.integrate(m, {"v_b": 0.76}, (0, 1e9), u0, t_eval=[0.0, 1e9], max_steps=2**40)
except KeyboardInterrupt:
    print(f"interrupted after {time.perf_counter() - t0:.2f} s", flush=True)
    sys.exit(3)
print("finished", flush=True)
"""

LONG_CONTINUATION = """
import sys, time, numpy as np
from codegen.build.extension import load_extension
import codegen
m = codegen.get_model("friction_lugre")
ext = load_extension("_dde")
pts = codegen.hopf_points(m, {"Kc": 0.5, "T": 1.0}, "v_b", (0.05, 3))
p = np.asarray(m.param_vector(m.resolve(pts[0].params)), float)
ix, iy = m.param_names.index("v_b"), m.param_names.index("Kc")
print("start", flush=True)
try:
    # tiny steps, huge buffer: runs for minutes unless stopped
    ext.hopf_continue(m.name, p, ix, iy, (0.05, 3.0, 0.0, 3.0), pts[0].omega, 1, (1e-9, 1e-9, 1e-9),
                      1e-12, 8, 10**7)
except KeyboardInterrupt:
    sys.exit(3)
print("finished", flush=True)
"""


LONG_LYAPUNOV = """
import sys, time, codegen
m = codegen.get_model("friction_lugre")
u0 = codegen.equilibrium(m, {"v_b": 0.76}) + [1.0, 0.0, 0.0]
print("start", flush=True)
try:
    codegen.lyapunov_exponents(m, {"v_b": 0.76}, u0, (0, 1e7), n=2)
except KeyboardInterrupt:
    sys.exit(3)
print("finished", flush=True)
"""


def _interrupt(script: str, tmp_path, wait: float = 1.0):
    proc = subprocess.Popen([sys.executable, "-c", script], cwd=tmp_path, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "start"
        time.sleep(wait)
        assert proc.poll() is None, "the work ended before it could be interrupted"
        sent = time.monotonic()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=20)
        return proc.returncode, time.monotonic() - sent, out, err
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_sigint_stops_a_long_integration(tmp_path):
    rc, delay, out, err = _interrupt(LONG_INTEGRATION, tmp_path)
    assert rc == 3, (out, err)
    assert "interrupted" in out
    assert delay < 5.0   # polled every 64 step attempts: milliseconds, plus process teardown


def test_sigint_stops_a_long_lyapunov_run(tmp_path):
    rc, delay, out, err = _interrupt(LONG_LYAPUNOV, tmp_path, wait=0.3)
    assert rc == 3, (out, err)
    assert delay < 2.0   # the tangent loop polls as the integrator does


# each command with work that runs for minutes; SIGINT once its compiled module is loaded
LONG_COMMANDS = {
    "simulate": ["--t-end", "1e9", "--perturb", "x=1"],
    "lyapunov": ["--t-end", "1e7", "--perturb", "x=1"],
    "chart": ["--x", "Kc", "0", "3", "--y", "T", "0.05", "10", "--labels", "1000", "--out", "c.png"],
    "surface": ["--n-vb", "20000", "--out", "s.png"],
    "danger": ["--x", "v_b", "0.3", "1.2", "--y", "Kc", "0", "0.5", "--set", "T=1", "--labels", "40"],
    "orbits": ["--vary", "v_b", "--range", "0.05", "3", "--set", "Kc=0.5", "--set", "T=1", "--at", "0.5",
               "--lyapunov", "1e6"],
}


def _module_loaded(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/maps") as f:
            return "/_dde." in f.read()
    except OSError:
        return False


def sigint_command_trial(cmd: str, tmp_path) -> None:
    """SIGINT to a running command once its compiled module is loaded: exit 130 within 2 s,
    one line on stderr, nothing written (assertions)."""
    proc = subprocess.Popen([sys.executable, "-m", "codegen", cmd, *LONG_COMMANDS[cmd]], cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        t0 = time.monotonic()
        while not _module_loaded(proc.pid) and proc.poll() is None and time.monotonic() - t0 < 60:
            time.sleep(0.02)
        time.sleep(0.3)   # into the long part
        assert proc.poll() is None, f"{cmd} ended before it could be interrupted: {proc.stderr.read()}"
        sent = time.monotonic()
        proc.send_signal(signal.SIGINT)
        err = proc.communicate(timeout=30)[1]
        delay = time.monotonic() - sent
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"interrupted: {cmd} stopped by Ctrl-C"), err
    assert "kept" in lines[0] or "written" in lines[0]
    assert delay < 2.0, f"{cmd} took {delay:.2f} s to stop"
    assert sorted(os.listdir(tmp_path)) == []     # nothing half-written


@pytest.mark.skipif(not os.path.exists("/proc/self/maps"), reason="needs /proc to see the module loaded")
@pytest.mark.parametrize("cmd", sorted(LONG_COMMANDS))
def test_sigint_to_a_command_prints_one_line(cmd, tmp_path):
    sigint_command_trial(cmd, tmp_path)


def test_sigint_stops_a_long_continuation(tmp_path):
    rc, delay, out, err = _interrupt(LONG_CONTINUATION, tmp_path)
    assert rc == 3, (out, err)
    assert delay < 5.0


@pytest.mark.parametrize("exc", [KeyboardInterrupt, RuntimeError, ZeroDivisionError])
def test_history_callable_exceptions_propagate_as_themselves(exc):
    def hist(t):
        if t < -0.25:
            raise exc("from the history")
        return [1.0]
    with pytest.raises(exc):
        codegen.integrate("linear_dde", None, (0, 3), hist, method="dopri5")


def test_continuation_with_infinite_steps_is_refused():
    m = codegen.get_model("friction_lugre")
    with pytest.raises(ValueError, match=r"\bh must be > 0 and finite"):
        codegen.hopf_curves(m, {"v_b": 0.4}, x=("Kc", 0, 3), y=("T", 0.05, 10), h=math.inf)
    with pytest.raises(ValueError, match=r"\bhmax must be"):
        codegen.hopf_curves(m, {"v_b": 0.4}, x=("Kc", 0, 3), y=("T", 0.05, 10), hmax=math.nan)
    with pytest.raises(ValueError, match=r"\btol must be"):
        codegen.hopf_curves(m, {"v_b": 0.4}, x=("Kc", 0, 3), y=("T", 0.05, 10), tol=-1.0)
    ext = load_extension("_dde")
    p = np.asarray(m.param_vector(m.resolve({"v_b": 0.4})), float)
    ix, iy = m.param_names.index("Kc"), m.param_names.index("T")
    for steps, word in [((math.inf, 1e-7, 0.03), "h0"), ((0.01, 1e-7, math.inf), "hmax"),
                        ((0.01, 0.0, 0.03), "hmin")]:
        with pytest.raises(ValueError, match=word):
            ext.hopf_continue(m.name, p, ix, iy, (0.0, 3.0, 0.05, 10.0), 1.0, 1, steps, 1e-12, 8, 100)


def test_hopf_points_grid_is_bounded():
    with pytest.raises(ValueError, match=r"grid must be an integer in \[8, 1000000\]"):
        codegen.hopf_points("friction_lugre", {"Kc": 0.5}, "v_b", (0.05, 3), grid=10**9)


def test_hopf_curves_large_steps_find_every_curve():
    """hmax=0.3 used to merge seeds of three curves into one (the dedup radius was 3 hmax)."""
    args = ("friction_lugre", {"v_b": 0.4}, ("Kc", 0, 3), ("T", 0.05, 10))
    fine = codegen.hopf_curves(*args)
    coarse = codegen.hopf_curves(*args, hmax=0.25)
    assert len(fine) == 3 and len(coarse) == len(fine)
    with pytest.raises(ValueError, match="hmax must be <= 0.25"):
        codegen.hopf_curves(*args, hmax=0.3)


# -- bounds on memory and integer arguments -------------------------------------------------

def test_max_steps_beyond_a_c_long_is_a_value_error():
    """It used to raise OverflowError from the argument conversion."""
    for bad in (2**63, 0, -1, 1.5, True):
        with pytest.raises(ValueError, match="max_steps"):
            codegen.integrate("linear_dde", None, (0, 3), [1.0], max_steps=bad)


def test_stored_output_is_capped_with_a_status():
    m = codegen.get_model("friction_lugre")
    u0 = codegen.equilibrium(m, {"v_b": 0.76}) + [1.0, 0.0, 0.0]
    for dense in (False, True):
        r = codegen.integrate(m, {"v_b": 0.76}, (0, 1e4), u0, max_output_bytes=1e5, dense_output=dense)
        stored = r.t.nbytes + r.y.nbytes + (r.sol.c.nbytes + r.sol.t.nbytes + r.sol.h.nbytes if dense else 0)
        assert r.status == -10 and r.status_name == "output_full" and not r.success
        assert "max_output_bytes" in r.message and 0 < r.t_final < 1e4
        assert 0.9e5 < stored <= 1e5          # filled up to the cap, never beyond
    with pytest.raises(ValueError, match="t_eval needs"):
        codegen.integrate(m, {"v_b": 0.76}, (0, 1e4), u0, t_eval=np.linspace(0, 1e4, 10**5),
                          max_output_bytes=1e5)
    with pytest.raises(ValueError, match="exceeds the machine's memory"):
        codegen.integrate(m, {"v_b": 0.76}, (0, 1), u0, max_output_bytes=1e30)
    # t_eval thins the output: a long run within a small cap
    r = codegen.integrate(m, {"v_b": 0.76}, (0, 1e4), u0, t_eval=np.linspace(0, 1e4, 101),
                          max_output_bytes=1e5)
    assert r.success and r.y.shape == (3, 101)


@pytest.mark.parametrize("value", [1e308, -1e308, 1e200])
def test_huge_history_never_gives_a_non_finite_success(value):
    for name, n in (("wright", 1), ("delayed_duffing", 2), ("friction_lugre", 3)):
        for method in ("dopri5", "rodas4"):
            r = codegen.integrate(name, None, (0, 3), [value] * n, dense_output=True, method=method)
            if r.success:
                assert np.all(np.isfinite(r.y))
                assert np.all(np.isfinite(r.sol(np.linspace(r.sol.t_min, r.sol.t_max, 200))))
            else:
                assert r.status < 0 and r.message


def test_chart_of_a_box_with_millions_of_branches_is_refused_quickly():
    """Found by the public-API fuzzer: Kc up to 3.5e16 with T down to 1e-300 puts ~1e7 Hopf
    branches on each T line; the chart grew its seed buffer eight-fold per attempt (minutes)."""
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match="narrow the x or y range"):
        codegen.hopf_curves("friction_lugre", {}, ("Kc", -0.96, 3.4658367394436864e16), ("T", 1e-300, 1.0),
                            maxpts=2000)
    assert time.perf_counter() - t0 < 30   # a bound, not a timing target: minutes before


def test_cli_interrupt_names_the_outputs_kept_and_numerical_errors_are_one_line(monkeypatch, capsys):
    """In process: a command interrupted after writing one output lists it; a RuntimeError
    escaping a command is one ``error:`` line with exit 1 (it was a traceback)."""
    import codegen.cli.simulate as sim
    from codegen.cli import main
    from codegen.cli.common import KEPT, kept

    def interrupted(argv):
        kept("traj.csv")
        raise KeyboardInterrupt

    def failing(argv):
        raise RuntimeError("Hopf curves in (Kc, T): no equilibrium at Kc = 2")

    monkeypatch.setattr(sim, "main", interrupted)
    assert main(["simulate"]) == 130
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("interrupted: simulate stopped by Ctrl-C")
    assert "kept 1 complete output(s): traj.csv" in err[0]
    monkeypatch.setattr(sim, "main", failing)
    assert main(["simulate"]) == 1
    assert capsys.readouterr().err == "error: simulate: Hopf curves in (Kc, T): no equilibrium at Kc = 2\n"
    monkeypatch.setattr(sim, "main", lambda argv: 0)
    assert main(["simulate"]) == 0
    assert KEPT == [] and capsys.readouterr().err == ""   # the previous run's record does not leak
