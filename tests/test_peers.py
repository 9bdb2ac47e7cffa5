"""The model itself against references written by hand from SPEC section 1.

Every other check of the kernels starts from the package's own SymPy right-hand
side; these do not.  ``benchmarks/peers.py`` writes each friction law by hand in
plain NumPy (right-hand side, sliding equilibrium, characteristic function
linearised by hand) and for JiTCDDE.  Parameters are chosen so that every term
of the model is active: ``sigma2 != 0``, ``Kc != 0``, and for ``lugre_vdamp``
``v_b`` and the states near ``v_d`` (the micro-damping ``sigma1 exp(-(v_r/v_d)^2)``
neither 0 nor ``sigma1``), with ``v_r`` of both signs in the kernel checks.
"""

from __future__ import annotations

import numpy as np
import peers  # noqa: E402  (benchmarks/ is on sys.path: tests/conftest.py)
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import codegen
from codegen.build.extension import load_extension
from codegen.derive.linear import LAM
from codegen.models import get_model

from .conftest import numeric

LAWS = peers.LAWS
EXT = load_extension()
SEEDS = st.integers(min_value=0, max_value=2**32 - 1)


def active_params(law: str, rng: np.random.Generator) -> dict[str, float]:
    """Random valid parameters with every term of the model non-zero."""
    m = get_model(f"friction_{law}")
    vals = {k: v * rng.uniform(0.7, 1.3) for k, v in m.defaults.items() if v != 0}
    vals["mu_s"] = vals["mu_k"] * rng.uniform(1.2, 2.0)
    vals["sigma2"] = rng.uniform(0.05, 0.5)
    vals["Kc"] = rng.uniform(0.2, 2.0)
    vals["T"] = rng.uniform(0.3, 3.0)
    vals["v_b"] = rng.uniform(0.05, 0.3) if law == "lugre_vdamp" else rng.uniform(0.05, 1.5)
    return m.resolve(vals, scope="equilibrium")


def _char_scale(law: str, vals, lam: complex) -> float:
    """Size of the terms summed in D(lam): the round-off of a correct evaluation is eps times this."""
    s0, s1 = vals.get("sigma0", 0.0), vals.get("sigma1", 0.0)
    a = s0 * vals["v_b"] / vals["mu_k"]
    return (abs(lam) + a + 1) * (abs(lam) ** 2 + 1 + vals["Kc"] * (1 + abs(np.exp(-lam * vals["T"])))) \
        + (s0 + s1 + 1) * (abs(lam) + 1) ** 2


@pytest.mark.parametrize("law", LAWS)
def test_rhs_kernel_is_the_hand_written_model(law):
    """The compiled right-hand side at random states (v_r of both signs) and active parameters.

    Round-off only: the terms are at most ~sigma0 |z| N ~ 1e4 in size, so 1e-11 of
    the largest term bounds a correct evaluation; a 3 % change in any coefficient
    (or sigma2 v_b for sigma2 v_r) moves the result by orders of magnitude more.
    """
    m = get_model(f"friction_{law}")
    rng = np.random.default_rng(16)
    for _ in range(40):
        vals = active_params(law, rng)
        p = np.array(m.param_vector(vals))
        u = rng.normal(size=m.n) * [1.0, 2 * vals["v_b"], 1e-3][:m.n]
        ud = rng.normal(size=m.n)
        got = np.frombuffer(EXT.kernel(m.name, "rhs", 0.0, u, ud, p), dtype=float)
        want = peers.numpy_friction_rhs(law, vals, u, ud)
        scale = 1 + np.abs(want).max() + vals.get("sigma0", 0.0) * np.abs(u[2:]).sum() * (1 + vals["Kc"])
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-11 * scale)


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("role", ["jac_u", "jac_ud"])
def test_jacobian_kernels_are_derivatives_of_the_hand_written_model(law, role):
    """Central differences of the hand-written rhs, step 1e-6 (away from v_r = 0, where
    |v_r| and sign(v_r) kink): truncation h^2 f''' and round-off eps |f| / h give ~1e-8."""
    m = get_model(f"friction_{law}")
    rng = np.random.default_rng(17)
    for _ in range(10):
        vals = active_params(law, rng)
        p = np.array(m.param_vector(vals))
        u = np.array([rng.normal(), vals["v_b"] * rng.uniform(-0.5, 0.5), 1e-4 * rng.normal()][:m.n])
        ud = rng.normal(size=m.n)
        got = np.frombuffer(EXT.kernel(m.name, role, 0.0, u, ud, p), dtype=float).reshape(m.n, m.n)
        want = np.zeros((m.n, m.n))
        for j in range(m.n):
            h = 1e-6 * (vals["v_b"] if j == 1 else 1e-3 if j == 2 else 1.0)
            e = np.zeros(m.n)
            e[j] = h
            if role == "jac_u":
                fp, fm = (peers.numpy_friction_rhs(law, vals, u + s * e, ud) for s in (1, -1))
            else:
                fp, fm = (peers.numpy_friction_rhs(law, vals, u, ud + s * e) for s in (1, -1))
            want[:, j] = (fp - fm) / (2 * h)
        np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-6 * max(1.0, np.abs(want).max()))


