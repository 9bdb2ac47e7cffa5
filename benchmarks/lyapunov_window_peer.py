"""Peer check: the largest Lyapunov exponent inside the period-doubling window against JiTCDDE.

At P0, ``Kc = 0``, the uncontrolled stick-slip attractor is chaotic near the window's upper end
(``v_b = 0.7956``) and a stable cycle at ``v_b = 0.7962``.  Both tools run from the same state over the
same span; ``codegen.lyapunov_exponents`` at its default tolerances is compared with ``jitcdde_lyap``
(explicit Bogacki-Shampine, rtol 1e-7) within 4 standard errors of the difference, with the same verdict
on the sign.  A check against a peer, kept out of the test suite because compiling ``jitcdde_lyap``
for this model takes 60-100 s on this machine.

Usage::

    python benchmarks/lyapunov_window_peer.py
"""

from __future__ import annotations

import sys

import numpy as np

import codegen
from codegen.simulate.lyapunov import lyapunov_exponents


def jitc_friction():
    """``jitcdde_lyap`` of the LuGre oscillator (benchmarks/bench_lyapunov.py's form), compiled once,
    with ``Kc`` and ``v_b`` as control parameters: the peer of the exponents inside the window."""
    import os
    import tempfile

    import jitcdde
    import symengine as se
    from jitcdde import t, y
    v = codegen.get_model("friction_lugre").resolve({"Kc": 0.0})
    Kc, vb = se.Symbol("Kc"), se.Symbol("v_b")
    vr = vb - y(1)
    g = v["mu_k"] + (v["mu_s"] - v["mu_k"]) * se.exp(-(vr / v["v_s"]) ** 2)
    dz = vr - v["sigma0"] * se.sqrt(vr**2) * y(2) / g      # |v_r| as sqrt(v_r^2): see bench_lyapunov
    f = v["sigma0"] * y(2) + v["sigma1"] * dz + v["sigma2"] * vr
    rhs = [y(1), -2 * v["xi"] * y(1) - y(0) + (v["N0"] + Kc * (y(0, t - v["T"]) - y(0))) * f, dz]
    dde = jitcdde.jitcdde_lyap(rhs, n_lyap=1, verbose=False, control_pars=[Kc, vb])
    cwd = os.getcwd()
    with tempfile.TemporaryDirectory() as tmp:
        os.chdir(tmp)   # JiTCDDE's setuptools build must not see this repository
        try:
            dde.compile_C(verbose=False, simplify=False)
        finally:
            os.chdir(cwd)
    return dde


def _jitc_largest(dde, vb: float, t_end: float, transient: float, rtol: float) -> tuple[float, float]:
    """Largest exponent and its block-average standard error (10 blocks), as block_exponents."""
    u0 = codegen.equilibrium("friction_lugre", {"v_b": vb}) + np.array([1.0, 0.0, 0.0])
    dde.purge_past()
    dde.constant_past(u0, time=0.0)
    dde.set_parameters(0.0, vb)
    dde.set_integration_parameters(rtol=rtol, atol=rtol * 1e-3, first_step=1e-3, min_step=1e-16, max_step=1.0)
    dde.step_on_discontinuities()
    times = np.arange(dde.t + 1.0, t_end + 1e-9, 1.0)
    L, W = [], []
    for T in times:   # jitcdde_lyap: the local exponent over each unit step and its weight
        _, lyap, w = dde.integrate(T)
        L.append(lyap[0])
        W.append(w)
    keep = times >= transient
    L, W = np.array(L)[keep], np.array(W)[keep]
    ex = float(np.average(L, weights=W))
    means = [np.average(L[b], weights=W[b]) for b in np.array_split(np.arange(len(W)), 10)]
    return ex, float(np.std(means, ddof=1) / np.sqrt(10))


def window_exponent_against_jitcdde(jitc_friction, vb: float, t_end: float) -> bool:
    """Inside the period-doubling window at Kc = 0: the largest exponent at the default tolerance against
    JiTCDDE (explicit Bogacki-Shampine, rtol 1e-7, atol 1e-10: on the cycles of the window its value
    there is the one at rtol 1e-8), within 4 standard errors of the difference, and the same verdict
    on its sign.  The check is their agreement, not the finding."""
    ex_peer, se_peer = _jitc_largest(jitc_friction, vb, t_end, 400.0, 1e-7)
    m = codegen.get_model("friction_lugre")
    prm = {"v_b": vb, "Kc": 0.0}
    r = lyapunov_exponents(m, prm, codegen.equilibrium(m, prm) + [1.0, 0.0, 0.0], (0, t_end), n=1,
                           transient=400)
    if not r.success:
        print(f"v_b = {vb}: codegen run failed: {r.message}")
        return False
    ours, se = float(r.exponents[0]), float(r.stderr[0])
    agree = abs(ours - ex_peer) < 4 * np.hypot(se, se_peer) + 1e-4
    # the same verdict: positive beyond 4 s.e. on one side only where the other is beyond 3
    verdict = (not ours > 4 * se or ex_peer > 3 * se_peer) and (not ex_peer > 4 * se_peer or ours > 3 * se)
    print(f"v_b = {vb}: codegen {ours:+.4f} +- {se:.4f}, JiTCDDE {ex_peer:+.4f} +- {se_peer:.4f} "
          f"(t = {t_end:g}): {'agree' if agree and verdict else 'DISAGREE'}")
    return agree and verdict

def main() -> int:
    dde = jitc_friction()
    cases = ((0.7956, 3000.0), (0.7962, 1500.0))
    ok = [window_exponent_against_jitcdde(dde, vb, t_end) for vb, t_end in cases]
    print("PASS" if all(ok) else "FAIL")
    return 0 if all(ok) else 1


if __name__ == "__main__":
    sys.exit(main())
