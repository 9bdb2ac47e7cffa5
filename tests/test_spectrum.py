"""Tests of the characteristic roots (``codegen.analysis.spectrum``) against independent results.

* ``linear_dde`` (``lam = b + W_j(-a T e^{-bT}) / T``) and Wright's equation
  (``lam + a e^{-lam} = 0``) against SciPy's Lambert W;
* the friction oscillator without delayed feedback against ``eigvals(A_0)``;
* with feedback: residual of the characteristic equation, a stability change
  located by bisection, and growth rates measured on simulations.

The Jacobians used for the checks are evaluated here directly from the
compiled kernels, not through the module under test.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq, minimize_scalar
from scipy.special import lambertw

import codegen
from codegen.analysis.spectrum import (
    N_MIN,
    count_unstable,
    crossing_direction,
    generator_matrix,
    rightmost_roots,
)
from codegen.build.extension import extension_for_model
from codegen.models import get_model
from codegen.simulate.equilibrium import equilibrium

# Newton on det Delta converges quadratically to simple roots: polished roots
# are exact to a few ulps of |lam| (measured <= 2e-16 relative), so 1e-10
# leaves a wide margin for other BLAS builds.
POLISHED_RTOL = 1e-10


def _jacobians(name: str, params: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``A_0`` (n, n), ``A_k`` (nd, n, n) and the delays at the equilibrium, from the kernels."""
    m = get_model(name)
    vals = m.resolve(params, scope="equilibrium")
    u = equilibrium(m, vals)
    n, nd = m.n, len(m.delays)
    ext = extension_for_model(m.name)
    p = np.ascontiguousarray(m.param_vector(vals))
    ud = np.ascontiguousarray(np.tile(u, nd))
    A0 = np.frombuffer(ext.kernel(m.name, "jac_u", 0.0, u, ud, p), float).reshape(n, n)
    A = np.frombuffer(ext.kernel(m.name, "jac_ud", 0.0, u, ud, p), float).reshape(nd, n, n)
    return A0, A, np.array([vals[d] for d in m.delays])


def _delta(lam: complex, A0, A, taus) -> np.ndarray:
    return lam * np.eye(len(A0)) - A0 - sum(Ak * np.exp(-lam * tk) for Ak, tk in zip(A, taus))


def _lambert_roots(a: float, b: float, T: float, branches: int = 12) -> np.ndarray:
    """Roots of ``lam = b - a e^{-lam T}`` on Lambert W branches ``-branches..branches``, sorted."""
    z = -a * T * math.exp(-b * T)
    lam = np.array([b + lambertw(z, j) / T for j in range(-branches, branches + 1)])
    # branches 0 and -1 coincide when both roots are real; drop repeats
    uniq: list[complex] = []
    for x in lam:
        if all(abs(x - q) > 1e-12 * max(1.0, abs(x)) for q in uniq):
            uniq.append(complex(x))
    out = np.array(uniq)
    return out[np.lexsort((-out.imag, -out.real))]


def _assert_same_set(got: np.ndarray, want: np.ndarray, rtol: float) -> None:
    assert len(got) == len(want), (got, want)
    for x in want:
        err = np.min(np.abs(got - x))
        assert err <= rtol * abs(x), (x, got, err / abs(x))


def _random_linear_params(seed: int) -> dict[str, float]:
    rng = np.random.default_rng(seed)
    return {"a": float(rng.uniform(0.2, 5.0)), "b": float(rng.uniform(-1.0, 1.0)),
            "T": float(rng.uniform(0.3, 3.0))}


# -- (a) linear DDE against Lambert W ---------------------------------------------------------------

LINEAR_CASES = [
    {"a": 1.0, "b": 0.0, "T": 1.0},      # complex rightmost pair
    {"a": 2.0, "b": 0.5, "T": 1.5},      # unstable pair
    {"a": 0.2, "b": 0.0, "T": 1.0},      # two real rightmost roots (W_0 and W_-1 real)
    {"a": 0.3, "b": -0.2, "T": 3.0},
    {"a": 5.0, "b": 1.0, "T": 0.5},
]


