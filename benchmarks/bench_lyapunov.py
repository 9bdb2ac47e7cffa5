"""Benchmark: Lyapunov spectra by ``codegen.lyapunov_exponents`` against JiTCDDE's ``jitcdde_lyap``.

Two cases, both tools in the same run, same time span, transient and averaging:

* **stick-slip** -- ``friction_lugre`` at P0 with ``Kc = 0, v_b = 0.76`` (stiff:
  ``sigma0 = 1000``), ``n = 2`` exponents over ``t in [0, 2000]`` from
  ``equilibrium + (1, 0, 0)``, transient 200.  The exact values come from the
  Floquet multipliers of the cycle (an ODE at ``Kc = 0``): the monodromy matrix
  by ``scipy.integrate.solve_ivp`` (LSODA, ``rtol = 1e-10``) over one period
  between two upward crossings of ``x = x*``; ``lambda_1 = 0``,
  ``lambda_2 = log|mu_2| / period``.
* **Mackey-Glass** -- ``beta = 0.2, gamma = 0.1, n = 10, tau = 17`` (chaotic),
  ``n = 4`` exponents over ``t in [0, 50000]`` (``10000`` with ``--quick``) from
  the constant past 0.5, transient 1000.  No exact values: the two tools are compared with each other
  within their block-average standard errors (JiTCDDE's spread is estimated
  from the same 10 blocks of its weighted local exponents).

Matched accuracy (stick-slip): each tool runs over a ladder of ``rtol``
(``atol = rtol * 1e-3``) and is represented by its cheapest run whose largest
error against the Floquet values is below ``--threshold`` (default 5e-3, a few
block standard errors of a 1800-long average).  Times are medians of
``--repeats`` runs; the JiTCDDE compile is timed separately and excluded.

Usage::

    python benchmarks/bench_lyapunov.py [--quick] [--repeats N] [--threshold EPS] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
try:
    import codegen
except ImportError:  # run from a checkout without installing
    sys.path.insert(0, str(ROOT))
    import codegen
sys.path.insert(0, str(ROOT / "benchmarks"))

from peers import ode_monodromy  # noqa: E402

STICK = {"v_b": 0.76, "Kc": 0.0}


def floquet_reference() -> tuple[float, np.ndarray]:
    """Period and exact exponents (0, log|mu_2|/P) of the Kc = 0 stick-slip cycle."""
    P, mu = ode_monodromy(STICK)
    return P, np.array([0.0, np.log(abs(mu[1])) / P])


def friction_rhs_for_lyap(v):
    """The LuGre oscillator (as ``benchmarks/peers.py``) with ``|v_r|`` written ``sqrt(v_r^2)``.

    The code generation of ``jitcdde_lyap`` crashes on the derivative of
    symengine's ``Abs`` (symengine 0.x); ``sqrt(v_r^2)`` is the same function and
    its derivative ``v_r/|v_r|`` the sign away from ``v_r = 0``.  ``Kc`` stays a
    control parameter: with ``Kc = 0`` folded in, the equation has no delayed
    term and ``jitcdde_lyap``'s tangent norms vanish.  Returns the rhs and ``[Kc]``.
    """
    import symengine as se
    from jitcdde import t, y
    Kc = se.Symbol("Kc")
    vr = v["v_b"] - y(1)
    g = v["mu_k"] + (v["mu_s"] - v["mu_k"]) * se.exp(-(vr / v["v_s"]) ** 2)
    dz = vr - v["sigma0"] * se.sqrt(vr**2) * y(2) / g
    f = v["sigma0"] * y(2) + v["sigma1"] * dz + v["sigma2"] * vr
    return [y(1), -2 * v["xi"] * y(1) - y(0) + (v["N0"] + Kc * (y(0, t - v["T"]) - y(0))) * f, dz], [Kc]


def ours(model, params, history, t_end, n, transient, rtol, method="rodas4"):
    t0 = time.perf_counter()
    r = codegen.lyapunov_exponents(model, params, history, (0.0, t_end), n=n, transient=transient,
                                   rtol=rtol, atol=rtol * 1e-3, method=method)
    return time.perf_counter() - t0, r.exponents, r.stderr, r.status


class JitcLyap:
    """A ``jitcdde_lyap`` problem compiled once; ``run`` integrates it at a tolerance."""

    def __init__(self, rhs, n, past, control=(), values=()):
        from jitcdde import jitcdde_lyap
        t0 = time.perf_counter()
        self.dde = jitcdde_lyap(rhs, n_lyap=n, verbose=False, control_pars=list(control))
        self.values = list(values)
        cwd = os.getcwd()
        with tempfile.TemporaryDirectory() as tmp, warnings.catch_warnings():
            os.chdir(tmp)  # JiTCDDE's setuptools build must not see this repository
            try:
                self.dde.compile_C(verbose=False, simplify=False)
            finally:
                os.chdir(cwd)
        self.compile_s = time.perf_counter() - t0
        self.past = past

    def run(self, t_end, transient, rtol, interval):
        d = self.dde
        t0 = time.perf_counter()
        d.purge_past()
        d.constant_past(self.past, time=0.0)
        if self.values:
            d.set_parameters(*self.values)
        d.set_integration_parameters(rtol=rtol, atol=rtol * 1e-3, first_step=1e-3,
                                     min_step=1e-12, max_step=interval)
        d.step_on_discontinuities()
        times = np.arange(d.t + interval, t_end + 1e-9, interval)
        L, W = [], []
        for T in times:
            _, ly, w = d.integrate(T)
            L.append(ly)
            W.append(w)
        wall = time.perf_counter() - t0
        L, W = np.array(L), np.array(W)
        keep = times >= transient
        L, W = L[keep], W[keep]
        ex = np.average(L, axis=0, weights=W)
        blocks = np.array_split(np.arange(len(W)), 10)
        means = np.array([np.average(L[b], axis=0, weights=W[b]) for b in blocks])
        err = means.std(axis=0, ddof=1) / np.sqrt(len(blocks))
        return wall, ex, err, 0


def median_run(fn, repeats):
    runs = [fn() for _ in range(repeats)]
    wall = statistics.median(r[0] for r in runs)
    return (wall, *runs[-1][1:])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer tolerances and repeats")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threshold", type=float, default=5e-3)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    reps = 1 if args.quick else args.repeats
    ladder = [1e-4, 1e-5, 1e-6] if args.quick else [1e-4, 1e-5, 1e-6, 1e-7]
    out: dict = {}

    # ---- stick-slip cycle
    P, exact = floquet_reference()
    print(f"stick-slip (P0, Kc=0, v_b=0.76): period {P:.6f}, Floquet exponents {exact}")
    m = codegen.get_model("friction_lugre")
    vals = m.resolve(STICK)
    u0 = codegen.equilibrium(m, STICK) + [1.0, 0.0, 0.0]
    rhs, control = friction_rhs_for_lyap(vals)
    jl = JitcLyap(rhs, 2, list(u0), control, [vals["Kc"]])
    print(f"  JiTCDDE compile: {jl.compile_s:.1f} s (not in the timings)")
    rows = {"codegen rodas4": [], "jitcdde_lyap": []}
    for rtol in ladder:
        rows["codegen rodas4"].append((rtol, *median_run(
            lambda r=rtol: ours(m, STICK, u0, 2000.0, 2, 200.0, r), reps)))
        rows["jitcdde_lyap"].append((rtol, *median_run(lambda r=rtol: jl.run(2000.0, 200.0, r, 1.0), reps)))
    best = {}
    for name, rs in rows.items():
        for rtol, wall, ex, err, st in rs:
            e = float(np.max(np.abs(ex - exact)))
            print(f"  {name:15s} rtol={rtol:.0e}: {wall:8.3f} s  exponents {np.round(ex, 5)} "
                  f"+- {np.round(err, 5)}  max error {e:.2e}  status {st}")
            if e < args.threshold and name not in best:
                best[name] = (rtol, wall)
    ratio = None
    if len(best) == 2:
        ratio = best["jitcdde_lyap"][1] / best["codegen rodas4"][1]
        print(f"  matched accuracy (max error < {args.threshold:g}): "
              f"codegen {best['codegen rodas4'][1]:.3f} s "
              f"(rtol {best['codegen rodas4'][0]:.0e}), JiTCDDE {best['jitcdde_lyap'][1]:.3f} s "
              f"(rtol {best['jitcdde_lyap'][0]:.0e}): ratio JiTCDDE/codegen = {ratio:.1f}")
    else:
        print(f"  no matched pair below {args.threshold:g}: {best}")
    out["stick_slip"] = {"period": P, "exact": exact.tolist(), "best": best, "ratio": ratio,
                         "runs": {k: [[r[0], r[1], list(r[2]), list(r[3]), r[4]] for r in v]
                                  for k, v in rows.items()}}

    # ---- Mackey-Glass
    from jitcdde import t, y
    tau = 17.0
    mg = [0.2 * y(0, t - tau) / (1 + y(0, t - tau) ** 10) - 0.1 * y(0)]
    jm = JitcLyap(mg, 4, [0.5])
    span = 1e4 if args.quick else 5e4
    print(f"Mackey-Glass (tau=17), 4 exponents over [0, {span:g}], transient 1000; "
          f"JiTCDDE compile {jm.compile_s:.1f} s")
    res = {
        "codegen dopri5": median_run(lambda: ours("mackey_glass", None, [0.5], span, 4, 1e3, 1e-6, "dopri5"),
                                     reps),
        "codegen rodas4": median_run(lambda: ours("mackey_glass", None, [0.5], span, 4, 1e3, 1e-6), reps),
        "jitcdde_lyap": median_run(lambda: jm.run(span, 1e3, 1e-6, tau), reps),
    }
    for name, (wall, ex, err, _st) in res.items():
        print(f"  {name:15s} {wall:8.3f} s  exponents {np.round(ex, 5)} +- {np.round(err, 5)}")
    j = res["jitcdde_lyap"]
    for name in ("codegen dopri5", "codegen rodas4"):
        r = res[name]
        z = np.abs(r[1] - j[1]) / np.hypot(r[2], j[2])
        zs = abs(r[1][2:].sum() - j[1][2:].sum()) / np.hypot(np.hypot(*r[2][2:]), np.hypot(*j[2][2:]))
        print(f"  {name} vs JiTCDDE: |difference| / combined stderr = {np.round(z, 2)} "
              f"(lambda_3 + lambda_4: {zs:.2f}); "
              f"time ratio JiTCDDE/{name.split()[1]} = {j[0] / r[0]:.1f}")
    out["mackey_glass"] = {k: {"wall_s": v[0], "exponents": list(v[1]), "stderr": list(v[2])}
                           for k, v in res.items()}
    if args.json:
        args.json.write_text(json.dumps(out, indent=1, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
