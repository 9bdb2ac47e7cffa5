"""Property tests of the symbolic linear analysis against independent numerics.

The committed formulas (equal to a fresh derivation, see test_formulas) are
evaluated numerically and compared with finite differences of the right-hand
side and numeric determinants.  Finite differences are central with step
``h = 1e-6 * max(1, |u|)``: truncation O(h^2 f''') and round-off O(eps |f|/h)
give ~1e-8 relative accuracy for these smooth (at a sliding equilibrium) rhs,
hence the 1e-6 relative tolerances.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
import sympy as sp
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from codegen.derive.linear import KIDX, LAM, OMEGA
from codegen.models import BUILTIN_MODELS, get_model

from .conftest import FRICTION_MODELS, formula, numeric, random_params

# the single-delay formulas below are written for a delay named T
SINGLE_T = [m for m in BUILTIN_MODELS if tuple(get_model(m).delays) == ("T",)]

SEEDS = st.integers(min_value=0, max_value=2**32 - 1)
FD_RTOL = 1e-6


def _rhs_fn(model: str):
    m = get_model(model)
    syms = list(m.state_symbols) + [s for d in m.delays for s in m.delayed_symbols(d)]
    fn = sp.lambdify([syms, list(m.param_symbols)], list(m.rhs), modules="numpy")
    return lambda u, ud, vals: np.array(fn(list(u) + list(ud), m.param_vector(vals)), float)


def _equilibrium(model: str, vals) -> np.ndarray:
    return np.real(numeric(model, "equilibrium")(vals)).ravel()


def _fd_jacobians(model: str, vals):
    m = get_model(model)
    f = _rhs_fn(model)
    ue = _equilibrium(model, vals)
    n = m.n
    J0 = np.zeros((n, n))
    J1 = np.zeros((n, n))
    for j in range(n):
        h = 1e-6 * max(1.0, abs(ue[j]))
        e = np.zeros(n)
        e[j] = h
        J0[:, j] = (f(ue + e, ue, vals) - f(ue - e, ue, vals)) / (2 * h)
        J1[:, j] = (f(ue, ue + e, vals) - f(ue, ue - e, vals)) / (2 * h)
    return J0, J1


@pytest.mark.parametrize("model", SINGLE_T)
@settings(max_examples=25, deadline=None)
@given(seed=SEEDS)
def test_equilibrium_zeroes_rhs(model, seed):
    vals = random_params(model, np.random.default_rng(seed))
    ue = _equilibrium(model, vals)
    res = _rhs_fn(model)(ue, ue, vals)
    assert np.all(np.abs(res) <= 1e-12 * (1 + np.abs(ue).max() * 1e3))


@pytest.mark.parametrize("model", SINGLE_T)
@settings(max_examples=25, deadline=None)
@given(seed=SEEDS)
def test_jacobians_match_finite_differences(model, seed):
    vals = random_params(model, np.random.default_rng(seed))
    J0, J1 = _fd_jacobians(model, vals)
    A0 = numeric(model, "jacobian_u")(vals)
    A1 = numeric(model, "jacobian_ud_T")(vals)
    scale = max(1.0, np.abs(A0).max())
    np.testing.assert_allclose(A0, J0, rtol=FD_RTOL, atol=FD_RTOL * scale)
    np.testing.assert_allclose(A1, J1, rtol=FD_RTOL, atol=FD_RTOL * scale)


@pytest.mark.parametrize("model", SINGLE_T)
@settings(max_examples=25, deadline=None)
@given(seed=SEEDS, re=st.floats(-2, 2), im=st.floats(-5, 5))
def test_char_function_is_det_of_numeric_char_matrix(model, seed, re, im):
    """D(lam) against det(lam I - J0 - J1 e^{-lam T}) built from finite differences."""
    vals = random_params(model, np.random.default_rng(seed))
    lam = complex(re, im)
    J0, J1 = _fd_jacobians(model, vals)
    n = J0.shape[0]
    Delta = lam * np.eye(n) - J0 - J1 * np.exp(-lam * vals["T"])
    det_num = np.linalg.det(Delta)
    D = numeric(model, "char_function", (LAM,))(vals, lam)
    # det is multilinear in the columns: the FD error per entry times the cofactors
    bound = np.abs(lam) * np.eye(n) + np.abs(J0) + np.abs(J1) * abs(np.exp(-lam * vals["T"]))
    cof = np.abs(np.linalg.det(bound))
    assert abs(D - det_num) <= 10 * FD_RTOL * cof


@pytest.mark.parametrize("model", SINGLE_T)
@settings(max_examples=25, deadline=None)
@given(seed=SEEDS, w=st.floats(0.01, 10))
def test_crossing_polynomial_is_modulus_difference(model, seed, w):
    vals = random_params(model, np.random.default_rng(seed))
    P = numeric(model, "char_P", (LAM,))(vals, 1j * w)
    Q = numeric(model, "char_Q_T", (LAM,))(vals, 1j * w)
    c = numeric(model, "crossing_polynomial", (OMEGA,))(vals, w)
    assert abs(c.real - (abs(P) ** 2 - abs(Q) ** 2)) <= 1e-10 * (abs(P) ** 2 + abs(Q) ** 2)


@functools.lru_cache(maxsize=None)
def _crossing_coeffs(model: str):
    m = get_model(model)
    # coefficients as expressions (domain EX): SymPy's default domain of rational functions in
    # every parameter expands the whole formula first (~100 s for friction_lugre_vdamp, not 1.5 s)
    cs = sp.Poly(formula(model, "crossing_polynomial"), OMEGA, domain=sp.EX).all_coeffs()
    return sp.lambdify([list(m.param_symbols)], cs, "numpy")


def _crossing_roots(model: str, vals) -> list[float]:
    """Positive roots omega of the crossing polynomial (numpy on its coefficients in omega)."""
    cs = np.asarray(_crossing_coeffs(model)(get_model(model).param_vector(vals)), float)
    roots = np.roots(cs)
    return sorted(r.real for r in roots if abs(r.imag) < 1e-9 * max(1, abs(r)) and r.real > 1e-9)


@functools.lru_cache(maxsize=None)
def _lambdified(model: str, name: str):
    m = get_model(model)
    return sp.lambdify([list(m.param_symbols), OMEGA, KIDX], formula(model, name), "numpy")


def crossing_params(model: str, rng: np.random.Generator) -> dict[str, float]:
    """``random_params`` where crossing frequencies exist: for the friction models a control
    gain 2 <= Kc <= 5 that beats the damping (with the generic +-40 % draw of ``Kc`` and
    ``sigma2`` only ~20 % of the draws cross) and an active but small ``sigma2``."""
    vals = random_params(model, rng)
    if model in FRICTION_MODELS:
        vals = dict(vals, sigma2=0.01 * rng.uniform(0.5, 1.5), Kc=rng.uniform(2.0, 5.0))
    return vals


@pytest.mark.parametrize("model", SINGLE_T)
@settings(max_examples=20, deadline=None)
@given(seed=SEEDS, k=st.integers(0, 3))
def test_delay_formula_gives_roots_on_the_imaginary_axis(model, seed, k):
    vals = crossing_params(model, np.random.default_rng(seed))
    m = get_model(model)
    Tf = _lambdified(model, "delay_formula")
    omegas = _crossing_roots(model, vals)
    assert omegas, "no crossing frequency: the case would test nothing"
    for w in omegas:
        T = float(np.mod(Tf(m.param_vector(vals), w, 0), 2 * np.pi / w)) + 2 * np.pi * k / w
        at = dict(vals, T=T)
        D = numeric(model, "char_function", (LAM,))(at, 1j * w)
        P = numeric(model, "char_P", (LAM,))(at, 1j * w)
        assert abs(D) <= 1e-8 * max(1.0, abs(P))


@pytest.mark.parametrize("model", FRICTION_MODELS)
@settings(max_examples=25, deadline=None)
@given(seed=SEEDS, w=st.floats(0.05, 5), k=st.integers(0, 4))
def test_closed_form_Kc_T_curves_are_hopf_points(model, seed, w, k):
    vals = random_params(model, np.random.default_rng(seed))
    m = get_model(model)
    curve = _lambdified(model, "hopf_Kc_T")
    Kc, T = np.asarray(curve(m.param_vector(vals), w, 0), float).ravel()
    T = float(np.mod(T, 2 * np.pi / w)) + 2 * np.pi * k / w
    assume(np.isfinite(Kc) and T > 0)   # ~10 % of the frequencies have no curve point
    at = m.resolve(dict(vals, Kc=Kc, T=T), scope="equilibrium")
    D = numeric(model, "char_function", (LAM,))(at, 1j * w)
    P0 = numeric(model, "char_P", (LAM,))(dict(at, Kc=0.0), 1j * w)
    assert abs(D) <= 1e-8 * max(1.0, abs(P0), abs(Kc) * abs(P0))


def test_wright_characteristic_equation_is_exact():
    a, T = get_model("wright").param("a"), get_model("wright").param("T")
    assert sp.simplify(formula("wright", "char_function") - (LAM + a * sp.exp(-LAM * T))) == 0


def test_delayed_duffing_characteristic_equation_is_exact():
    m = get_model("delayed_duffing")
    zeta, k, T = m.param("zeta"), m.param("k"), m.param("T")
    expected = LAM**2 + 2 * zeta * LAM + 1 + k * sp.exp(-LAM * T)
    assert sp.expand(formula("delayed_duffing", "char_function") - expected) == 0


@pytest.mark.parametrize("model", ["friction_lugre", "friction_lugre_vdamp"])
@pytest.mark.parametrize("lam", [0.3 + 1.1j, -0.2 + 2.5j, 0.05 + 0.7j])
def test_lugre_tends_to_static_stribeck(model, lam):
    """D_LuGre(lam) / (lam + sigma0 v_b / g(v_b)) -> D_Stribeck(lam) as sigma0 -> inf (error O(1/sigma0)).

    The bristle state adds the fast factor lam + sigma0 v_b/g(v_b); the rest
    tends to the static law's characteristic function.
    """
    vals = get_model(model).resolve({"Kc": 0.4, "T": 1.3, "v_b": 0.45}, scope="equilibrium")
    sv = get_model("friction_stribeck").resolve(
        {k: v for k, v in vals.items() if k in get_model("friction_stribeck").param_names},
        scope="equilibrium")
    D_s = numeric("friction_stribeck", "char_function", (LAM,))(sv, lam)
    g = vals["mu_k"] + (vals["mu_s"] - vals["mu_k"]) * np.exp(-(vals["v_b"] / vals["v_s"]) ** 2)
    errs = []
    for s0 in (1e4, 1e5, 1e6):
        at = dict(vals, sigma0=s0)
        D_l = numeric(model, "char_function", (LAM,))(at, lam)
        errs.append(abs(D_l / (lam + s0 * vals["v_b"] / g) - D_s) / abs(D_s))
    assert errs[2] < 1e-3
    for a, b in zip(errs, errs[1:]):
        assert 0.05 < b / a < 0.2  # first order in 1/sigma0
