"""Models whose equilibrium has no closed form, and the textbook Mackey-Glass equation.

The linear analysis, the MMS and the normal form run at ``u*`` from Newton on the
compiled right-hand side.  Every number is checked against a computation written
here: the equilibrium by ``brentq``, the characteristic equation linearised by hand,
its roots by ``fsolve`` or in closed form, and simulations on both sides.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from scipy.optimize import brentq, fsolve

import codegen
from codegen.derive.linear import derive_equilibrium
from codegen.model import DDEModel, Param, delayed_symbol, param_symbol, state_symbol

_x, _xd = state_symbol("x"), delayed_symbol("x", "T")
_a, _b, _c = param_symbol("a"), param_symbol("b"), param_symbol("c")
#: x' = -x + a tanh(x(t - T)) + b + c sin(x): x* solves a transcendental equation
TANH = DDEModel("ne_tanh", states=["x"],
                params=[Param("a", -3.0), Param("b", 0.5), Param("c", 0.3), Param("T", 1.0)],
                delays=["T"], rhs=[-_x + _a * sp.tanh(_xd) + _b + _c * sp.sin(_x)])

_y, _yd = state_symbol("y"), delayed_symbol("y", "tau")
_be, _ga, _n = param_symbol("beta"), param_symbol("gamma"), param_symbol("n")
#: Mackey-Glass as in the textbook: Hill exponent n symbolic, no equilibrium_guess
MG = DDEModel("ne_mackey_glass", states=["y"],
              params=[Param("beta", 2.0), Param("gamma", 1.0), Param("n", 10.0), Param("tau", 2.0)],
              delays=["tau"], rhs=[_be * _yd / (1 + _yd**_n) - _ga * _y])


def _tanh_eq(a, b=0.5, c=0.3):
    # g is strictly decreasing for a < 0 (g' = -1 + a sech^2 + c cos <= -0.7): one root
    return brentq(lambda x: -x + a * math.tanh(x) + b + c * math.sin(x), -20, 20, xtol=1e-15)


def _tanh_char(lam, a, T, b=0.5, c=0.3):
    """D(lam) = lam + 1 - c cos x* - a sech^2(x*) e^{-lam T}, linearised by hand."""
    x = _tanh_eq(a, b, c)
    return lam + 1 - c * math.cos(x) - a / math.cosh(x) ** 2 * np.exp(-lam * T)


def _amplitude(model, params, t_end=150.0):
    u = codegen.equilibrium(model, params)
    r = codegen.integrate(model, params, (0, t_end), u + 0.05, rtol=1e-8, t_eval=np.linspace(0, t_end, 3001))
    assert r.status == 0, r.message
    y = r.y[0]
    return np.ptp(y[1000:1500]), np.ptp(y[-500:])


def test_transcendental_hopf_point_matches_fsolve_and_simulation():
    hp = codegen.hopf_points(TANH, {}, "a", (-6.0, -1.0))
    assert len(hp) == 1
    h = hp[0]
    # independent: x*(a) by brentq inside the hand-written D(i w; a) = 0, solved by fsolve
    def F(z):
        d = _tanh_char(1j * z[1], z[0], 1.0)
        return [d.real, d.imag]
    a_ref, w_ref = fsolve(F, [-2.0, 2.0], xtol=1e-13)
    assert abs(h.value - a_ref) < 1e-9 and abs(h.omega - w_ref) < 1e-9
    assert codegen.equilibrium(TANH, {"a": h.value})[0] == pytest.approx(_tanh_eq(h.value), abs=1e-12)
    # simulation on both sides: a growing oscillation below a_H (crossing '-'), a decaying one above
    grow = _amplitude(TANH, {"a": h.value - 0.3})
    decay = _amplitude(TANH, {"a": h.value + 0.3})
    assert h.crossing == "-"
    assert grow[1] > grow[0] and decay[1] < 0.1 * decay[0]


def test_transcendental_criticality_roots_and_chain_rule():
    h = codegen.hopf_points(TANH, {}, "a", (-6.0, -1.0))[0]
    # alpha = d lam / d a at the Hopf point: the equilibrium moves with a (du*/da != 0);
    # against a central difference of the polished rightmost root (O(h^2) = 1e-8)
    da = 1e-4
    rts = [codegen.rightmost_roots(TANH, {"a": h.value + s * da}, 2) for s in (1, -1)]
    lam = [r[np.argmax(r.imag)] for r in rts]
    dlam = (lam[0] - lam[1]) / (2 * da)
    # the roots are roots of the hand-written characteristic function
    assert abs(_tanh_char(lam[0], h.value + da, 1.0)) < 1e-9
    c = codegen.mms_coefficients(TANH, h.params, "a", h.omega)
    assert abs(c.alpha - dlam) < 1e-6 * abs(dlam)
    # MMS and the normal form (d2/d3 kernels at the numeric u*) agree on beta
    l1 = codegen.lyapunov_coefficient(TANH, h.params, h.omega)
    assert c.beta.real * l1.real > 0 and abs(l1 / c.beta - abs(l1 / c.beta)) < 1e-8 * abs(l1 / c.beta)
    assert codegen.count_unstable(TANH, {"a": h.value - 0.3}) == 2
    assert codegen.count_unstable(TANH, {"a": h.value + 0.3}) == 0


def _mg_hand(beta, gamma, n):
    """x* = ((beta - gamma)/gamma)^(1/n); D = lam + gamma - b1 e^{-lam tau}, b1 = f'(x*)."""
    x = ((beta - gamma) / gamma) ** (1 / n)
    b1 = beta * (1 + x**n * (1 - n)) / (1 + x**n) ** 2
    w = math.sqrt(b1**2 - gamma**2)
    tau0 = math.acos(gamma / b1) / w   # i w + gamma = b1 e^{-i w tau}, b1 < -gamma
    return x, w, [tau0 + 2 * math.pi * k / w for k in range(8)]