@pytest.mark.parametrize("params", LINEAR_CASES + [_random_linear_params(s) for s in range(4)],
                         ids=lambda p: ",".join(f"{k}={v:.3g}" for k, v in p.items()))
@pytest.mark.parametrize("k", [1, 6])
def test_linear_dde_lambert(params, k):
    roots, info = rightmost_roots("linear_dde", params, k=k, return_info=True)
    assert info.converged and info.polished.all()
    want = _lambert_roots(params["a"], params["b"], params["T"])
    assert len(roots) in (k, k + 1)
    _assert_same_set(roots, want[: len(roots)], POLISHED_RTOL)
    # sorted by decreasing real part, pairs exactly conjugate and whole
    assert np.all(np.diff(roots.real) <= 0)
    for r in roots[roots.imag != 0]:
        assert np.count_nonzero(roots == r.conjugate()) == 1


@pytest.mark.parametrize("params", LINEAR_CASES[:3])
def test_linear_dde_raw_and_fixed_n(params):
    """Unpolished eigenvalues of the discretisation and a fixed N."""
    want = _lambert_roots(params["a"], params["b"], params["T"])
    raw, info = rightmost_roots("linear_dde", params, k=6, polish=False, return_info=True)
    assert info.converged and not info.polished.any()
    # the raw selection accepts eigenvalues reproduced to 1e-7 by two successive N;
    # convergence is spectral, so the error is that of the coarser N or smaller
    _assert_same_set(raw, want[: len(raw)], 1e-7)
    fixed = rightmost_roots("linear_dde", params, k=6, N=60)
    _assert_same_set(fixed, want[: len(fixed)], POLISHED_RTOL)


# -- (b) Wright's equation: Hopf at a = pi/2 ----------------------------------------------------------

def test_wright_hopf_point():
    roots = rightmost_roots("wright", {"a": math.pi / 2}, k=2)
    assert len(roots) == 2
    np.testing.assert_allclose(roots, [0.5j * math.pi, -0.5j * math.pi], rtol=0, atol=1e-10)
    # lam + a e^{-lam} = 0 is linear_dde with b = 0, T = 1
    more = rightmost_roots("wright", {"a": math.pi / 2}, k=8)
    _assert_same_set(more, _lambert_roots(math.pi / 2, 0.0, 1.0)[: len(more)], POLISHED_RTOL)


@pytest.mark.parametrize("rel, expected", [(1 + 1e-3, 2), (1 + 1e-6, 2), (1.0, 0), (1 - 1e-6, 0),
                                           (1 - 1e-3, 0), (3.0, 2)])
def test_wright_count(rel, expected):
    # Re of the rightmost pair is ~ 0.5 (a - pi/2) near the Hopf point: 1e-6 relative in a
    # moves it by ~1e-6, far above the 1e-10 tolerance of count_unstable; exactly at
    # a = pi/2 the pair is on the axis (|Re| ~ 1e-17) and counts as stable.
    # For a = 3 (< 5 pi / 2, the second Hopf point) exactly one pair is unstable.
    assert count_unstable("wright", {"a": rel * math.pi / 2}) == expected


# -- (c) friction without delayed feedback: an ODE ------------------------------------------------

@pytest.mark.parametrize("sigma0", [1e3, 1e5])
@pytest.mark.parametrize("v_b", [0.2, 0.5, 1.0])
def test_friction_no_feedback_is_ode(sigma0, v_b):
    params = {"Kc": 0.0, "v_b": v_b, "sigma0": sigma0}
    A0, A, _ = _jacobians("friction_lugre", params)
    assert not A.any()                       # Kc = 0: the delayed Jacobian vanishes
    want = np.linalg.eigvals(A0)
    roots, info = rightmost_roots("friction_lugre", params, k=6, return_info=True)
    assert info.N == 0 and len(roots) == 3   # det Delta is a cubic: exactly 3 roots
    # polished eigenvalues agree with LAPACK's to its accuracy, eps * cond ~ 1e-12 for the
    # stiff sigma0 = 1e5 Jacobian (|A0| ~ 5e6); 1e-9 relative is the requirement
    _assert_same_set(roots, want, 1e-9)
    assert count_unstable("friction_lugre", params) == np.count_nonzero(want.real > 0)


