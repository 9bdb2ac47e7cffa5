"""The period-doubling window of the P0 stick-slip cycle at Kc = 0: continuation vs ODE shooting.

At ``Kc = 0`` the flagship is an ODE; the reference is shooting with the
variational equations (SciPy LSODA, rtol 1e-11) integrated piecewise between
the kinks ``v = v_b`` (a terminal event on each, restart past it).  For each
mesh (60, 120, 240 intervals) the branch from the Hopf point is continued over
``v_b in [0.7, 0.95]``; printed: the located window ends and grazing, the
shooting's multiplier at ``end +- 1e-5`` (it must cross -1 in between), and
the leading nontrivial multiplier at three v_b against the shooting.

    python benchmarks/stick_slip_window.py [--meshes 60 120 240]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.integrate import solve_ivp

import codegen
from codegen.build.extension import extension_for_model

__all__ = ["ode_shooting"]


def ode_shooting(model, params, y0, P, rtol=1e-11):
    """Period and multipliers (largest first) of the cycle through ``y0`` (Newton with x(0) fixed)."""
    ext = extension_for_model(model.name)
    p = np.ascontiguousarray(model.param_vector(model.resolve(params)))
    vb, ud = float(params["v_b"]), np.zeros(model.n)

    def f(y):
        return np.frombuffer(ext.kernel(model.name, "rhs", 0.0, np.ascontiguousarray(y), ud, p), float)

    def fv(t, Y):
        A = np.frombuffer(ext.kernel(model.name, "jac_u", 0.0, np.ascontiguousarray(Y[:3]), ud, p),
                          float).reshape(3, 3)
        return np.concatenate([f(Y[:3]), (A @ Y[3:].reshape(3, 3)).ravel()])

    def kink(t, Y):
        return Y[1] - vb
    kink.terminal = True

    def flow(y, T):
        Y, t = np.concatenate([y, np.eye(3).ravel()]), 0.0
        while t < T:
            s = solve_ivp(fv, (t, T), Y, method="LSODA", rtol=rtol, atol=rtol * 1e-2, events=kink)
            Y, t = s.y[:, -1], s.t[-1]
            if s.status == 1:                     # on a kink: restart just past it
                Y, t = s.y_events[0][0], s.t_events[0][0]
                Y, t = Y + 1e-10 * fv(t, Y), t + 1e-10
        return Y[:3], Y[3:].reshape(3, 3)

    y0 = np.array(y0, float)
    for _ in range(10):
        yP, M = flow(y0, P)
        J = np.column_stack([(M - np.eye(3))[:, 1], (M - np.eye(3))[:, 2], f(yP)])
        dx = np.linalg.solve(J, y0 - yP)
        y0[1:] += dx[:2]
        P += dx[2]
        if np.max(np.abs(dx)) < 1e-11:
            break
    _, M = flow(y0, P)
    mu = np.linalg.eigvals(M)
    mu = mu[np.argsort(-np.abs(mu))]
    if np.min(np.abs(mu - 1)) > 1e-7:                 # the reference's own accuracy monitor
        raise RuntimeError(f"shooting: trivial multiplier off by {np.min(np.abs(mu - 1)):.1e}")
    return P, mu



def _leading(mu):
    """The nontrivial multiplier of largest modulus (the trivial one is the one nearest 1)."""
    mu = np.delete(np.asarray(mu), int(np.argmin(np.abs(np.asarray(mu) - 1))))
    return complex(mu[np.argmax(np.abs(mu))])


def _nontrivial(model, orbit):
    P, mu = ode_shooting(model, orbit.params, orbit(np.array([0.0]))[0], orbit.period)
    return P, np.delete(mu, int(np.argmin(np.abs(mu - 1))))


def doubling_sequence(m, L: int, max_order: int = 3) -> list[str]:
    """The period-doubling sequence from the P0 Kc = 0 branch on ``L`` intervals: report lines."""
    from codegen.analysis.orbits import orbit_branch
    t0 = time.perf_counter()
    b = orbit_branch(m, {"Kc": 0.0}, "v_b", (0.7, 0.95), intervals=L)
    pds = [s for s in b.specials("period_doubling") if s.located]
    lines = [f"intervals {L}: period 1, {len(b.points)} points, window "
             + ", ".join(f"{s.value:.10f}" for s in pds)]
    seq = [(pds[0].value, pds[0].status, pds[0].info.get("trivial_multiplier_error", float("nan")))]
    sp, order = pds[0], 1
    while order < 2 ** max_order:
        order *= 2
        nL = 2 * L if order == 2 else max(480, 4 * L)
        try:
            br = orbit_branch(m, {"Kc": 0.0}, "v_b", (0.789, 0.797), start=sp, intervals=min(nL, 2000),
                              max_points=150 if order == 2 else 60)
        except ValueError as e:
            lines.append(f"  period {order}: no switch ({e})")
            break
        nxt = [s for s in br.specials("period_doubling") if s.located and "end_of" not in s.info]
        unc = sum(p.stable is None for p in br.points)
        lines.append(f"  period {order} ({min(nL, 2000)} intervals): {len(br.points)} points "
                     f"({unc} uncertain), {br.status}: {br.reason}")
        if not nxt:
            break
        sp = nxt[0]
        seq.append((sp.value, sp.status, sp.info.get("trivial_multiplier_error", float("nan"))))
    for k, (v, st, err) in enumerate(seq, 1):
        lines.append(f"  d_{k} = {v:.10f} ({st}, |mu_trivial - 1| = {err:.0e})")
    for k in range(1, len(seq) - 1):
        r = (seq[k][0] - seq[k - 1][0]) / (seq[k + 1][0] - seq[k][0])
        lines.append(f"  (d_{k + 1} - d_{k}) / (d_{k + 2} - d_{k + 1}) = {r:.4f}")
    lines.append(f"  {time.perf_counter() - t0:.0f} s")
    return lines


def main(argv=None) -> int:
    from codegen.analysis.orbits import orbit_branch
    from codegen.cli.orbits import orbits_at
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--meshes", nargs="+", type=int, default=[60, 120, 240])
    ap.add_argument("--doublings", action="store_true", help="the period-doubling sequence")
    args = ap.parse_args(argv)
    m = codegen.get_model("friction_lugre")
    if args.doublings:
        for L in args.meshes:
            print("\n".join(doubling_sequence(m, L)), flush=True)
        return 0
    for L in args.meshes:
        t0 = time.perf_counter()
        b = orbit_branch(m, {"Kc": 0.0}, "v_b", (0.7, 0.95), intervals=L)
        print(f"intervals {L}: {len(b.points)} points in {time.perf_counter() - t0:.1f} s ({b.reason})")
        for s in b.special_points:
            if s.kind not in ("period_doubling", "grazing"):
                continue
            line = f"  {s.kind:16s} v_b = {s.value:.10f} {s.status}"
            if s.kind == "period_doubling":
                ref = []
                for dv in (-1e-5, 1e-5):
                    o = max(orbits_at(m, [b], s.value + dv), key=lambda q: q.peak_to_peak["x"])
                    rest = _nontrivial(m, o.orbit)[1]
                    ref.append(float(rest[np.abs(rest.imag) < 1e-9].real.min()))
                line += (f"  mu = {s.info['multiplier_re']:.9f}; shooting at -1e-5: {ref[0]:.6f}, "
                         f"+1e-5: {ref[1]:.6f}")
            print(line)
        for v in (0.745, 0.76, 0.78):
            o = max(orbits_at(m, [b], v), key=lambda q: q.peak_to_peak["x"])
            mu = _leading(o.multipliers).real
            ref = _nontrivial(m, o.orbit)[1][0].real
            print(f"  v_b = {v}: mu_2 = {mu:.10f}, shooting {ref:.10f}, difference {mu - ref:+.1e} "
                  f"({o.stability}, |mu_trivial - 1| = {o.trivial_error:.0e})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
