"""The compiled integration core through the Python driver, parametrised over methods."""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
import sympy as sp

import codegen
from codegen.build.extension import extension_for_model
from codegen.models import BUILTIN_MODELS, get_model
from codegen.simulate.equilibrium import equilibrium
from codegen.simulate.reference import reference_kernels

METHODS = ["dopri5", "rodas4"]
ORDER = {"dopri5": 5, "rodas4": 4}


def exact_linear(t: np.ndarray) -> np.ndarray:
    """y' = -y(t-1), y = 1 for t <= 0: on [m-1, m], y = sum_{k<=m} (-1)^k (t-k+1)^k / k!."""
    t = np.atleast_1d(t)
    out = np.empty_like(t)
    for i, ti in enumerate(t):
        m = max(1, math.ceil(ti))
        out[i] = sum((-1) ** k * (ti - k + 1) ** k / math.factorial(k) for k in range(m + 1))
    return out


@pytest.mark.parametrize("method", METHODS)
def test_linear_dde_matches_exact_piecewise_polynomial(method):
    te = np.linspace(0, 5, 101)
    r = codegen.integrate("linear_dde", None, (0, 5), [1.0], method=method, rtol=1e-9, atol=1e-12,
                          t_eval=te, dense_output=True)
    assert r.success, r.message
    err = np.abs(r.y[0] - exact_linear(te)).max()
    # global error of a tolerance-controlled method: a small multiple of rtol
    assert err < 1e-7
    # breakpoints 1..5 are step ends: the dense output is as accurate as the steps there
    assert np.abs(r.sol(np.arange(6.0)) - exact_linear(np.arange(6.0))).max() < 1e-7


def _cos_history_exact():
    """Exact solution of y' = -y(t-1), y = cos t (t <= 0), by the method of steps (SymPy)."""
    t = sp.Symbol("t")
    pieces = [sp.cos(t)]
    for m in range(1, 6):
        prev = pieces[-1]
        start = prev.subs(t, m - 1)
        s = sp.Symbol("s")
        pieces.append(sp.simplify(start - sp.integrate(prev.subs(t, s - 1), (s, m - 1, t))))
    return float(pieces[5].subs(t, 5))


@pytest.mark.parametrize("method", METHODS)
def test_observed_order_equals_nominal_order(method):
    """Fixed steps h = 2^-k (landing on the breakpoints), smooth history cos t.

    Errors at t = 5 for four halvings; the log2 ratio of successive errors
    must be within 0.35 of the nominal order (asymptotic regime, checked by
    the last two ratios).
    """
    exact = _cos_history_exact()
    errs = []
    for k in range(2, 7):
        h = 2.0 ** -k
        r = codegen.integrate("linear_dde", None, (0, 5), np.cos, method=method, rtol=1e10, atol=1e10,
                              first_step=h, max_step=h, t_eval=[5.0])
        assert r.success and r.nreject == 0
        errs.append(abs(r.y[0, -1] - exact))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert abs(orders[-1] - ORDER[method]) < 0.35 and abs(orders[-2] - ORDER[method]) < 0.5, orders


def _stick_slip():
    m = get_model("friction_lugre")
    vals = m.resolve({"v_b": 0.76})
    u0 = equilibrium(m, vals) + np.array([1.0, 0.0, 0.0])
    return m, vals, u0