# -- (d) friction with delayed feedback ----------------------------------------------------------------

@pytest.mark.parametrize("sigma0", [1e3, 1e5])
@pytest.mark.parametrize("v_b", [0.3, 0.5, 0.8])
def test_friction_feedback_residual(sigma0, v_b):
    params = {"Kc": 0.5, "T": 1.0, "v_b": v_b, "sigma0": sigma0}
    A0, A, taus = _jacobians("friction_lugre", params)
    roots, info = rightmost_roots("friction_lugre", params, k=6, return_info=True)
    assert info.converged and info.polished.all() and len(roots) >= 6
    for lam in roots:
        D = _delta(lam, A0, A, taus)
        # |det| against Hadamard's bound prod ||columns|| (the scale of det): an exact root
        # gives 0, rounding ~ n eps cond(D); measured <= 1e-15 for sigma0 up to 1e5
        assert abs(np.linalg.det(D)) <= 1e-11 * np.prod(np.linalg.norm(D, axis=0)), lam
        # and Delta(lam) is numerically singular
        s = np.linalg.svd(D, compute_uv=False)
        assert s[-1] <= 1e-11 * s[0], lam
    # the raw eigenvalues of the discretisation (balanced state space) are already accurate
    # for the stiff law: measured ~1e-12; without balancing 2e-8 at sigma0 = 1e5
    raw = rightmost_roots("friction_lugre", params, k=2, N=info.N, polish=False)
    np.testing.assert_allclose(raw, roots[:2], rtol=1e-9)


def test_friction_stability_change_by_bisection():
    base = {"Kc": 0.5, "T": 1.0}

    def re_rightmost(v_b: float) -> float:
        return float(rightmost_roots("friction_lugre", {**base, "v_b": v_b}, k=2)[0].real)

    # Re(rightmost) is ~ +0.005 at v_b = 0.45 and ~ -0.014 at v_b = 0.55 (P0 is v_b = 0.5)
    assert re_rightmost(0.45) > 0 > re_rightmost(0.55)
    v_c = brentq(re_rightmost, 0.45, 0.55, xtol=1e-12)
    crit = rightmost_roots("friction_lugre", {**base, "v_b": v_c}, k=2)
    assert abs(crit[0].real) < 1e-9 and crit[0].imag > 0.5      # a Hopf pair, omega ~ 1.04
    # dRe/dv_b ~ -0.16: 1e-3 away the pair is 1.6e-4 off the axis, far above the tolerance
    assert count_unstable("friction_lugre", {**base, "v_b": v_c - 1e-3}) == 2
    assert count_unstable("friction_lugre", {**base, "v_b": v_c + 1e-3}) == 0
    # the pair leaves the right half-plane as v_b grows; compare with a secant of the
    # bisection function (step 1e-4: O(h^2) curvature error ~1e-6 relative)
    speed = crossing_direction("friction_lugre", {**base, "v_b": v_c}, "v_b", crit[0].imag)
    secant = (re_rightmost(v_c + 1e-4) - re_rightmost(v_c - 1e-4)) / 2e-4
    assert speed < 0
    assert abs(speed - secant) <= 1e-4 * abs(secant)


def test_wright_crossing_direction():
    # lam + a e^{-lam T} = 0 differentiated at lam = i pi/2, a = pi/2, T = 1:
    # dlam/da = (pi/2 + i) / (1 + pi^2/4), dlam/dT = (pi^2/4)(1 - i pi/2) / (1 + pi^2/4)
    # central differences with h = 1e-6: error ~1e-10
    q = 1 + math.pi**2 / 4
    p = {"a": math.pi / 2}
    assert abs(crossing_direction("wright", p, "a", math.pi / 2) - math.pi / 2 / q) < 1e-8
    assert abs(crossing_direction("wright", p, "T", math.pi / 2) - math.pi**2 / 4 / q) < 1e-8
    with pytest.raises(ValueError, match="vary"):
        crossing_direction("wright", p, "nope", math.pi / 2)
    with pytest.raises(ValueError, match="omega"):
        crossing_direction("wright", p, "a", -1.0)
    with pytest.raises(ValueError, match="no characteristic root"):
        crossing_direction("wright", p, "a", 4.0)