def test_mackey_glass_textbook_builds_and_matches_closed_form():
    notes = derive_equilibrium(MG).notes
    assert len(notes) == 1 and "x = 0" not in notes[0] and "y = 0" in notes[0] and "y(t - tau)**n" in notes[0]
    prm = {"n": 8.0, "beta": 2.2}
    x, w, taus = _mg_hand(2.2, 1.0, 8.0)
    assert codegen.equilibrium(MG, prm)[0] == pytest.approx(x, rel=1e-13)
    hp = codegen.hopf_points(MG, prm, "tau", (0.1, 3.0))
    ref = [t for t in taus if t < 3.0]
    assert [h.value for h in hp] == pytest.approx(ref, rel=1e-10)
    assert all(h.omega == pytest.approx(w, rel=1e-10) and h.crossing == "+" for h in hp)
    # the chart's labels against the count of the hand formula: 2 per crossing below tau
    ch = codegen.stability_chart(MG, {"beta": 2.2}, ("n", 6.0, 12.0), ("tau", 0.1, 3.0), labels=8)
    assert ch.certificate.unresolved == 0
    for i, nv in enumerate(ch.gx):
        _, _, tk = _mg_hand(2.2, 1.0, nv)
        for j, tv in enumerate(ch.gy):
            assert ch.unstable[j, i] == 2 * sum(t < tv for t in tk), (nv, tv)


def test_mackey_glass_orbit_branch_and_lyapunov():
    h = codegen.hopf_points(MG, {}, "tau", (0.1, 1.0))[0]
    c = codegen.mms_coefficients(MG, h.params, "tau", h.omega)
    assert c.kind == "supercritical"
    br = codegen.orbit_branch(MG, {}, "tau", (0.1, 1.0), start=h, max_points=12)
    assert br.status == "ok"
    # the branch leaves the Hopf point with the period 2 pi / omega ...
    assert br.periods[0] == pytest.approx(2 * math.pi / h.omega, rel=1e-3)
    # ... and the MMS amplitude: peak-to-peak 4 r, r = sqrt(-Re alpha d / Re beta), error O(d)
    d = br.values - h.value
    k = int(np.argmax(d > 3e-4))
    r = math.sqrt(-c.alpha.real * d[k] / c.beta.real)
    assert d[k] < 2e-3 and br.peak_to_peak("y")[k] == pytest.approx(4 * r, rel=0.05)
    # the largest Lyapunov exponent at a stable equilibrium is the rightmost root's real part
    lam = codegen.rightmost_roots(MG, {"tau": 0.3}, 1)[0]
    le = codegen.lyapunov_exponents(MG, {"tau": 0.3}, codegen.equilibrium(MG, {}) + 1e-3, (0, 60.0))
    assert le.status == 0 and abs(le.exponents[0] - lam.real) < 3 * le.stderr[0]   # its statistical error


