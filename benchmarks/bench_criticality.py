"""Benchmark: the MMS coefficient beta at many Hopf points, three ways.

Run::

    python benchmarks/bench_criticality.py [--points 100000] [--slow-points 1000]

Hopf points of the flagship come from the closed-form (Kc, T) curves over a
grid of belt velocities (exact Hopf points).  beta is evaluated (1) through
the emitted C kernel, (2) through ``sympy.lambdify`` of the same derived MMS
formulas (adjugate eigenvectors, h20/h11 solves and the secular coefficient N,
linear algebra in NumPy), and (3) through the numerical normal form
(:func:`codegen.analysis.criticality.lyapunov_coefficient`).  The two slow ways
run on ``--slow-points`` of the points; times per point and ratios are printed,
with the largest relative difference between the three.
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np
import sympy as sp

from codegen.analysis import gain_delay_curves
from codegen.analysis.criticality import lyapunov_coefficient
from codegen.build.extension import load_extension
from codegen.build.pipeline import REPO_ROOT
from codegen.derive.linear import OMEGA, derive_linear
from codegen.derive.mms import derive_mms
from codegen.models import get_model


def hopf_points(n_points: int):
    m = get_model("friction_lugre")
    n_vb = max(2, n_points // 400)
    pts = []
    for vb in np.linspace(0.1, 1.2, n_vb):
        (c,) = gain_delay_curves(m, {"v_b": vb}, np.linspace(0.5, 3.0, 1000), branches=1)
        ok = np.isfinite(c.x) & (c.x > 0) & (c.x < 5) & (c.y > 0)
        for K, T, w in zip(c.x[ok], c.y[ok], c.omega[ok]):
            pts.append((vb, K, T, w))
    pts = pts[:n_points]
    base = m.resolve()
    iv, ik, it = (m.param_names.index(s) for s in ("v_b", "Kc", "T"))
    P = np.tile(np.array(m.param_vector(base)), (len(pts), 1))
    arr = np.array(pts)
    P[:, iv], P[:, ik], P[:, it] = arr[:, 0], arr[:, 1], arr[:, 2]
    return m, P, arr[:, 3]


def lambdify_evaluator(m):
    """beta(p, omega) from the derived formulas through sympy.lambdify + NumPy."""
    la = derive_linear(m, gain=m.control_gain)
    mm = derive_mms(m, la)
    ps = list(m.param_symbols)
    z = mm.zeta
    n = mm.n
    args = ps + [OMEGA] + z
    D1 = sp.lambdify(args, mm.Delta_iw, "numpy")
    D2 = sp.lambdify(args, mm.Delta_2iw, "numpy")
    D0 = sp.lambdify(args, mm.Delta_0, "numpy")
    Dp = sp.lambdify(args, mm.Dprime, "numpy")
    tens = list(mm.Bsym.values()) + list(mm.Csym.values())
    tvals = sp.lambdify(ps, list(mm.B.values()) + list(mm.C.values()), "numpy")
    vec = mm.phi + mm.phib
    F20 = sp.lambdify(args + vec + tens, mm.F2_20, "numpy")
    F11 = sp.lambdify(args + vec + tens, mm.F2_11, "numpy")
    Nf = sp.lambdify(args + vec + mm.h20 + mm.h20b + mm.h11 + tens, mm.N, "numpy")
    tau = m.param_names.index(m.delays[0])

    def beta(p, w):
        zz = [np.exp(-1j * w * p[tau])]
        a = list(p) + [w] + zz
        M = np.array(D1(*a), dtype=complex)
        # first column / row of adj(Delta) by explicit minors (Delta is singular here)
        cof = np.array([[(-1) ** (i + j) * np.linalg.det(np.delete(np.delete(M, i, 0), j, 1))
                         for j in range(n)] for i in range(n)])
        phi = cof[0, :] / cof[0, 0]
        psi = cof[:, 0]
        t = tvals(*p)
        v = list(phi) + list(phi.conj())
        h20 = np.linalg.solve(np.array(D2(*a), dtype=complex), np.array(F20(*a, *v, *t), dtype=complex))
        h11 = np.linalg.solve(np.array(D0(*a), dtype=complex), np.array(F11(*a, *v, *t), dtype=complex))
        N = np.array(Nf(*a, *v, *h20, *h20.conj(), *h11, *t), dtype=complex)
        return (psi @ N) / (psi @ np.array(Dp(*a), dtype=complex) @ phi)

    return beta


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--points", type=int, default=100_000)
    ap.add_argument("--slow-points", type=int, default=1000)
    args = ap.parse_args()
    warnings.simplefilter("ignore", RuntimeWarning)
    m, P, W = hopf_points(args.points)
    ext = load_extension()
    t0 = time.perf_counter()
    beta_c = np.array([complex(*ext.mms(m.name, p, w)[-2:]) for p, w in zip(P, W)])
    t_c = (time.perf_counter() - t0) / len(W)
    k = min(args.slow_points, len(W))
    idx = np.linspace(0, len(W) - 1, k).astype(int)
    lam = lambdify_evaluator(m)
    t0 = time.perf_counter()
    beta_l = np.array([lam(P[i], W[i]) for i in idx])
    t_l = (time.perf_counter() - t0) / k
    names = m.param_names
    t0 = time.perf_counter()
    beta_n = np.array([lyapunov_coefficient(m, dict(zip(names, P[i])), W[i]) for i in idx])
    t_n = (time.perf_counter() - t0) / k
    d_l = np.max(np.abs(beta_l - beta_c[idx]) / np.abs(beta_c[idx]))
    d_n = np.max(np.abs(beta_n - beta_c[idx]) / np.abs(beta_c[idx]))
    print(f"{len(W)} Hopf points of friction_lugre (closed-form (Kc, T) curves, {REPO_ROOT.name})")
    print(f"{'way':40s} {'points':>8s} {'us/point':>10s} {'ratio':>8s}  max rel. diff to C")
    print(f"{'compiled MMS kernel (C)':40s} {len(W):8d} {t_c * 1e6:10.2f} {1.0:8.1f}  -")
    print(f"{'sympy.lambdify of the MMS formulas':40s} {k:8d} {t_l * 1e6:10.2f} {t_l / t_c:8.1f}  {d_l:.2e}")
    print(f"{'numerical normal form (c1)':40s} {k:8d} {t_n * 1e6:10.2f} {t_n / t_c:8.1f}  {d_n:.2e}")
    print(f"sub/supercritical split: {np.mean(beta_c.real > 0) * 100:.1f}% subcritical")


if __name__ == "__main__":
    main()