def test_count_doubles_k():
    # Hopf points of Wright's equation at a = pi/2 + 2 pi j: a = 9 has two unstable pairs,
    # more than k = 2 asks for
    assert count_unstable("wright", {"a": 9.0}, k=2) == 4
    assert count_unstable("wright", {"a": 9.0}) == 4


@pytest.mark.parametrize("seed", range(3))
def test_generator_two_delays(seed):
    """y' = -a1 y(t - 1) - a2 y(t - tau2): the interpolated delay row (tau2 < tau_max)."""
    rng = np.random.default_rng(seed)
    a1, a2, tau2 = rng.uniform(0.3, 2.0), rng.uniform(0.3, 2.0), rng.uniform(0.2, 0.9)
    M = generator_matrix(np.zeros((1, 1)), np.array([[[-a1]], [[-a2]]]), np.array([1.0, tau2]), 60)
    ev = np.linalg.eigvals(M)
    ev = ev[np.argsort(-ev.real)][:6]
    for lam in ev:
        terms = np.array([lam, a1 * np.exp(-lam), a2 * np.exp(-lam * tau2)])
        # relative residual of the characteristic equation; spectral accuracy at N = 60
        # for |lam| <~ 20 gives ~1e-13 (measured), 1e-9 is a safe bound
        assert abs(terms.sum()) <= 1e-9 * np.abs(terms).sum(), lam


@pytest.mark.parametrize("omega", [0.5, 0.8, 1.2, 2.0])
def test_delayed_duffing_closed_form_hopf(omega):
    """At the closed-form Hopf point (k(omega), T(omega)) i omega is a characteristic root."""
    zeta = 0.05
    c = omega**2 - 1 - 2j * zeta * omega               # = k e^{-i omega T}
    params = {"zeta": zeta, "k": abs(c), "T": (-np.angle(c) % (2 * np.pi)) / omega}
    roots = rightmost_roots("delayed_duffing", params, k=4)
    assert np.min(np.abs(roots - 1j * omega)) <= POLISHED_RTOL * omega
    assert np.min(np.abs(roots + 1j * omega)) <= POLISHED_RTOL * omega


def test_automatic_n_rule():
    roots, info = rightmost_roots("friction_lugre", {"Kc": 0.5}, return_info=True)
    assert info.tried[0] == 20 and info.N == info.tried[-1] and info.converged
    assert np.all(info.residual < 1e-14)      # backward error of polished roots, ~eps
    # a fixed N at or above the selected one gives the same polished roots
    same = rightmost_roots("friction_lugre", {"Kc": 0.5}, N=2 * info.N)
    np.testing.assert_allclose(same, roots, rtol=1e-12)


# -- (e) growth rates from simulations -----------------------------------------------------------------

def _envelope_rate(model: str, params: dict, u0, comp: int, ref: float,
                   t_fit: tuple[float, float] = (10.0, 40.0)) -> float:
    """Exponential rate of the peaks of ``|y_comp(t) - ref|`` by a log-linear fit.

    For one mode ``C e^{s t} cos(w t + phi)`` the extrema are exactly ``pi / w`` apart
    and their log-moduli exactly linear in ``t`` with slope ``s``; faster-decaying modes
    are below 1e-9 relative after ``t = 10`` (next root at Re <= Re(rightmost) - 1.6).
    """
    r = codegen.integrate(model, params, (0.0, t_fit[1]), u0, dense_output=True, rtol=1e-10, atol=1e-14)
    assert r.success, r.message
    ts = np.arange(*t_fit, 0.01)
    y = np.abs(r.sol(ts)[comp] - ref)
    idx = np.flatnonzero((y[1:-1] > y[:-2]) & (y[1:-1] >= y[2:])) + 1
    tp, yp = [], []
    for i in idx:
        opt = minimize_scalar(lambda t: -abs(r.sol(t)[comp] - ref), bounds=(ts[i - 1], ts[i + 1]),
                              method="bounded", options={"xatol": 1e-12})
        tp.append(opt.x)
        yp.append(-opt.fun)
    assert len(tp) >= 8
    return float(np.polyfit(tp, np.log(yp), 1)[0])