def test_equilibrium_newton_matches_closed_form():
    from codegen.derive.linear import derive_equilibrium
    for name in ("friction_lugre", "friction_lugre_vdamp", "friction_stribeck", "delayed_duffing"):
        m = get_model(name)
        vals = m.resolve({"v_b": 0.6} if "v_b" in m.param_names else {}, scope="equilibrium")
        np.testing.assert_allclose(equilibrium(m, vals), derive_equilibrium(m).evaluate(m, vals),
                                   rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("method", METHODS)
def test_flagship_uncontrolled_matches_scipy_radau(method):
    """Kc = 0 is an ODE: against solve_ivp(Radau) on the hand-written NumPy model
    (``benchmarks/peers.py``, not our SymPy rhs) over 5 periods of stick-slip.

    Convergence study (measured, t in [0, 30]): at rtol 1e-10 the gap is 1.8e-9 (dopri5)
    and 2.8e-10 (rodas4), the global errors of the solvers at that tolerance (each against
    its own rtol 1e-12 run: Radau 2.8e-10, dopri5 1.8e-9, rodas4 1.1e-10); at rtol 1e-12
    the gap falls to 2.4e-11 and 1e-12.  Asserted: < 5e-9 at rtol 1e-10, and our own
    rtol 1e-8 run within 1e-6 of it (measured 1.6e-7 and 2.9e-8).
    """
    from peers import numpy_friction_rhs
    from scipy.integrate import solve_ivp
    m, vals, u0 = _stick_slip()

    def rhs(t, u):
        return numpy_friction_rhs("lugre", vals, u, u)

    def jac(t, u):   # forward differences: the Jacobian only steers Radau's Newton iteration
        f0, J = rhs(t, u), np.empty((3, 3))
        for j in range(3):
            e = np.zeros(3)
            e[j] = 1e-7 * max(1.0, abs(u[j]))
            J[:, j] = (rhs(t, u + e) - f0) / e[j]
        return J

    te = np.linspace(0, 30, 301)
    sp_sol = solve_ivp(rhs, (0, 30), u0, method="Radau", rtol=1e-10, atol=1e-12, t_eval=te, jac=jac)
    ours = codegen.integrate(m, vals, (0, 30), u0, method=method, rtol=1e-10, atol=1e-12, t_eval=te)
    loose = codegen.integrate(m, vals, (0, 30), u0, method=method, rtol=1e-8, atol=1e-10, t_eval=te)
    assert ours.success and sp_sol.success
    assert ours.y[1].max() > vals["v_b"], "stick-slip: v_r changes sign"
    assert np.abs(ours.y[:2] - loose.y[:2]).max() < 1e-6
    assert np.abs(ours.y[:2] - sp_sol.y[:2]).max() < 5e-9


# JiTCDDE (delayed control, every friction law): tests/test_peers.py


@pytest.mark.parametrize("model", BUILTIN_MODELS)
@pytest.mark.parametrize("role", ["rhs", "jac_u", "jac_ud"])
def test_compiled_kernels_match_numpy_reference(model, role):
    m = get_model(model)
    ext = extension_for_model(m.name)
    ref = reference_kernels(m)[role]
    rng = np.random.default_rng(20261212)
    defaults = np.array(m.param_vector(m.defaults))
    for _ in range(50):
        u = rng.normal(size=m.n)
        ud = rng.normal(size=m.n * len(m.delays))
        p = defaults * rng.uniform(0.5, 1.5, size=len(defaults))
        t = float(rng.uniform(0, 10))
        got = np.frombuffer(ext.kernel(m.name, role, t, u, ud, p), dtype=float)
        want = ref(t, u, ud, p)
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * max(1, np.abs(want).max()))


@pytest.mark.parametrize("method", METHODS)
def test_history_memory_is_bounded_over_a_long_run(method):
    r = codegen.integrate("wright", {"a": 1.0}, (0, 1e6), [0.5], method=method, t_eval=[1e6])
    assert r.success, r.message
    assert r.hist_peak < 100
    assert abs(r.y[0, -1]) < 1e-6  # a = 1 < pi/2: the equilibrium is stable


@pytest.mark.parametrize("method", METHODS)
def test_history_forms_agree(method):
    """Constant, sampled (with and without slopes) and callable histories of the same function."""
    ts = np.linspace(-1.0, 0.0, 201)
    runs = {
        "callable": codegen.integrate("linear_dde", None, (0, 4), np.cos, method=method, rtol=1e-10,
                                      atol=1e-12, t_eval=[4.0]),
        "samples+slopes": codegen.integrate("linear_dde", None, (0, 4),
                                            (ts, np.cos(ts)[None, :], -np.sin(ts)[None, :]),
                                            method=method, rtol=1e-10, atol=1e-12, t_eval=[4.0]),
        "samples": codegen.integrate("linear_dde", None, (0, 4), (ts, np.cos(ts)[None, :]),
                                     method=method, rtol=1e-10, atol=1e-12, t_eval=[4.0]),
    }
    base = runs["callable"].y[0, 0]
    assert abs(runs["samples+slopes"].y[0, 0] - base) < 1e-9  # Hermite error O(h^4) ~ 1e-10
    assert abs(runs["samples"].y[0, 0] - base) < 1e-6      # estimated slopes: O(h^2)
    c = codegen.integrate("linear_dde", None, (0, 4), [1.0], method=method, t_eval=[4.0])
    s = codegen.integrate("linear_dde", None, (0, 4), (ts, np.ones((1, len(ts)))), method=method,
                          t_eval=[4.0])
    assert abs(c.y[0, 0] - s.y[0, 0]) < 1e-14  # same function, round-off only