def test_equilibrium_branch_folds_and_naming_the_equilibrium():
    from codegen.analysis.equilibria import equilibrium_near

    prm = {"a": 3.0, "c": 0.3}
    br = codegen.equilibrium_branch(TANH, dict(prm, b=-2.0), "b", (-2.0, 2.0), stability=True)
    assert br.status == "ok" and br.values[0] == -2.0 and br.values[-1] == 2.0
    g = [(lambda x, b=b: -x + 3 * math.tanh(x) + b + 0.3 * math.sin(x)) for b in br.values]
    assert max(abs(gk(u[0])) for gk, u in zip(g, br.states)) < 1e-10
    # folds: g(x) = 0 = g'(x) (by hand), g' = -1 + 3 sech^2 x + 0.3 cos x
    def g1(x):
        return -1 + 3 / math.cosh(x) ** 2 + 0.3 * math.cos(x)
    ref = sorted(x - 3 * math.tanh(x) - 0.3 * math.sin(x) for x in (brentq(g1, 0.1, 3, xtol=1e-15),
                                                                    brentq(g1, -3, -0.1, xtol=1e-15)))
    assert [f.status for f in br.folds] == ["located", "located"]
    # one real root crosses zero at each fold: the middle branch (g'(x*) > 0, |x*| < x_fold) is unstable
    xf = brentq(g1, 0.1, 3, xtol=1e-15)
    assert list(br.unstable) == [int(abs(u[0]) < xf) for u in br.states]
    assert [f.value for f in br.folds] == pytest.approx(ref, abs=1e-10)
    # three equilibria at b = 0: the outer two stable, the middle one with one real unstable root
    roots = [brentq(lambda x: -x + 3 * math.tanh(x) + 0.3 * math.sin(x), lo, hi, xtol=1e-14)
             for lo, hi in ((-5, -1), (-0.5, 0.5), (1, 5))]
    assert sorted(u[0] for u in br.at(0.0)) == pytest.approx(roots, abs=1e-3)   # linear interpolation
    p0 = dict(prm, b=0.0)
    for r in roots:
        with equilibrium_near(TANH, [r + 0.1]):
            assert codegen.equilibrium(TANH, p0)[0] == pytest.approx(r, abs=1e-12)
            # the count by the argument principle on D(lam) = lam + 1 - 0.3 cos x* - 3 sech^2(x*) e^{-lam}
            # (T = 1) around [0, 6] x [-6, 6]: a root with Re lam >= 0 has |lam| <= 1.3 + 3
            k0, k1 = -1 + 0.3 * math.cos(r), 3 / math.cosh(r) ** 2
            z = np.concatenate([np.linspace(-6j, 6 - 6j, 4000), np.linspace(6 - 6j, 6 + 6j, 4000),
                                np.linspace(6 + 6j, 6j, 4000), np.linspace(6j, -6j, 4000)]) + 1e-9
            dz = z - k0 - k1 * np.exp(-z)
            wind = round(np.sum(np.angle(dz[1:] / dz[:-1])) / (2 * math.pi))
            assert codegen.count_unstable(TANH, p0) == wind
            assert wind == (1 if abs(r) < 1 else 0)
    with pytest.raises(ValueError, match="vary"):
        codegen.equilibrium_branch(TANH, prm, None, (-2, 2))
    with pytest.raises(ValueError, match="bounds"):
        codegen.equilibrium_branch(TANH, prm, "b")


def test_simulation_task_measures_what_the_model_has():
    task = codegen.SimulationTask(model=MG, t_end=40.0, window=20.0)
    out = task({"tau": 2.5})
    assert set(out) == {"ptp_y", "period", "status"} and out["status"] == 0
    assert task.perturb == {"y": 1.0}
    # tau = 2.5 is past the first Hopf point (0.47): the equilibrium is unstable, the solution oscillates
    assert codegen.count_unstable(MG, {"tau": 2.5}) > 0
    assert out["ptp_y"] > 0.1 and math.isfinite(out["period"])


def test_no_equilibrium_is_no_answer_not_an_empty_list(monkeypatch):
    """An empty list says 'no Hopf point of the equilibrium': it needs an equilibrium to say it of.
    beta < gamma: the equilibrium y = 0 (Newton from the zero start) has D = lam + gamma - beta
    e^{-lam tau}, |P(i w)| > |Q(i w)| at every w, so no crossing: [] stands.  Where Newton finds
    no equilibrium anywhere on the line (here made to fail), the answer is an error instead."""
    prm = {"beta": 0.5, "gamma": 1.0}
    assert codegen.hopf_points(MG, prm, "tau", (0.1, 3.0)) == []
    import codegen.analysis.hopf as hopf_mod

    def no_equilibrium(model, params):
        raise ValueError("no equilibrium of model ne_mackey_glass found by Newton")

    monkeypatch.setattr(hopf_mod, "equilibrium", no_equilibrium)
    with pytest.raises(ValueError, match="no equilibrium of model ne_mackey_glass found for tau"):
        codegen.hopf_points(MG, prm, "tau", (0.1, 3.0))