# Measured relative errors of the fitted rate: <= 1e-8 (linear_dde), <= 3e-7 (wright,
# friction), limited by the integration error (rtol 1e-10 of |x*| ~ 0.3 against a 1e-6
# deviation for friction) and weak nonlinearity; 1e-3 is the requirement.
RATE_RTOL = 1e-3


@pytest.mark.parametrize("model, params, u0", [
    ("linear_dde", {"a": 1.0, "b": 0.0, "T": 1.0}, [1.0]),       # decays, Re = -0.318
    ("linear_dde", {"a": 2.0, "b": 0.5, "T": 1.5}, [1.0]),       # grows, Re = +0.451
    ("wright", {"a": 1.6}, [1e-6]),                              # just past Hopf, Re = +0.013
    ("wright", {"a": 1.5}, [1e-6]),                              # just before, Re = -0.033
])
def test_growth_rate_scalar(model, params, u0):
    lam = rightmost_roots(model, params, k=2)[0]
    rate = _envelope_rate(model, params, u0, 0, 0.0)
    assert abs(rate - lam.real) <= RATE_RTOL * abs(lam.real), (rate, lam)


@pytest.mark.parametrize("v_b", [0.4, 0.8])     # Re = +0.0091 (unstable), -0.0715 (stable)
def test_growth_rate_friction(v_b):
    params = {"Kc": 0.5, "T": 1.0, "v_b": v_b}
    lam = rightmost_roots("friction_lugre", params, k=2)[0]
    ue = equilibrium(get_model("friction_lugre"), params)
    # a 1e-6 displacement keeps the motion linear (quadratic terms ~1e-6 relative)
    rate = _envelope_rate("friction_lugre", params, ue + np.array([1e-6, 0.0, 0.0]), 0, ue[0])
    assert abs(rate - lam.real) <= RATE_RTOL * abs(lam.real), (rate, lam)


# -- (f) bad input -------------------------------------------------------------------------------------

@pytest.mark.parametrize("kwargs, match", [
    ({"k": 0}, "k must"),
    ({"k": -3}, "k must"),
    ({"k": 2.0}, "k must"),
    ({"k": True}, "k must"),
    ({"N": N_MIN - 1}, "N must"),
    ({"N": 30.0}, "N must"),
    ({"k": 20, "N": N_MIN}, "N=4"),
    ({"polish": "yes"}, "polish"),
    ({"params": {"nope": 1.0}}, "nope"),
    ({"params": {"a": math.nan}}, "parameter a"),
    ({"params": {"a": math.inf}}, "parameter a"),
    ({"params": {"T": 0.0}}, "delay T"),
    ({"params": [("a", 1.0)]}, "params"),
])
def test_bad_input(kwargs, match):
    kw = dict(kwargs)
    params = kw.pop("params", None)
    with pytest.raises(ValueError, match=match):
        rightmost_roots("wright", params, **kw)


def test_bad_input_generator():
    with pytest.raises(ValueError, match="taus"):
        generator_matrix(np.zeros((1, 1)), np.zeros((1, 1, 1)), np.array([0.0]), 10)
    with pytest.raises(ValueError, match="shape"):
        generator_matrix(np.zeros((2, 2)), np.zeros((1, 1, 1)), np.array([1.0]), 10)
    with pytest.raises(ValueError, match="N must"):
        generator_matrix(np.zeros((1, 1)), np.zeros((1, 1, 1)), np.array([1.0]), 2)


def test_bad_input_count_and_model():
    with pytest.raises(ValueError, match="tol"):
        count_unstable("wright", None, tol=-1.0)
    with pytest.raises(ValueError, match="tol"):
        count_unstable("wright", None, tol=math.nan)
    with pytest.raises(ValueError, match="v_b"):
        rightmost_roots("friction_lugre", {"v_b": -0.5})
    with pytest.raises(ValueError, match="unknown model"):
        rightmost_roots("no_such_model")
    with pytest.raises(ValueError, match="model must"):
        rightmost_roots(42)
