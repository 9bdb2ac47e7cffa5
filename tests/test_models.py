"""Model abstraction, friction laws, dimensional conversion and bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

from codegen.derive.linear import derive_equilibrium
from codegen.model import DDEModel, Param, delayed_symbol, param_symbol, state_symbol
from codegen.models import (
    FRICTION_LAWS,
    FrictionLaw,
    dimensionalize,
    friction_oscillator,
    get_model,
    nondimensionalize,
)

from .conftest import FRICTION_MODELS

P0 = dict(xi=0.05, N0=1.0, mu_s=0.4, mu_k=0.25, v_s=0.5, sigma0=1000.0, sigma1=31.6, sigma2=0.0,
          v_b=0.5, Kc=0.0, T=1.0)


def test_flagship_has_spec_states_params_and_P0():
    m = friction_oscillator()
    assert m.name == "friction_lugre"
    assert m.states == ("x", "v", "z")
    assert m.delays == ("T",)
    assert m.defaults == P0
    assert friction_oscillator("lugre_vdamp").defaults["v_d"] == 0.1
    assert friction_oscillator("stribeck").states == ("x", "v")


@pytest.mark.parametrize("law", sorted(FRICTION_LAWS))
def test_flagship_equilibrium_is_the_spec_closed_form(law):
    """x* = N0 (g(v_b) + sigma2 v_b), v* = 0, z* = g(v_b)/sigma0 (SPEC section 1)."""
    m = friction_oscillator(law)
    vals = m.resolve({"v_b": 0.37, "sigma2": 0.02}, scope="equilibrium")
    ue = derive_equilibrium(m).evaluate(m, vals)
    g = vals["mu_k"] + (vals["mu_s"] - vals["mu_k"]) * math.exp(-(0.37 / vals["v_s"]) ** 2)
    expected = [vals["N0"] * (g + 0.02 * 0.37), 0.0] + ([g / vals["sigma0"]] if m.n == 3 else [])
    np.testing.assert_allclose(ue, expected, rtol=1e-14, atol=1e-15)


def test_user_friction_law_in_a_few_lines():
    """A Dahl-like law with one state, built from functions, goes through the pipeline."""
    from codegen.models.friction import stribeck_curve
    s0 = param_symbol("sigma0")
    law = FrictionLaw(
        name="dahl", states=("z",),
        params=(Param("mu_s", 0.4), Param("mu_k", 0.25), Param("v_s", 0.5), Param("sigma0", 500.0)),
        force=lambda v_r, z, dz: s0 * z[0],
        state_rhs=lambda v_r, z: (v_r - s0 * sp.Abs(v_r) * z[0] / stribeck_curve(v_r),))
    m = friction_oscillator(law)
    assert m.name == "friction_dahl"
    eq = derive_equilibrium(m)
    vals = m.resolve(scope="equilibrium")
    ue = eq.evaluate(m, vals)
    assert ue[1] == 0.0 and ue[2] == pytest.approx(ue[0] / 500.0)


def test_wright_and_duffing_equilibria():
    assert derive_equilibrium(get_model("wright")).values == {"y": 0}
    assert derive_equilibrium(get_model("delayed_duffing")).values == {"x": 0, "v": 0}


def test_numeric_equilibrium_fallback_and_failure():
    y = state_symbol("y")
    m = DDEModel("trans", ("y",), (Param("a", 2.0), Param("T", 1.0)), ("T",),
                 [sp.cos(y) - y + 0 * delayed_symbol("y", "T") * param_symbol("a")])
    eq = derive_equilibrium(m)
    assert eq.method == "numeric"
    (ys,) = eq.evaluate(m, {})
    assert math.cos(ys) == pytest.approx(ys, abs=1e-12)
    bad = DDEModel("none", ("y",), (Param("T", 1.0),), ("T",),
                   [sp.exp(y) + 1 + 0 * delayed_symbol("y", "T")])
    with pytest.raises(ValueError, match="no equilibrium"):
        derive_equilibrium(bad).evaluate(bad, {})


def test_dimensional_round_trip_and_values():
    dim = dimensionalize(P0, M=2.0, K=50.0, g=9.81)
    back = nondimensionalize(dim)
    for k, v in P0.items():
        assert back[k] == pytest.approx(v, rel=1e-14, abs=1e-14)
    # hand-checked scalings: omega0 = 5, x0 = 9.81/25
    d = nondimensionalize({"M": 2.0, "K": 50.0, "g": 9.81, "T_star": 0.2, "V_b": 9.81 / 5,
                           "C": 2.0, "Kc_star": 100.0, "sigma0_star": 25.0 / 9.81})
    assert d["T"] == pytest.approx(1.0) and d["v_b"] == pytest.approx(1.0)
    assert d["xi"] == pytest.approx(0.1) and d["Kc"] == pytest.approx(2.0)
    assert d["sigma0"] == pytest.approx(1.0)


@pytest.mark.parametrize("kwargs, match", [
    ({"M": -1.0, "K": 1.0, "g": 9.81}, "M must be"),
    ({"M": 1.0, "K": 0.0, "g": 9.81}, "K must be"),
    ({"M": 1.0, "K": 1.0}, "g is required"),
    ({"M": 1.0, "K": 1.0, "g": 9.81, "Vb": 1.0}, "unknown dimensional"),
    ({"M": 1.0, "K": 1.0, "g": 9.81, "V_b": float("nan")}, "V_b must be finite"),
])
def test_dimensional_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        nondimensionalize(kwargs)


@pytest.mark.parametrize("model", FRICTION_MODELS)
@pytest.mark.parametrize("params, scope, match", [
    ({"vb": 1.0}, "always", "unknown parameter 'vb'"),
    ({"Kc": float("inf")}, "always", "Kc must be finite"),
    ({"xi": float("nan")}, "always", "xi must be finite"),
    ({"T": 0.0}, "always", "delay T must be > 0"),
    ({"T": -1.0}, "always", "delay T must be > 0, got -1"),
    ({"v_b": 0.0}, "equilibrium", "v_b must be > 0"),
    ({"v_b": -0.3}, "equilibrium", "v_b must be > 0"),
    ({"v_s": 0.0}, "always", "v_s must be > 0"),
    ({"Kc": "abc"}, "always", "Kc must be a real number"),
])
def test_bad_parameters_name_the_parameter(model, params, scope, match):
    with pytest.raises(ValueError, match=match):
        get_model(model).resolve(params, scope=scope)


@pytest.mark.parametrize("model", ["friction_lugre", "friction_lugre_vdamp"])
def test_negative_sigma0_is_rejected(model):
    with pytest.raises(ValueError, match="sigma0 must be >= 0"):
        get_model(model).resolve({"sigma0": -5.0})


def test_equilibrium_analysis_rejects_v_b_nonpositive():
    m = friction_oscillator()
    with pytest.raises(ValueError, match="pure sliding"):
        derive_equilibrium(m).evaluate(m, {"v_b": -0.1})


def test_unknown_model_and_law():
    with pytest.raises(ValueError, match="unknown model"):
        get_model("nope")
    with pytest.raises(ValueError, match="unknown friction law"):
        friction_oscillator("coulomb")


def test_model_rejects_foreign_symbols_and_bad_shapes():
    y = state_symbol("y")
    with pytest.raises(ValueError, match="unknown symbols"):
        DDEModel("m", ("y",), (Param("T", 1.0),), ("T",), [sp.Symbol("q") * y])
    with pytest.raises(ValueError, match="one expression per state"):
        DDEModel("m", ("y",), (Param("T", 1.0),), ("T",), [y, y])
    with pytest.raises(ValueError, match="delay 'S' is not a parameter"):
        DDEModel("m", ("y",), (Param("T", 1.0),), ("S",), [y])
    with pytest.raises(ValueError, match="reserved"):
        DDEModel("m", ("lam",), (Param("T", 1.0),), ("T",), [state_symbol("lam")])


# each validity check at its boundary: (law, parameter, scope, last rejected, first accepted)
BOUNDARIES = [(law, "v_s", "always", 0.0, 1e-9) for law in ("lugre", "lugre_vdamp", "stribeck")] + [
    ("lugre", "sigma0", "always", -1e-9, 0.0), ("lugre", "sigma0", "equilibrium", 0.0, 1e-9),
    ("lugre", "mu_k", "always", 0.0, 1e-9), ("lugre", "mu_s", "always", 0.0, 1e-9),
    ("lugre_vdamp", "v_d", "always", 0.0, 1e-9),
    ("lugre", "v_b", "equilibrium", 0.0, 1e-9), ("stribeck", "v_b", "equilibrium", 0.0, 1e-9),
]


@pytest.mark.parametrize("law, name, scope, rejected, accepted", BOUNDARIES)
def test_constraints_hold_exactly_at_their_boundary(law, name, scope, rejected, accepted):
    m = friction_oscillator(law)
    extra = {"mu_s": 1e-9} if name == "mu_k" else {"mu_k": 1e-9} if name == "mu_s" else {}
    with pytest.raises(ValueError, match=name):
        m.resolve({name: rejected, **extra}, scope=scope)
    assert m.resolve({name: accepted, **extra}, scope=scope)[name] == accepted


def test_declared_defaults_are_checked_and_no_friction_default_leaks():
    import codegen

    y = state_symbol("y")
    kw = dict(states=["y"], delays=["T"], rhs=[-param_symbol("a") * delayed_symbol("y", "T") * (1 + y)])
    with pytest.raises(ValueError, match="default_vary"):
        DDEModel("ne_bad", params=[Param("a", 1.0), Param("T", 1.0)], default_vary="v_b", **kw)
    with pytest.raises(ValueError, match="bounds of parameter a"):
        DDEModel("ne_bad", params=[Param("a", 1.0, bounds=(2.0, 1.0)), Param("T", 1.0)], **kw)
    # the built-in Wright equation declares no default parameter: vary, bounds and the plane are required
    for call, match in ((lambda: codegen.hopf_points("wright"), "vary is required"),
                        (lambda: codegen.hopf_points("wright", None, "a"), "bounds is required"),
                        (lambda: codegen.stability_chart("wright"), "x is required"),
                        (lambda: codegen.orbit_branch("wright"), "vary is required"),
                        (lambda: codegen.stability_surface("wright"), "friction oscillator's structure")):
        with pytest.raises(ValueError, match=match):
            call()
    m = get_model("friction_lugre")
    assert (m.default_vary, m.default_plane) == ("v_b", ("Kc", "T"))
