"""Benchmark of the compiled DDE integrators against JiTCDDE and SciPy.

The flagship model ``friction_lugre`` (a block on a moving belt with LuGre
friction and delayed normal-force feedback) is integrated over ``t in [0, 1000]``
from the constant history ``equilibrium + (1, 0, 0)`` in two cases:

* **A** -- ``Kc = 0, v_b = 0.76, T = 1`` (parameter set P0): a stick-slip limit
  cycle; without feedback the model is an ODE.
* **B** -- ``Kc = 0.5, v_b = 0.47, T = 1``: the controlled case, a genuine DDE.

each for ``sigma0 in {1e3, 1e4, 1e5}`` with ``sigma1 = sqrt(sigma0)`` (the
stiffness of the bristle dynamics grows with ``sigma0``).

Solvers: ``codegen.integrate`` with ``rodas4`` and ``dopri5``; JiTCDDE (the
model is built symbolically and compiled once per ``sigma0``, outside the
timings); SciPy ``solve_ivp`` with the Radau method (case A only, an ODE).

Accuracy is measured on the late limit cycle ``t in [900, 1000]`` sampled on
``np.linspace(900, 1000, 20001)``: the peak-to-peak amplitude of ``x``
(extrema refined by a parabola through the three samples around them) and the
period (mean spacing of the upward zero crossings of ``x - mean(x)``, located
by linear interpolation), both relative to a reference computed by ``rodas4``
at ``rtol=1e-10, atol=1e-12`` and cross-checked against ``dopri5`` at the same
tolerances for ``sigma0 = 1e3``.

Every solver runs over a ladder of relative tolerances, from loose to tight,
with the same scalar ``atol = rtol mu_s / sigma0`` (see :func:`atol_for`).  At
matched accuracy each solver is represented by its cheapest run whose amplitude
error is below a common threshold (``--threshold``, default ``1e-3``); a ladder
stops at the first run meeting the threshold once a run takes longer than
``--cheap`` seconds, so that expensive solvers are not run at needlessly tight
tolerances.

The share of our wall time spent in the generated kernels and in the dense LU
is estimated from the evaluation counts (``nfev``, ``njev``, ``nlu``) times the
per-call costs measured by a small C harness, compiled on the fly with ``gcc``
against ``csrc/`` and ``generated/friction_lugre/`` with the flags of the
extension build (timing the kernels through Python would measure the call
overhead instead).

Usage
-----
::

    python benchmarks/bench_integrate.py [--quick] [--repeats N]
        [--jitc-repeats N] [--threshold EPS] [--json PATH]

``--quick`` skips ``sigma0 >= 1e4`` for JiTCDDE and ``dopri5`` and runs every
configuration once (about half a minute).  The full run takes 15-20 minutes,
most of it in JiTCDDE and ``dopri5`` at ``sigma0 = 1e5``.

Notes
-----
Targets (reported as PASS/FAIL, not asserted): at matched accuracy ``rodas4``
is at least 3x faster than JiTCDDE at ``sigma0 = 1e3``, 100x at ``1e4`` and
1000x at ``1e5``, and its wall time grows by less than 2x from ``sigma0 = 1e3``
to ``1e5``.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
import warnings
from dataclasses import asdict, dataclass, field
from functools import partial
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
try:
    import codegen
except ImportError:
    sys.path.insert(0, str(ROOT))
    import codegen

MODEL = "friction_lugre"
BASE = dict(xi=0.05, N0=1.0, mu_s=0.4, mu_k=0.25, v_s=0.5, sigma2=0.0, T=1.0)
CASES = {
    "A": dict(Kc=0.0, v_b=0.76, label="Kc=0, v_b=0.76 (P0, stick-slip, ODE)"),
    "B": dict(Kc=0.5, v_b=0.47, label="Kc=0.5, v_b=0.47 (delayed feedback)"),
}
SIGMA0 = (1e3, 1e4, 1e5)
T_END = 1000.0
T_EVAL = np.linspace(900.0, T_END, 20001)
RTOL_LADDER = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8)
REF_TOL = dict(rtol=1e-10, atol=1e-12)
#: Work limit of our runs: dopri5 needs ~1e8 steps at sigma0 = 1e5 (the default is 1e7).
MAX_STEPS = 200_000_000
SOLVERS = ("rodas4", "dopri5", "jitcdde", "radau")
NAMES = {"rodas4": "ours rodas4", "dopri5": "ours dopri5", "jitcdde": "JiTCDDE",
         "radau": "SciPy Radau"}


# ------------------------------------------------------------------ problem


def stribeck(v: float, p: dict) -> float:
    """Stribeck curve ``g(v) = mu_k + (mu_s - mu_k) exp(-(v/v_s)^2)``."""
    return p["mu_k"] + (p["mu_s"] - p["mu_k"]) * math.exp(-(v / p["v_s"]) ** 2)


def parameters(case: str, sigma0: float) -> dict:
    """Model parameters of a case (without the ``label``)."""
    c = {k: v for k, v in CASES[case].items() if k != "label"}
    return dict(BASE, **c, sigma0=sigma0, sigma1=math.sqrt(sigma0))


def atol_for(rtol: float, p: dict) -> float:
    """Scalar ``atol = rtol * mu_s / sigma0``: ``rtol`` relative to the scale of ``z``.

    One scalar for every solver (JiTCDDE takes no per-component ``atol``); it
    must resolve the bristle deflection ``z ~ g / sigma0``, else the error
    control ignores ``z`` and the friction force is wrong.
    """
    return rtol * p["mu_s"] / p["sigma0"]


def history(p: dict) -> np.ndarray:
    """Constant history: the equilibrium shifted by ``(1, 0, 0)``."""
    g = stribeck(p["v_b"], p)
    eq = np.array([p["N0"] * (g + p["sigma2"] * p["v_b"]), 0.0, g / p["sigma0"]])
    return eq + np.array([1.0, 0.0, 0.0])


# ----------------------------------------------------------------- measures


def _extremum(x: np.ndarray, i: int) -> float:
    """Value at the vertex of the parabola through ``x[i-1:i+2]`` (or ``x[i]``)."""
    if i <= 0 or i >= len(x) - 1:
        return float(x[i])
    a, b, c = x[i - 1], x[i], x[i + 1]
    den = a - 2.0 * b + c
    return float(b) if den == 0.0 else float(b - (c - a) ** 2 / (8.0 * den))


def amplitude(x: np.ndarray) -> float:
    """Peak-to-peak amplitude of uniformly sampled ``x``."""
    return _extremum(x, int(np.argmax(x))) - _extremum(x, int(np.argmin(x)))


def period(t: np.ndarray, x: np.ndarray) -> tuple[float, float, int]:
    """Period from upward zero crossings of ``x - mean(x)``.

    Returns
    -------
    period : float
        Mean spacing of the crossings (NaN with fewer than two).
    scatter : float
        Relative spread (max - min) / mean of the individual periods.
    n : int
        Number of crossings.
    """
    d = x - x.mean()
    i = np.nonzero((d[:-1] < 0.0) & (d[1:] >= 0.0))[0]
    tc = t[i] - d[i] * (t[i + 1] - t[i]) / (d[i + 1] - d[i])
    if len(tc) < 2:
        return math.nan, math.nan, len(tc)
    dt = np.diff(tc)
    return float((tc[-1] - tc[0]) / (len(tc) - 1)), float(np.ptp(dt) / dt.mean()), len(tc)


def rel_err(value: float, ref: float) -> float:
    """``|value - ref| / |ref|`` (infinite when ``value`` is not finite)."""
    return abs(value - ref) / abs(ref) if math.isfinite(value) else math.inf


# ------------------------------------------------------------------ solvers


@dataclass
class Run:
    """One solver run (the timing is the median over the repeats)."""

    case: str
    sigma0: float
    solver: str
    rtol: float
    atol: float
    ok: bool
    message: str = ""
    crashed: bool = False
    times: list = field(default_factory=list)
    wall: float = math.nan
    steps: int = 0
    rejects: int | None = None
    nfev: int = 0
    njev: int = 0
    nlu: int = 0
    amp: float = math.nan
    per: float = math.nan
    amp_err: float = math.inf
    per_err: float = math.inf
    selected: bool = False

    @property
    def us_per_step(self) -> float:
        return 1e6 * self.wall / self.steps if self.steps else math.nan


def run_ours(method: str, p: dict, rtol: float, atol: float, shortcuts: bool = True) -> dict:
    """``codegen.integrate``; the timing covers the whole call."""
    t0 = time.perf_counter()
    r = codegen.integrate(MODEL, p, (0.0, T_END), history(p), method=method, rtol=rtol,
                          atol=atol, t_eval=T_EVAL, max_steps=MAX_STEPS, shortcuts=shortcuts)
    wall = time.perf_counter() - t0
    ok = r.success and r.y.shape[1] == len(T_EVAL)
    return dict(wall=wall, ok=ok, message=r.message, x=r.y[0] if ok else None,
                steps=r.nsteps, rejects=r.nreject, nfev=r.nfev, njev=r.njev, nlu=r.nlu)


class JitcddePeer:
    """The model in JiTCDDE, compiled once per ``sigma0``.

    ``Kc`` and ``v_b`` are control parameters, so one compiled module serves
    both cases.  Steps are counted by wrapping ``try_single_step`` (one Python
    call per attempted step, negligible next to JiTCDDE's own Python step loop).
    """

    def __init__(self, sigma0: float):
        from jitcdde import jitcdde
        from peers import jitcdde_friction_rhs

        class Counting(jitcdde):
            attempts = 0
            accepted = 0

            def try_single_step(self, length):
                Counting.attempts += 1
                ok = super().try_single_step(length)
                Counting.accepted += bool(ok)
                return ok

        self._cls = Counting
        p = parameters("A", sigma0)
        rhs, control = jitcdde_friction_rhs(p, control=("Kc", "v_b"))
        t0 = time.perf_counter()
        self.dde = Counting(rhs, control_pars=control, max_delay=p["T"], verbose=False)
        # setuptools must not see this project's pyproject.toml in the cwd
        with tempfile.TemporaryDirectory() as tmp, _chdir(tmp), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            self.dde.compile_C()
        self.compile_time = time.perf_counter() - t0

    def run(self, p: dict, rtol: float, atol: float) -> dict:
        from jitcdde import UnsuccessfulIntegration

        dde, cls = self.dde, self._cls
        cls.attempts = cls.accepted = 0
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                t0 = time.perf_counter()
                dde.constant_past(history(p), time=0.0)
                dde.set_parameters(p["Kc"], p["v_b"])
                dde.set_integration_parameters(rtol=rtol, atol=atol)
                if p["Kc"] == 0.0:
                    dde.adjust_diff()    # no delayed coupling: an ODE
                else:
                    dde.step_on_discontinuities()
                x = np.array([dde.integrate(ti)[0] for ti in T_EVAL])
                wall = time.perf_counter() - t0
        except UnsuccessfulIntegration as e:
            return dict(wall=math.nan, ok=False, message=str(e).strip().splitlines()[0],
                        x=None, steps=cls.accepted, rejects=cls.attempts - cls.accepted)
        ok = bool(np.all(np.isfinite(x)))
        return dict(wall=wall, ok=ok, message="" if ok else "non-finite", x=x,
                    steps=cls.accepted, rejects=cls.attempts - cls.accepted)


def _radau_class():
    from scipy.integrate import Radau

    class CountingRadau(Radau):
        """SciPy's Radau, counting accepted steps (one per ``_step_impl``)."""

        accepted = 0

        def _step_impl(self):
            ok, msg = super()._step_impl()
            CountingRadau.accepted += bool(ok)
            return ok, msg

    return CountingRadau


def run_radau(p: dict, rtol: float, atol: float) -> dict:
    """``solve_ivp(method=Radau)`` on the ODE of case A, analytic Jacobian."""
    from scipy.integrate import solve_ivp

    assert p["Kc"] == 0.0
    xi, n0, mus, muk, vs = p["xi"], p["N0"], p["mu_s"], p["mu_k"], p["v_s"]
    s0, s1, s2, vb = p["sigma0"], p["sigma1"], p["sigma2"], p["v_b"]
    exp, fabs = math.exp, abs

    def rhs(t, u):
        x, v, z = u
        vr = vb - v
        g = muk + (mus - muk) * exp(-(vr / vs) ** 2)
        dz = vr - s0 * fabs(vr) * z / g
        return [v, -2.0 * xi * v - x + n0 * (s0 * z + s1 * dz + s2 * vr), dz]

    def jac(t, u):
        x, v, z = u
        vr = vb - v
        e = exp(-(vr / vs) ** 2)
        g = muk + (mus - muk) * e
        dg = -2.0 * vr / vs ** 2 * (mus - muk) * e
        sgn = 1.0 if vr > 0 else (-1.0 if vr < 0 else 0.0)
        dz_dvr = 1.0 - s0 * z * (sgn * g - fabs(vr) * dg) / g ** 2
        dz_dz = -s0 * fabs(vr) / g
        return [[0.0, 1.0, 0.0],
                [-1.0, -2.0 * xi + n0 * (-s1 * dz_dvr - s2), n0 * (s0 + s1 * dz_dz)],
                [0.0, -dz_dvr, dz_dz]]

    cls = _radau_class()
    cls.accepted = 0
    t0 = time.perf_counter()
    r = solve_ivp(rhs, (0.0, T_END), history(p), method=cls, t_eval=T_EVAL, rtol=rtol,
                  atol=atol, jac=jac)
    wall = time.perf_counter() - t0
    ok = r.status == 0 and r.y.shape[1] == len(T_EVAL)
    return dict(wall=wall, ok=ok, message=r.message, x=r.y[0] if ok else None,
                steps=cls.accepted, nfev=r.nfev, njev=r.njev, nlu=r.nlu)


@contextlib.contextmanager
def _chdir(path):
    old = os.getcwd()
    os.chdir(path)
    try:
        yield
    finally:
        os.chdir(old)


# --------------------------------------------------------- kernel harness

HARNESS_C = r"""
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "dde_kernel.h"
#include "dde_linalg.h"
#include "dde_solver.h"

extern const dde_model dde_model_friction_lugre;
static const dde_model *md = &dde_model_friction_lugre;

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* kernels CALLS ROUNDS < np params, m, fac = 1/(h gamma), m rows u[n] ud[n]
 * -> ns per call of rhs jac_u jac_ud lu_factor lu_solve (best round, loop
 *    overhead subtracted) and a checksum */
static int kernels(long calls, int rounds)
{
    const int n = md->n, nn = n * n;
    long c;
    int m, i, j, k, r, piv[16];
    double p[64], fac, *u, *ud, *J, *W, out[64], a[256], b[16], sum = 0.0, t0;
    double ns[6], best[6];
    for (i = 0; i < md->np; ++i)
        if (scanf("%lf", &p[i]) != 1) return 2;
    if (scanf("%d %lf", &m, &fac) != 2 || m < 1 || n > 16) return 2;
    u = malloc(sizeof(double) * m * n);
    ud = malloc(sizeof(double) * m * n);
    J = malloc(sizeof(double) * m * nn);
    W = malloc(sizeof(double) * m * nn);
    for (i = 0; i < m; ++i) {
        for (j = 0; j < n; ++j) if (scanf("%lf", &u[i * n + j]) != 1) return 2;
        for (j = 0; j < n; ++j) if (scanf("%lf", &ud[i * n + j]) != 1) return 2;
        md->jac_u(0.0, u + i * n, ud + i * n, p, J + i * nn);
        for (j = 0; j < nn; ++j) W[i * nn + j] = -J[i * nn + j];
        for (j = 0; j < n; ++j) W[i * nn + j * n + j] += fac;
    }
#define LOOP(k, body) \
    t0 = now(); \
    for (c = 0; c < calls; ++c) { i = (int)(c % m); body; sum += out[0]; } \
    ns[k] = 1e9 * (now() - t0) / calls;
    for (r = 0; r < rounds; ++r) {
        LOOP(0, md->rhs(0.0, u + i * n, ud + i * n, p, out))
        LOOP(1, md->jac_u(0.0, u + i * n, ud + i * n, p, out))
        LOOP(2, md->jac_ud(0.0, u + i * n, ud + i * n, p, out))
        LOOP(3, memcpy(a, W + i * nn, sizeof(double) * nn);
                dde_lu_factor(n, a, piv); out[0] = a[nn - 1])
        LOOP(5, memcpy(a, W + i * nn, sizeof(double) * nn); out[0] = a[nn - 1])
        ns[3] -= ns[5];                               /* copy of W */
        memcpy(a, W, sizeof(double) * nn);
        dde_lu_factor(n, a, piv);
        LOOP(4, memcpy(b, u + i * n, sizeof(double) * n);
                dde_lu_solve(n, a, piv, b); out[0] = b[0])
        LOOP(5, memcpy(b, u + i * n, sizeof(double) * n); out[0] = b[0])
        ns[4] -= ns[5];                               /* copy of b */
        LOOP(5, out[0] = u[i * n])
        for (k = 0; k < 5; ++k) {
            double v = k < 3 ? ns[k] - ns[5] : ns[k];
            best[k] = (r == 0 || v < best[k]) ? v : best[k];
        }
    }
    for (k = 0; k < 5; ++k)
        printf("%.3f ", best[k] > 0.0 ? best[k] : 0.0);
    printf("%.17g\n", sum);
    free(u); free(ud); free(J); free(W);
    return 0;
}

/* solve REPS < np params, n u0, rtol, n atol, method, t1, n_eval, te0, te1
 * -> median seconds of dde_solve and nfev njev nlu nsteps nreject status */
static int solve(int reps)
{
    const int n = md->n;
    double p[64], u0[16], atol[16], rtol, t1, te0, te1, *te, *times;
    long ne, k;
    int i, r;
    char name[32];
    dde_history_spec hs;
    dde_options o;
    dde_result res;
    for (i = 0; i < md->np; ++i)
        if (scanf("%lf", &p[i]) != 1) return 2;
    for (i = 0; i < n; ++i)
        if (scanf("%lf", &u0[i]) != 1) return 2;
    if (scanf("%lf", &rtol) != 1) return 2;
    for (i = 0; i < n; ++i)
        if (scanf("%lf", &atol[i]) != 1) return 2;
    if (scanf("%31s %lf %ld %lf %lf", name, &t1, &ne, &te0, &te1) != 5 || ne < 2)
        return 2;
    te = malloc(sizeof(double) * ne);
    times = malloc(sizeof(double) * reps);
    for (k = 0; k < ne; ++k)
        te[k] = te0 + (te1 - te0) * (double)k / (double)(ne - 1);
    te[ne - 1] = te1;
    memset(&hs, 0, sizeof hs);
    hs.kind = DDE_HIST_CONSTANT;
    hs.u0 = u0;
    memset(&o, 0, sizeof o);
    o.rtol = rtol;
    o.atol = atol;
    o.first_step = 0.0;
    o.max_step = INFINITY;
    o.max_steps = MAX_STEPS;
    o.method = dde_method_lookup(name);
    o.disc_order = -1;
    o.n_eval = ne;
    o.t_eval = te;
    for (r = 0; r < reps; ++r) {
        double t0 = now();
        memset(&res, 0, sizeof res);
        dde_solve(md, p, 0.0, t1, &hs, &o, &res);
        times[r] = now() - t0;
        if (r < reps - 1)
            dde_result_free(&res);
    }
    qsort(times, reps, sizeof(double), cmp);
    printf("%.9g %ld %ld %ld %ld %ld %d\n", times[reps / 2], res.nfev, res.njev, res.nlu,
           res.nsteps, res.nreject, res.status);
    dde_result_free(&res);
    free(te); free(times);
    return 0;
}

int main(int argc, char **argv)
{
    if (argc >= 4 && strcmp(argv[1], "kernels") == 0)
        return kernels(atol(argv[2]), atoi(argv[3]));
    if (argc >= 3 && strcmp(argv[1], "solve") == 0)
        return solve(atoi(argv[2]) > 0 ? atoi(argv[2]) : 1);
    fprintf(stderr, "usage: harness kernels CALLS ROUNDS | solve REPS\n");
    return 1;
}
"""

#: Functions whose inclusive instruction counts callgrind reports.
CALLGRIND_FUNCS = dict(
    kernels=("friction_lugre_rhs", "friction_lugre_jac_u", "friction_lugre_jac_ud"),
    linalg=("dde_lu_factor", "dde_lu_solve"),
    history=("dde_history_eval",),
    total=("dde_solve",))


class CHarness:
    """The kernels, the LU and ``dde_solve`` driven from C (no Python).

    Compiled on the fly with the flags of the extension build (``-O3
    -DNDEBUG``, plus ``-g`` for symbol names) from ``csrc/`` and the emitted
    ``generated/friction_lugre/*.c``.
    """

    FIELDS = ("rhs", "jac_u", "jac_ud", "lu_factor", "lu_solve")

    def __init__(self, workdir: Path):
        self.workdir = workdir
        self.exe = None
        self.error = ""
        self.valgrind = shutil.which("valgrind")
        self.annotate = shutil.which("callgrind_annotate")
        gcc = shutil.which("gcc") or shutil.which("cc")
        if gcc is None:
            self.error = "no C compiler found"
            return
        src = workdir / "harness.c"
        src.write_text(HARNESS_C)
        exe = workdir / "harness"
        core = [ROOT / "csrc" / f for f in ("dde_solver.c", "dde_history.c", "dde_linalg.c",
                                            "dde_dopri5.c", "dde_rodas.c")]
        gen = sorted((ROOT / "generated" / MODEL).glob("*.c"))
        cmd = [gcc, "-O3", "-DNDEBUG", "-g", "-std=gnu99", f"-DMAX_STEPS={MAX_STEPS}L",
               f"-I{ROOT / 'csrc'}", str(src),
               *map(str, core + gen), "-o", str(exe), "-lm"]
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            self.error = "gcc failed: " + r.stderr.strip()[:300]
            return
        self.exe = exe

    @staticmethod
    def _pvec(p: dict) -> list[float]:
        m = codegen.models.friction_oscillator("lugre")
        return m.param_vector(m.resolve(p))

    def kernels(self, p: dict, y: np.ndarray, fac: float, calls: int = 200_000,
                rounds: int = 5) -> dict | None:
        """ns per call at the states ``y`` (3 x m, on ``T_EVAL``) of a trajectory."""
        lag = int(round(p["T"] / (T_EVAL[1] - T_EVAL[0])))
        idx = np.arange(lag, y.shape[1], 7)
        rows = np.hstack([y[:, idx].T, y[:, idx - lag].T])
        text = (" ".join(map(repr, self._pvec(p))) + f"\n{len(idx)} {fac!r}\n"
                + "\n".join(" ".join(repr(float(v)) for v in row) for row in rows))
        r = subprocess.run([str(self.exe), "kernels", str(calls), str(rounds)], input=text,
                           capture_output=True, text=True)
        if r.returncode != 0:
            self.error = f"harness exited with {r.returncode}"
            return None
        return dict(zip(self.FIELDS, map(float, r.stdout.split()[:5])))

    def _solve_input(self, p: dict, method: str, rtol: float, atol: float) -> str:
        return (" ".join(map(repr, self._pvec(p))) + "\n"
                + " ".join(map(repr, history(p).tolist())) + f"\n{rtol!r}\n"
                + " ".join([repr(atol)] * 3)
                + f"\n{method} {T_END!r} {len(T_EVAL)} {float(T_EVAL[0])!r} {float(T_EVAL[-1])!r}\n")

    def solve(self, p: dict, method: str, rtol: float, atol: float, reps: int) -> dict | None:
        """Median wall time of ``dde_solve`` called from C, and its counters."""
        r = subprocess.run([str(self.exe), "solve", str(reps)],
                           input=self._solve_input(p, method, rtol, atol),
                           capture_output=True, text=True)
        if r.returncode != 0:
            self.error = f"harness exited with {r.returncode}"
            return None
        v = r.stdout.split()
        return dict(wall=float(v[0]), nfev=int(v[1]), njev=int(v[2]), nlu=int(v[3]),
                    nsteps=int(v[4]), nreject=int(v[5]), status=int(v[6]))

    def callgrind(self, p: dict, method: str, rtol: float, atol: float) -> dict | None:
        """Shares of the instructions of ``dde_solve`` (inclusive counts)."""
        if not (self.valgrind and self.annotate):
            return None
        out = self.workdir / "callgrind.out"
        r = subprocess.run([self.valgrind, "--tool=callgrind", f"--callgrind-out-file={out}",
                            str(self.exe), "solve", "1"],
                           input=self._solve_input(p, method, rtol, atol),
                           capture_output=True, text=True)
        if r.returncode != 0:
            return None
        a = subprocess.run([self.annotate, "--inclusive=yes", "--threshold=100", "--auto=no",
                            "--show-percs=no", str(out)], capture_output=True, text=True).stdout
        ir = {}
        for line in a.splitlines():
            # "53,891,485  /path/dde_solver.c:dde_solve [/path/harness]"
            parts = line.split()
            if len(parts) < 2 or not parts[0].replace(",", "").isdigit() or ":" not in parts[1]:
                continue
            name = parts[1].rsplit(":", 1)[-1]
            ir[name] = max(ir.get(name, 0), int(parts[0].replace(",", "")))
        total = ir.get("dde_solve")
        if not total:
            return None
        return {k: sum(ir.get(f, 0) for f in fs) / total for k, fs in CALLGRIND_FUNCS.items()}


def kernel_share(run: Run, ns: dict) -> dict:
    """Estimated seconds and shares of a run in kernels and LU (rodas4: 6 solves per LU)."""
    solves = 6 if run.solver == "rodas4" else 0
    kern = 1e-9 * (run.nfev * ns["rhs"] + run.njev * (ns["jac_u"] + ns["jac_ud"]))
    lin = 1e-9 * run.nlu * (ns["lu_factor"] + solves * ns["lu_solve"])
    return dict(kernel_s=kern, linalg_s=lin, kernel_share=kern / run.wall,
                linalg_share=lin / run.wall)


# ---------------------------------------------------------------- driver


def report_kernel_share(runs: list[Run], refs: dict) -> list[dict]:
    """Print where our selected runs spend their time; returns the rows."""
    print("\nWhere our time goes (selected runs of ours)")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        h = CHarness(Path(tmp))
        if h.exe is None:
            print(f"  skipped: {h.error}")
            return rows
        sel = [r for r in runs if r.selected and r.solver in ("rodas4", "dopri5")]
        print("  per-call cost [ns], hot loop over late-window states, best of 5 rounds:")
        print(f"  {'case':<4} {'sigma0':<7} {'solver':<12} {'rtol':<7} "
              + "".join(f"{f:>10}" for f in CHarness.FIELDS))
        for r in sel:
            fac = 1.0 / (0.25 * T_END / max(r.steps, 1))   # 1/(h gamma) at the mean step
            ns = h.kernels(parameters(r.case, r.sigma0), refs[r.case, r.sigma0]["y"], fac)
            if ns is None:
                print(f"  harness failed: {h.error}")
                return rows
            rows.append(dict(case=r.case, sigma0=r.sigma0, solver=r.solver, rtol=r.rtol,
                             ns_per_call=ns, **kernel_share(r, ns)))
            print(f"  {r.case:<4} {r.sigma0:<7.0e} {NAMES[r.solver]:<12} {r.rtol:<7.0e} "
                  + "".join(f"{ns[f]:>10.1f}" for f in CHarness.FIELDS))
        print("\n  shares of the Python-level wall time (est. = counts x per-call cost) and "
              "callgrind instruction shares of dde_solve:")
        print(f"  {'case':<4} {'sigma0':<7} {'solver':<12} {'rtol':<7} {'steps':>8} "
              f"{'us/step':>8} {'C us/st':>8} {'wrapper':>8} {'kern est':>9} {'LU est':>7} "
              f"{'kern Ir':>8} {'LU Ir':>6} {'hist Ir':>8}")
        for r, row in zip(sel, rows):
            p = parameters(r.case, r.sigma0)
            reps = 5 if r.wall < 0.5 else (1 if r.wall < 5.0 else 0)
            c = h.solve(p, r.solver, r.rtol, r.atol, reps) if reps else None
            if c is not None and c["nsteps"] != r.steps:
                print(f"  warning: C driver took {c['nsteps']} steps, Python {r.steps}")
            cg = h.callgrind(p, r.solver, r.rtol, r.atol) if r.wall < 0.1 else None
            row["c_wall"] = c["wall"] if c else None
            row["callgrind"] = cg
            c_us = 1e6 * c["wall"] / r.steps if c else math.nan
            wrap = 1.0 - c["wall"] / r.wall if c else math.nan
            lu = row["linalg_share"] if r.solver == "rodas4" else math.nan
            cgv = cg or {}
            print(f"  {r.case:<4} {r.sigma0:<7.0e} {NAMES[r.solver]:<12} {r.rtol:<7.0e} "
                  f"{r.steps:>8} {r.us_per_step:>8.2f} {fmt(c_us, '.2f'):>8} {pct(wrap):>8} "
                  f"{pct(row['kernel_share']):>9} {pct(lu):>7} "
                  f"{pct(cgv.get('kernels')):>8} {pct(cgv.get('linalg')):>6} "
                  f"{pct(cgv.get('history')):>8}")
    print("  us/step: Python wall / accepted steps; C us/st: dde_solve called from C "
          "(median of 5);")
    print("  wrapper: share of the Python wall outside dde_solve (argument checks, "
          "conversions, timing noise);")
    print("  kern est = (nfev*rhs + njev*(jac_u + jac_ud)) / wall, LU est = nlu*(factor + "
          "6 solves) / wall (rodas4);")
    print("  Ir: inclusive instruction counts under callgrind (kernels, LU, history "
          "lookups) / dde_solve.")
    print("  The hot-loop per-call costs omit cache and branch-prediction effects of the "
          "real step loop.")
    return rows




def measure_run(fn, case, sigma0, solver, rtol, atol, repeats, ref) -> Run:
    """Time ``fn(rtol, atol)`` ``repeats`` times and measure the last run's accuracy."""
    run = Run(case, sigma0, solver, rtol, atol, ok=False)
    for _ in range(repeats):
        try:
            out = fn(rtol, atol)
        except Exception as e:  # a peer's failure is a result, not a crash
            run.message = f"{type(e).__name__}: {e}".splitlines()[0][:120]
            run.crashed = True
            break
        run.ok, run.message = out["ok"], out.get("message", "")
        run.times.append(out["wall"])
        for k in ("steps", "nfev", "njev", "nlu"):
            setattr(run, k, int(out.get(k, 0)))
        run.rejects = out.get("rejects")
        if not run.ok:
            break
        x = out["x"]
    if run.ok:
        run.wall = float(np.median(run.times))
        run.amp = amplitude(x)
        run.per = period(T_EVAL, x)[0]
        run.amp_err = rel_err(run.amp, ref["amp"])
        run.per_err = rel_err(run.per, ref["per"])
    return run


def ladder(fn, case, sigma0, solver, repeats, ref, args, log) -> list[Run]:
    """Runs over :data:`RTOL_LADDER`; marks the cheapest one below the threshold."""
    runs = []
    for rtol in RTOL_LADDER:
        r = measure_run(fn, case, sigma0, solver, rtol, atol_for(rtol, parameters(case, sigma0)),
                         repeats, ref)
        runs.append(r)
        log(r)
        if r.crashed or (r.ok and r.amp_err < args.threshold and r.wall > args.cheap):
            break
    good = [r for r in runs if r.ok and r.amp_err < args.threshold]
    if good:
        min(good, key=lambda r: r.wall).selected = True
    return runs


def reference(case: str, sigma0: float) -> dict:
    """Tight-tolerance ``rodas4`` run: amplitude, period and the late-window states."""
    p = parameters(case, sigma0)
    t0 = time.perf_counter()
    r = codegen.integrate(MODEL, p, (0.0, T_END), history(p), method="rodas4",
                          t_eval=T_EVAL, **REF_TOL)
    wall = time.perf_counter() - t0
    if not r.success:
        raise RuntimeError(f"reference failed for case {case}, sigma0={sigma0:g}: {r.message}")
    per, scatter, ncross = period(T_EVAL, r.y[0])
    return dict(case=case, sigma0=sigma0, amp=amplitude(r.y[0]), per=per, scatter=scatter,
                ncross=ncross, steps=r.nsteps, wall=wall, y=r.y)


def cross_check(case: str, ref: dict) -> dict:
    """``dopri5`` at the reference tolerances, compared with the reference."""
    p = parameters(case, ref["sigma0"])
    r = codegen.integrate(MODEL, p, (0.0, T_END), history(p), method="dopri5",
                          t_eval=T_EVAL, **REF_TOL)
    if not r.success:
        return dict(case=case, sigma0=ref["sigma0"], ok=False, message=r.message)
    amp, per = amplitude(r.y[0]), period(T_EVAL, r.y[0])[0]
    return dict(case=case, sigma0=ref["sigma0"], ok=True, steps=r.nsteps,
                amp_diff=rel_err(amp, ref["amp"]), per_diff=rel_err(per, ref["per"]),
                state_diff=float(np.max(np.abs(r.y[0] - ref["y"][0]))))


def fmt(v: float, spec: str = ".2e") -> str:
    """``format(v, spec)``, or ``-`` for a missing or non-finite value."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return format(v, spec)


def pct(v: float | None) -> str:
    """``v`` as a percentage, or ``-``."""
    return "-" if v is None or not math.isfinite(v) else f"{100 * v:.1f}%"


def print_run(r: Run) -> None:
    """One line of the runs table."""
    status = "ok" if r.ok else "FAIL"
    us = fmt(r.us_per_step, ".2f") if r.solver in ("rodas4", "dopri5") else "-"
    print(f"  {r.case:<4} {r.sigma0:<7.0e} {NAMES[r.solver]:<12} {r.rtol:<7.0e} {status:<5} "
          f"{fmt(r.amp_err):>9} {fmt(r.per_err):>9} {fmt(r.wall, '.4f'):>10} "
          f"{r.steps:>9} {'-' if r.rejects is None else r.rejects:>8} {us:>8}  {len(r.times)}"
          + (f"  {r.message}" if not r.ok and r.message else ""), flush=True)


def report_reuse(refs: dict, repeats: int, threshold: float) -> list[dict]:
    """Before/after of the Jacobian reuse and the skipped delayed lookups, in the same run.

    ``before`` is ``integrate(..., shortcuts=False)`` (a Jacobian and LU per
    attempt, every delayed lookup), ``after`` the default.  Both must give
    identical states; at matched accuracy (the cheapest rtol of the ladder with
    amplitude error below ``threshold``, the same for both since the results
    are identical) it prints the Jacobian evaluations, wall times and the
    estimated share of time in kernels + LU (per-call costs from the C harness).
    """
    print("\nJacobian reuse across rejected attempts, delayed lookups skipped when df/dud = 0 (rodas4)")
    print(f"  {'case':<4} {'sigma0':<7} {'rtol':<7} {'same':>5} {'steps':>7} {'rej':>6} {'njev before':>12} "
          f"{'njev after':>11} {'ratio':>6} {'wall before':>12} {'wall after':>11} {'k+LU before':>12} "
          f"{'k+LU after':>11}")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        harness = CHarness(Path(tmp))
        for case in CASES:
            for s0 in SIGMA0:
                p, ref = parameters(case, s0), refs[case, s0]
                for rtol in RTOL_LADDER:
                    atol = atol_for(rtol, p)
                    runs, xs = {}, {}
                    for label, sc in (("before", False), ("after", True)):
                        def fn(rt, at, _sc=sc, _p=p, _xs=xs):
                            out = run_ours("rodas4", _p, rt, at, shortcuts=_sc)
                            _xs[_sc] = out["x"]
                            return out
                        runs[label] = measure_run(fn, case, s0, "rodas4", rtol, atol, repeats, ref)
                    b, a = runs["before"], runs["after"]
                    if not (a.ok and b.ok) or a.amp_err >= threshold:
                        continue
                    same = bool(np.array_equal(xs[False], xs[True]))
                    share = {}
                    if harness.exe is not None:
                        fac = 1.0 / (0.25 * T_END / max(a.steps, 1))
                        ns = harness.kernels(p, ref["y"], fac)
                        if ns is not None:
                            for label, r in runs.items():
                                k = kernel_share(r, ns)
                                share[label] = k["kernel_share"] + k["linalg_share"]
                    row = dict(case=case, sigma0=s0, rtol=rtol, same=same, steps=a.steps, rejects=a.rejects,
                               njev_before=b.njev, njev_after=a.njev, ratio=b.njev / max(a.njev, 1),
                               wall_before=b.wall, wall_after=a.wall,
                               share_before=share.get("before", math.nan),
                               share_after=share.get("after", math.nan))
                    rows.append(row)
                    print(f"  {case:<4} {s0:<7.0e} {rtol:<7.0e} {str(same):>5} {a.steps:>7} {a.rejects:>6} "
                          f"{b.njev:>12} {a.njev:>11} {row['ratio']:>6.2f} {b.wall:>12.4f} {a.wall:>11.4f} "
                          f"{pct(row['share_before']):>12} {pct(row['share_after']):>11}", flush=True)
                    break   # the matched-accuracy run only
    print("  (k+LU: estimated share of the wall time in the generated kernels and the LU,"
          " counts x per-call cost)")
    return rows


def main(argv=None) -> int:
    """Run the benchmark and print the tables; targets are reported, not asserted."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true",
                    help="skip sigma0 >= 1e4 for JiTCDDE and dopri5; 1 repeat")
    ap.add_argument("--repeats", type=int, default=None,
                    help="timed runs per configuration (default 3, 1 with --quick)")
    ap.add_argument("--jitc-repeats", type=int, default=1,
                    help="timed JiTCDDE runs for sigma0 >= 1e4 (default 1)")
    ap.add_argument("--threshold", type=float, default=1e-3,
                    help="relative amplitude error for matched accuracy (default 1e-3)")
    ap.add_argument("--cheap", type=float, default=1.0,
                    help="a ladder goes on past the threshold only while runs take "
                         "less than this many seconds (default 1)")
    ap.add_argument("--json", metavar="PATH", help="also write the results as JSON")
    ap.add_argument("--reuse-only", action="store_true",
                    help="only the before/after table of the Jacobian reuse (and its target)")
    args = ap.parse_args(argv)
    repeats = args.repeats or (1 if args.quick else 3)
    if repeats < 1 or args.jitc_repeats < 1:
        ap.error("repeats must be >= 1")
    jitc_repeats_hi = 1 if args.quick else args.jitc_repeats

    try:
        import jitcdde  # noqa: F401
        have_jitc = True
    except ImportError:
        have_jitc = False

    print("bench_integrate: model friction_lugre, t in [0, 1000], history = equilibrium "
          "+ (1, 0, 0)")
    print(f"  python {platform.python_version()}, numpy {np.__version__}, "
          f"{platform.machine()}, {os.cpu_count()} CPUs")
    print(f"  late window t in [900, 1000], {len(T_EVAL)} samples; reference: rodas4 "
          f"rtol={REF_TOL['rtol']:g}, atol={REF_TOL['atol']:g}")
    print(f"  rtol ladder {', '.join(f'{r:g}' for r in RTOL_LADDER)}; atol = "
          "rtol * mu_s / sigma0 (rtol on the scale of z)")
    print(f"  matched accuracy: relative amplitude error < {args.threshold:g}; the cheapest "
          f"such run of each solver")
    print(f"  repeats: {repeats} (median wall time); JiTCDDE at sigma0 >= 1e4: "
          f"{jitc_repeats_hi}" + ("  [--quick: JiTCDDE and dopri5 only at sigma0 = 1e3]"
                                  if args.quick else ""))
    if not have_jitc:
        print("  JiTCDDE not importable: skipped")

    # references
    print("\nReference (rodas4, tight tolerance)")
    print(f"  {'case':<4} {'sigma0':<7} {'amplitude':>12} {'period':>12} {'scatter':>9} "
          f"{'cross':>5} {'steps':>8} {'wall[s]':>8}")
    refs = {}
    for case in CASES:
        for s0 in SIGMA0:
            ref = reference(case, s0)
            refs[case, s0] = ref
            print(f"  {case:<4} {s0:<7.0e} {ref['amp']:>12.8f} {ref['per']:>12.8f} "
                  f"{fmt(ref['scatter']):>9} {ref['ncross']:>5} {ref['steps']:>8} "
                  f"{ref['wall']:>8.3f}", flush=True)
    print("  (scatter: relative spread of the individual periods in the window)")

    reuse = report_reuse(refs, repeats, args.threshold)
    stick = [r for r in reuse if r["case"] == "A"]
    worst = min((r["ratio"] for r in stick), default=math.nan)
    ok = bool(stick) and all(r["same"] for r in reuse) and worst >= 1.3
    print(f"  {'PASS' if ok else 'FAIL'}  stick-slip (case A): Jacobian evaluations before / after at "
          f"matched accuracy >= 1.3x at every sigma0, identical results: worst {worst:.2f}x")
    if args.reuse_only:
        return 0

    print("\nCross-check: dopri5 at the reference tolerances, sigma0 = 1e3")
    checks = []
    for case in CASES:
        cc = cross_check(case, refs[case, 1e3])
        checks.append(cc)
        if cc["ok"]:
            print(f"  {case}: amplitude diff {cc['amp_diff']:.2e}, period diff "
                  f"{cc['per_diff']:.2e} (relative), max |x - x_ref| on the window "
                  f"{cc['state_diff']:.2e}, {cc['steps']} steps")
        else:
            print(f"  {case}: dopri5 FAILED: {cc['message']}")

    # peers
    jitc = {}
    if have_jitc:
        print("\nJiTCDDE compile (once per sigma0, not in the timings)")
        for s0 in SIGMA0:
            if args.quick and s0 >= 1e4:
                continue
            try:
                jitc[s0] = JitcddePeer(s0)
                print(f"  sigma0 {s0:<7.0e} {jitc[s0].compile_time:.2f} s", flush=True)
            except Exception as e:
                print(f"  sigma0 {s0:<7.0e} FAILED: {type(e).__name__}: {e}")

    print("\nRuns (errors relative to the reference; us/step per accepted step)")
    print(f"  {'case':<4} {'sigma0':<7} {'solver':<12} {'rtol':<7} {'stat':<5} "
          f"{'amp err':>9} {'per err':>9} {'wall[s]':>10} {'steps':>9} {'rejects':>8} "
          f"{'us/step':>8}  n")
    runs: list[Run] = []
    for case in CASES:
        for s0 in SIGMA0:
            ref, p = refs[case, s0], parameters(case, s0)
            todo = [("rodas4", partial(run_ours, "rodas4", p), repeats)]
            if not (args.quick and s0 >= 1e4):
                todo.append(("dopri5", partial(run_ours, "dopri5", p), repeats))
            if s0 in jitc:
                todo.append(("jitcdde", partial(jitc[s0].run, p),
                             repeats if s0 < 1e4 else jitc_repeats_hi))
            if p["Kc"] == 0.0:
                todo.append(("radau", partial(run_radau, p), repeats))
            for solver, fn, rep in todo:
                runs += ladder(fn, case, s0, solver, rep, ref, args, print_run)
    best = {(r.case, r.sigma0, r.solver): r for r in runs if r.selected}

    print(f"\nMatched accuracy (amplitude error < {args.threshold:g}): cheapest run, "
          f"wall [s] (rtol)")
    head = "".join(f"{NAMES[s]:>22}" for s in SOLVERS)
    print(f"  {'case':<4} {'sigma0':<7}{head} {'JiTCDDE/ours':>13} {'Radau/ours':>11}")
    summary = []
    for case in CASES:
        for s0 in SIGMA0:
            cells, row = "", dict(case=case, sigma0=s0)
            for s in SOLVERS:
                b = best.get((case, s0, s))
                tried = any(r.case == case and r.sigma0 == s0 and r.solver == s for r in runs)
                cell = (f"{b.wall:.4f} ({b.rtol:.0e})" if b else
                        ("none < thr" if tried else "not run"))
                cells += f"{cell:>22}"
                row[s] = dict(wall=b.wall, rtol=b.rtol, amp_err=b.amp_err) if b else None
            ours = best.get((case, s0, "rodas4"))
            ratios = {}
            for s in ("jitcdde", "radau"):
                b = best.get((case, s0, s))
                ratios[s] = b.wall / ours.wall if (b and ours) else math.nan
            row["jitcdde_over_ours"], row["radau_over_ours"] = ratios["jitcdde"], ratios["radau"]
            summary.append(row)
            print(f"  {case:<4} {s0:<7.0e}{cells} {fmt(ratios['jitcdde'], '.1f'):>13} "
                  f"{fmt(ratios['radau'], '.1f'):>11}")
    print("  (ours = rodas4)")

    shares = report_kernel_share(runs, refs)

    # targets
    print("\nTargets (matched accuracy, ours = rodas4)")
    targets = []

    def target(name, value, limit, ok_if_ge, unit="x"):
        if value is None or not math.isfinite(value):
            verdict, text = "SKIP", "not measured"
        else:
            ok = value >= limit if ok_if_ge else value < limit
            verdict = "PASS" if ok else "FAIL"
            text = f"{value:.1f}{unit} ({'>=' if ok_if_ge else '<'} {limit:g}{unit} required)"
        targets.append(dict(name=name, value=value, limit=limit, verdict=verdict))
        print(f"  {verdict}  {name}: {text}")

    for case in CASES:
        for s0, limit in ((1e3, 3.0), (1e4, 100.0), (1e5, 1000.0)):
            row = next(s for s in summary if s["case"] == case and s["sigma0"] == s0)
            target(f"case {case} sigma0={s0:.0e}: JiTCDDE time / ours", row["jitcdde_over_ours"],
                   limit, True)
    for case in CASES:
        lo, hi = best.get((case, 1e3, "rodas4")), best.get((case, 1e5, "rodas4"))
        growth = hi.wall / lo.wall if (lo and hi) else None
        target(f"case {case}: rodas4 wall time sigma0=1e5 / sigma0=1e3", growth, 2.0, False)
        fixed = {s0: next((r for r in runs if r.case == case and r.sigma0 == s0
                           and r.solver == "rodas4" and r.rtol == 1e-6 and r.ok), None)
                 for s0 in (1e3, 1e5)}
        if all(fixed.values()):
            print(f"        (at fixed rtol=1e-6: {fixed[1e5].wall / fixed[1e3].wall:.2f}x)")

    failures = [r for r in runs if not r.ok]
    if failures:
        print("\nFailed runs")
        for r in failures:
            print(f"  {r.case} sigma0={r.sigma0:.0e} {NAMES[r.solver]} rtol={r.rtol:.0e}: "
                  f"{r.message}")

    if args.json:
        out = dict(
            config=dict(quick=args.quick, repeats=repeats, jitc_repeats_hi=jitc_repeats_hi,
                        threshold=args.threshold, cheap=args.cheap,
                        rtol_ladder=RTOL_LADDER, atol="rtol * mu_s / sigma0", ref_tol=REF_TOL,
                        t_end=T_END, window=[900.0, T_END], samples=len(T_EVAL),
                        base=BASE, cases=CASES, sigma0=SIGMA0, sigma1="sqrt(sigma0)"),
            reference=[{k: v for k, v in ref.items() if k != "y"} for ref in refs.values()],
            cross_check=checks,
            jitcdde_compile={f"{s0:g}": j.compile_time for s0, j in jitc.items()},
            runs=[{**asdict(r), "us_per_step": r.us_per_step} for r in runs],
            matched=summary, kernel_share=shares, targets=targets)
        Path(args.json).write_text(json.dumps(out, indent=1, default=_json_default,
                                              allow_nan=True))
        print(f"\nJSON written to {args.json}")
    return 0


def _json_default(o):
    """NumPy scalars and arrays for :func:`json.dumps`."""
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o).__name__)


if __name__ == "__main__":
    sys.exit(main())