@pytest.mark.parametrize("method", METHODS)
def test_threads_give_identical_results(method):
    m, vals, u0 = _stick_slip()
    cases = [dict(vals, v_b=v) for v in (0.5, 0.6, 0.7, 0.76)]
    serial = [codegen.integrate(m, c, (0, 200), u0, method=method, t_eval=[200.0]).y_final for c in cases]
    with ThreadPoolExecutor(max_workers=4) as ex:
        par = list(ex.map(lambda c: codegen.integrate(m, c, (0, 200), u0, method=method,
                                                      t_eval=[200.0]).y_final, cases))
    for a, b in zip(serial, par):
        assert np.array_equal(a, b)


def test_stiff_method_is_default_for_the_flagship():
    m, vals, u0 = _stick_slip()
    assert codegen.integrate(m, vals, (0, 1), u0).method == "rodas4"
    assert codegen.integrate("wright", None, (0, 1), [0.1]).method == "dopri5"


def test_failure_keeps_partial_solution():
    r = codegen.integrate("linear_dde", None, (0, 100), [1.0], max_steps=5)
    assert r.status == -1 and not r.success and r.status_name == "max_steps"
    assert len(r.t) >= 2 and r.t_final < 100 and r.t[-1] == r.t_final
    # softening Duffing blows up in finite time: the step size collapses
    blow = codegen.integrate("delayed_duffing", {"gamma": -1.0, "k": 0.0}, (0, 50), [3.0, 0.0],
                             method="dopri5")
    assert blow.status < 0 and 0 < blow.t_final < 50
    assert np.all(np.isfinite(blow.y))
    assert "t=" in blow.message


@pytest.mark.parametrize("kwargs, match", [
    (dict(t_span=(0, 0)), "t1 > t0"),
    (dict(t_span=(5, 1)), "t1 > t0"),
    (dict(t_span=(0, np.inf)), "t_span must be finite"),
    (dict(t_span=(0, 1, 2)), "t_span must be"),
    (dict(rtol=0), "rtol must be > 0"),
    (dict(rtol=-1e-3), "rtol must be > 0"),
    (dict(atol=0.0), "atol must be > 0"),
    (dict(atol=[1e-9, 1e-9]), "atol must have shape"),
    (dict(max_step=0), "max_step must be > 0"),
    (dict(first_step=-1), "first_step must be > 0"),
    (dict(method="euler"), "method must be one of"),
    (dict(history=[np.nan]), "history must be finite"),
    (dict(history=[1.0, 2.0]), "history must be a state vector of shape"),
    (dict(history=None), "history must be given"),
    (dict(history=(np.array([0.0, -1.0]), np.ones((1, 2)))), "strictly increasing"),
    (dict(history=(np.array([-0.5, 0.0]), np.ones((1, 2)))), "must cover"),
    (dict(history=lambda t: [1.0, 2.0]), "history\\(t0\\) must return 1 values"),
    (dict(t_eval=[2.0, 1.0]), "t_eval must be strictly increasing"),
    (dict(t_eval=[20.0]), "t_eval must lie in t_span"),
    (dict(params={"a": np.inf}), "parameter a must be finite"),
    (dict(params={"q": 1.0}), "unknown parameter 'q'"),
    (dict(params={"T": -1.0}), "delay T must be > 0, got -1"),
    (dict(max_steps=0), "max_steps must be a positive integer"),
])
def test_bad_input_raises_value_error_naming_the_argument(kwargs, match):
    args = dict(params=None, t_span=(0, 10), history=[1.0])
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        codegen.integrate("linear_dde", args.pop("params"), args.pop("t_span"), args.pop("history"), **args)


def test_unknown_model():
    with pytest.raises(ValueError, match="unknown model"):
        codegen.integrate("nope", None, (0, 1), [1.0])


def test_history_callback_exception_propagates_as_itself():
    def bad(t):
        if t < -0.5:
            raise RuntimeError("boom")
        return [1.0]
    with pytest.raises(RuntimeError, match="boom"):
        codegen.integrate("linear_dde", None, (0, 3), bad, method="dopri5")


# -- honest stiff accuracy ------------------------------------------------------------------

def _stiff_stick_slip(sigma0: float, v_b: float = 0.76):
    m = codegen.get_model("friction_lugre")
    pars = {"v_b": v_b, "sigma0": sigma0, "sigma1": math.sqrt(sigma0)}
    ue = codegen.equilibrium(m, pars)
    return m, pars, ue, ue + np.array([1.0, 0.0, 0.0])