@pytest.mark.parametrize("law", LAWS)
def test_equilibrium_is_the_hand_written_one(law):
    """Newton on the kernels and the committed closed form against x* = N0 (g + sigma2 v_b), z* = g/sigma0."""
    m = get_model(f"friction_{law}")
    rng = np.random.default_rng(18)
    for _ in range(10):
        vals = active_params(law, rng)
        want = peers.friction_equilibrium(law, vals)
        np.testing.assert_allclose(codegen.equilibrium(m, vals), want, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(np.real(numeric(m.name, "equilibrium")(vals)).ravel(), want,
                                   rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("law", LAWS)
@settings(max_examples=30, deadline=None)
@given(seed=SEEDS, re=st.floats(-3, 3), im=st.floats(-6, 6))
def test_characteristic_function_is_the_hand_linearised_one(law, seed, re, im):
    """D(lam) at random lam: the compiled char_eval, the committed formula and P + Q e^{-lam T}
    against ``peers.friction_char`` (linearised by hand); round-off only (1e-12 of the terms).

    dD/dlam and p dD/dp (every parameter) against central differences of the hand-written
    D, relative step 1e-6: truncation O(h^2) and round-off O(eps/h) give ~1e-10 of the terms
    (at most 8e-10 measured over 200 random cases per law): asserted to 1e-8.
    """
    lam = complex(re, im)
    vals = active_params(law, np.random.default_rng(seed))
    m = get_model(f"friction_{law}")
    p = np.array(m.param_vector(vals))
    want = peers.friction_char(law, vals, lam)
    scale = _char_scale(law, vals, lam)
    D, Dl, Dp = EXT.char_eval(m.name, p, lam, True)
    assert abs(D - want) <= 1e-12 * scale
    committed = numeric(m.name, "char_function", (LAM,))(vals, lam)
    assert abs(committed - want) <= 1e-12 * scale
    P = numeric(m.name, "char_P", (LAM,))(vals, lam)
    Q = numeric(m.name, "char_Q_T", (LAM,))(vals, lam)
    assert abs(P + Q * np.exp(-lam * vals["T"]) - want) <= 1e-12 * scale
    h = 1e-6 * max(1.0, abs(lam))
    dl = (peers.friction_char(law, vals, lam + h) - peers.friction_char(law, vals, lam - h)) / (2 * h)
    assert abs(Dl - dl) <= 1e-8 * scale
    for k, name in enumerate(m.param_names):
        hk = 1e-6 * max(abs(vals[name]), 1e-3)
        dp = (peers.friction_char(law, dict(vals, **{name: vals[name] + hk}), lam)
              - peers.friction_char(law, dict(vals, **{name: vals[name] - hk}), lam)) / (2 * hk)
        assert abs(Dp[k] - dp) * max(abs(vals[name]), 1e-3) <= 1e-8 * scale, name


# JiTCDDE: stick-slip for LuGre (v_r changes sign), a smooth transient for the static law
JITCDDE_CASES = {"lugre": ({"sigma2": 0.1, "Kc": 0.5, "T": 1.0, "v_b": 0.3}, 0.5),
                 "lugre_vdamp": ({"sigma2": 0.1, "Kc": 0.5, "T": 1.0, "v_b": 0.3}, 0.5),
                 "stribeck": ({"sigma2": 0.1, "Kc": 0.5, "T": 1.0, "v_b": 0.5}, 0.05)}


@pytest.fixture(scope="module")
def jitcdde_runs(tmp_path_factory):
    """JiTCDDE solutions of every law at rtol 1e-10 and 1e-12 (one compile per law)."""
    import os

    jitcdde = pytest.importorskip("jitcdde")
    te = np.linspace(1.0, 40.0, 391)
    out = {}
    cwd = os.getcwd()
    os.chdir(tmp_path_factory.mktemp("jitcdde"))   # JiTCDDE compiles in the working directory
    try:
        for law, (pv, amp) in JITCDDE_CASES.items():
            vals = get_model(f"friction_{law}").resolve(pv)
            u0 = peers.friction_equilibrium(law, vals)
            u0[0] += amp
            rhs, _ = peers.jitcdde_friction_rhs(vals, law=law)
            dde = jitcdde.jitcdde(rhs, max_delay=vals["T"], verbose=False)
            dde.compile_C(simplify=False, do_cse=False, verbose=False)
            for rtol in (1e-10, 1e-12):
                dde.purge_past()
                dde.constant_past(u0, time=0.0)
                dde.set_integration_parameters(rtol=rtol, atol=1e-2 * rtol, first_step=1e-4, max_step=0.01)
                dde.adjust_diff()
                out[law, rtol] = (vals, u0, te, np.array([dde.integrate(t) for t in te]).T)
    finally:
        os.chdir(cwd)
    return out


@pytest.mark.parametrize("method", ["rodas4", "dopri5"])
@pytest.mark.parametrize("law", LAWS)
def test_every_law_matches_jitcdde(law, method, jitcdde_runs):
    """Every term active, delayed control on: against JiTCDDE over ~6 periods, t in [1, 40].

    Convergence study (measured): at rtol 1e-10 the gap is 1.2e-10 to 2.2e-9, and equals the
    global error of the two solvers (each against its own rtol 1e-12 run: JiTCDDE 1.4e-10 to
    3.5e-10, ours up to 2.3e-9 for dopri5 on lugre_vdamp); at rtol 1e-12 it falls to
    1.2e-12 to 9.6e-12.  So the gap is discretisation error and shrinks with the tolerance:
    asserted as < 5e-9 at 1e-10, < 5e-11 at 1e-12 (JiTCDDE's adjust_diff smooths the initial
    kink over a short interval: compare after t = 1).  A delay 1e-4 off moves the solution
    by 2.6e-6 (static law) to 2.2e-5 (LuGre).
    """
    m = get_model(f"friction_{law}")
    gaps = []
    for rtol in (1e-10, 1e-12):
        vals, u0, te, jy = jitcdde_runs[law, rtol]
        ours = codegen.integrate(m, vals, (0, 40), u0, method=method, rtol=rtol, atol=1e-2 * rtol, t_eval=te)
        assert ours.success, ours.message
        gaps.append(np.abs(ours.y[:2] - jy[:2]).max())
    if law != "stribeck":
        assert ours.y[1].max() > vals["v_b"], "stick-slip: v_r changes sign"
    assert gaps[0] < 5e-9 and gaps[1] < 5e-11, gaps