def test_default_atol_follows_each_state_scale():
    """Old default atol = 1e-9 for every state: at sigma0 = 1e8 (z ~ 2.6e-9) z had no error control."""
    m, pars, ue, u0 = _stiff_stick_slip(1e8)
    r = codegen.integrate(m, pars, (0, 0.5), u0, t_eval=[0.5])
    scaled = 1e-3 * 1e-6 * np.array([ue[0], 1.0, ue[2]])
    fixed = codegen.integrate(m, pars, (0, 0.5), u0, t_eval=[0.5], atol=scaled)
    assert np.array_equal(r.y, fixed.y) and r.nsteps == fixed.nsteps


@pytest.mark.parametrize("sigma0", [1e5, 1e8, 1e10])
@pytest.mark.parametrize("rtol", [1e-5, 1e-6])
def test_default_tolerances_converge_for_stiff_lugre(sigma0, rtol):
    """x(20) of a stick-slip run against a reference at rtol = 1e-11.

    The stated accuracy: the global error is within 10 rtol (a tolerance-proportional
    method gives an error of order rtol; the factor 10 allows the error growth over a
    few stick-slip cycles).  Before the break-away check of rodas4 (a real eigenvalue
    of J crossing 1/(h gamma) over a step rejects it), a step passed over the end of a
    stick phase at sigma0 = 1e8: 7.5e-5 relative at rtol = 1e-6 and 6.9e-2 at 1e-5,
    0.960 against 0.68077 at sigma0 = 1e12.  Measured now: 2.8e-6 and 3.4e-7 at
    sigma0 = 1e8, 6.5e-7 at 1e10 and 6.3e-7 at 1e12 (rtol 1e-6), in as many steps.
    """
    m, pars, ue, u0 = _stiff_stick_slip(sigma0)
    sc = np.where(np.abs(ue) > 0, np.abs(ue), 1.0)
    ref = codegen.integrate(m, pars, (0, 20), u0, rtol=1e-11, atol=1e-14 * sc, t_eval=[20.0],
                            max_steps=10**8, check_accuracy=False).y[0, -1]
    r = codegen.integrate(m, pars, (0, 20), u0, t_eval=[20.0], rtol=rtol)   # the other defaults
    assert r.status == 0, r.message
    assert abs(r.y[0, -1] - ref) / abs(ref) < 10 * rtol


def test_accuracy_check_flags_a_run_that_misses():
    """Mackey-Glass is chaotic: over 200 time units at rtol 1e-4 the error grows past
    10 tolerances (measured: 1.5e-3 absolute against a run at rtol 1e-11)."""
    r = codegen.integrate("mackey_glass", {}, (0, 200), np.array([0.5]), rtol=1e-4, t_eval=[200.0],
                          check_accuracy=True)
    assert r.status == 1 and r.status_name == "accuracy_not_met" and "lower rtol" in r.message
    assert not r.success
    off = codegen.integrate("mackey_glass", {}, (0, 200), np.array([0.5]), rtol=1e-4, t_eval=[200.0])
    assert off.status == 0 and off.y[0, -1] == r.y[0, -1]   # the same run, unchecked (not stiff)


def _stiffness_args(m, pars, u0):
    from codegen.build.extension import extension_for_model

    p = np.ascontiguousarray(m.param_vector(m.resolve(pars)), dtype=float)
    return extension_for_model(m), m.name, p, np.ascontiguousarray(u0, float), len(m.delays), m.n


def test_auto_accuracy_check_only_for_very_stiff_runs():
    """P0 (sigma0 = 1e3) and sigma0 = 1e5 are not checked by default (the cost stays one run);
    sigma0 = 1e8 is, and passes."""
    from codegen.simulate.integrate import CHECK_STIFFNESS, stiffness_ratio
    for sigma0 in (1e3, 1e5, 1e8):
        m, pars, _, u0 = _stiff_stick_slip(sigma0)
        auto = codegen.integrate(m, pars, (0, 5), u0, t_eval=[5.0])
        off = codegen.integrate(m, pars, (0, 5), u0, t_eval=[5.0], check_accuracy=False)
        assert auto.status == 0 and off.status == 0 and auto.y[0, -1] == off.y[0, -1]
        checked = codegen.integrate(m, pars, (0, 5), u0, t_eval=[5.0], check_accuracy=True)
        assert checked.status == 0
        # the check's second run is not counted in nfev; it shows in the time only, so compare
        # with what the stiffness rule says
        assert (sigma0 > 1e6) == (stiffness_ratio(*_stiffness_args(m, pars, u0)) > CHECK_STIFFNESS)
    with pytest.raises(ValueError, match="check_accuracy"):
        codegen.integrate(m, pars, (0, 5), u0, check_accuracy="yes")
