"""Criticality: MMS against the numerical normal form, a published result, and simulation."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

import codegen
from codegen.analysis import hopf_curves, hopf_points
from codegen.analysis.criticality import criticality_along, lyapunov_coefficient, mms_coefficients
from codegen.build.extension import extension_for_model, load_extension
from codegen.models import get_model
from codegen.simulate.equilibrium import equilibrium

CASES = [("friction_lugre", "v_b", (0.05, 2.0)), ("friction_lugre_vdamp", "v_b", (0.05, 2.0)),
         ("friction_stribeck", "v_b", (0.05, 2.0)), ("friction_lugre", "Kc", (0.0, 3.0)),
         ("friction_lugre", "T", (0.05, 10.0)), ("wright", "a", (0.5, 6.0)),
         ("delayed_duffing", "k", (0.02, 2.0))]


KC_BY_SEED = (0.0, 0.2, 0.3)   # uncontrolled (a subcritical point), then weak control


@functools.lru_cache(maxsize=None)
def _case(model: str, vary: str, bounds: tuple, seed: int):
    """Random parameters near the defaults where Hopf points exist in ``bounds``.

    Every parameter but ``vary`` is perturbed by up to 10 %; the friction models get an
    active ``sigma2`` (small: a large viscous term damps the Stribeck instability away)
    and a control gain by seed, ``Kc = 0.7`` when the delay varies (with ``Kc = 0`` the
    delay is not in the equations).
    """
    m = get_model(model)
    rng = np.random.default_rng(seed)
    vals = m.defaults
    for k in vals:
        if k != vary:
            vals[k] *= rng.uniform(0.9, 1.1)
    if "mu_s" in vals:
        vals["mu_s"] = vals["mu_k"] * rng.uniform(1.5, 1.75)
    if "sigma2" in vals:
        vals["sigma2"] = 0.004 * rng.uniform(0.5, 1.5)
    if "Kc" in vals and vary != "Kc":
        vals["Kc"] = (0.7 if vary == "T" else KC_BY_SEED[seed]) * rng.uniform(0.9, 1.1)
    pts = hopf_points(m, vals, vary, bounds)
    assert pts, f"no Hopf point of {model} in {vary} in {bounds}: the case would test nothing"
    return m, pts


@pytest.mark.parametrize("model, vary, bounds", CASES)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_mms_beta_equals_normal_form_c1(model, vary, bounds, seed):
    """Random parameters, every Hopf point in the range (at least one): Re beta / Re c1 = 1
    (both scale phi_1 = 1), to 1e-8 relative (4e-11 is the worst measured); the imaginary
    parts agree too."""
    m, pts = _case(model, vary, bounds, seed)
    for h in pts:
        c = mms_coefficients(m, h.params, vary, h.omega)
        c1 = lyapunov_coefficient(m, h.params, h.omega)
        assert c.beta.real / c1.real == pytest.approx(1.0, rel=1e-8)
        assert abs(c.beta - c1) <= 1e-8 * abs(c1)


def _root_near(m, ext, params, lam):
    p = np.array(m.param_vector(m.resolve(params, scope="equilibrium")))
    for _ in range(30):
        D, Dl, _ = ext.char_eval(m.name, p, lam, False)
        step = D / Dl
        lam -= step
        if abs(step) < 1e-15 * abs(lam):
            break
    return lam


@pytest.mark.parametrize("model, vary, bounds", CASES)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_alpha_is_the_crossing_direction(model, vary, bounds, seed):
    """alpha = dlam/dmu of the critical root: Re alpha against the Hopf point's
    Re(-D_mu/D_lam) to 1e-10 (round-off: 6e-13 is the worst measured), and the complex
    alpha against the root followed by Newton at mu +- h, h = 1e-6 max(1, |mu|)
    (central difference: O(h^2) truncation, Newton to 1e-15 / h ~ 1e-9): 1e-7."""
    m, pts = _case(model, vary, bounds, seed)
    ext = extension_for_model(m.name)
    for h in pts:
        c = mms_coefficients(m, h.params, vary, h.omega)
        assert abs(c.alpha.real - h.re_dlam) <= 1e-10 * abs(h.re_dlam)
        assert (c.alpha.real > 0) == (h.crossing == "+")
        step = 1e-6 * max(1.0, abs(h.value))
        up = _root_near(m, ext, dict(h.params, **{vary: h.value + step}), 1j * h.omega)
        down = _root_near(m, ext, dict(h.params, **{vary: h.value - step}), 1j * h.omega)
        assert abs((up - down) / (2 * step) - c.alpha) <= 1e-7 * abs(c.alpha)


def test_wright_published_amplitude():
    """Wright: y ~ sqrt(40 (a - pi/2) / (3 pi - 2)) (Chow & Mallet-Paret; Kazarinoff et al.)."""
    (h,) = hopf_points("wright", None, "a", (0.5, 6.0))
    c = mms_coefficients("wright", h.params, "a", h.omega)
    assert c.kind == "supercritical" and c.side == 1
    assert c.amplitude_coefficient == pytest.approx(math.sqrt(40 / (3 * math.pi - 2)), rel=1e-10)


def test_paper_criticality_findings():
    """Uncontrolled: the stability boundary at the larger v_b is subcritical; with Kc = 0.5, T = 1
    both boundaries of the unstable window are supercritical."""
    unc = hopf_points("friction_lugre", {"Kc": 0.0}, "v_b", (0.05, 3.0))
    assert mms_coefficients("friction_lugre", unc[-1].params, "v_b", unc[-1].omega).kind == "subcritical"
    ctl = hopf_points("friction_lugre", {"Kc": 0.5, "T": 1.0}, "v_b", (0.05, 3.0))
    assert len(ctl) == 2
    assert all(mms_coefficients("friction_lugre", h.params, "v_b", h.omega).kind == "supercritical"
               for h in ctl)


def _late_half_ptp(vals, u0, t_end, window=60.0):
    r = codegen.integrate("friction_lugre", vals, (0, t_end), u0, rtol=1e-9, atol=1e-12,
                          t_eval=np.linspace(t_end - window, t_end, 6001))
    assert r.success, r.message
    return 0.5 * (r.y[0].max() - r.y[0].min())


def _amplitude_errors() -> list[float]:
    (h, _) = hopf_points("friction_lugre", {"Kc": 0.5, "T": 1.0}, "v_b", (0.05, 3.0))
    c = mms_coefficients("friction_lugre", h.params, "v_b", h.omega)
    errs = []
    for d in (8e-3, 4e-3, 2e-3):
        vals = dict(h.params, v_b=h.value + c.side * d)
        pred = c.amplitude_coefficient * math.sqrt(d)
        u0 = equilibrium(get_model("friction_lugre"), vals) + np.array([pred, 0.0, 0.0])
        rate = 2 * abs(c.alpha.real) * d     # radial relaxation rate of the cycle
        amp = _late_half_ptp(vals, u0, 6.0 / rate + 100)
        errs.append(abs(amp - pred) / pred)
    return errs


def test_simulated_amplitude_approaches_mms_prediction():
    """Supercritical point (Kc = 0.5, T = 1, lower boundary): amplitude at three distances
    delta against 2 sqrt(-Re alpha delta / Re beta).  The MMS amplitude is the leading term
    of an expansion in delta, r = r0 sqrt(delta) (1 + O(delta)): the relative error is first
    order, so it halves with delta (measured 1.99, 0.99, 0.50 %: ratios 2.001, 1.998; the
    next term moves a ratio by O(delta) ~ 1 %).  A coefficient 3 % off leaves a 3 % floor
    (ratios 1.25, 1.14 or 0.5, 0.8)."""
    errs = _amplitude_errors()
    ratios = [a / b for a, b in zip(errs, errs[1:])]
    assert all(1.9 < q < 2.1 for q in ratios), (errs, ratios)
    assert errs[2] < 0.01


def test_subcritical_point_is_bistable():
    """Uncontrolled, just above the subcritical boundary: small perturbations decay,
    large ones grow to a stick-slip cycle."""
    (_, h) = hopf_points("friction_lugre", {"Kc": 0.0}, "v_b", (0.05, 3.0))
    vals = dict(h.params, v_b=h.value + 0.02)
    m = get_model("friction_lugre")
    ue = equilibrium(m, vals)
    small = _late_half_ptp(vals, ue + [1e-3, 0, 0], 600.0)
    large = _late_half_ptp(vals, ue + [1.0, 0, 0], 600.0)
    assert small < 1e-4
    assert large > 0.5


def test_generalised_hopf_point_on_the_vb_kc_chart():
    curves = hopf_curves("friction_lugre", {"T": 1.0}, ("v_b", 0.05, 1.5), ("Kc", 0.0, 3.0))
    ghs = [g for c in curves for g in criticality_along("friction_lugre", {"T": 1.0}, c)[1]]
    assert ghs, "Re beta changes sign on the Hopf curve: a generalised Hopf point exists"
    m = get_model("friction_lugre")
    ext = load_extension()
    for g in ghs:
        p = np.array(m.param_vector(m.resolve({"T": 1.0, "v_b": g.x, "Kc": g.y})))
        D, Dl, _ = ext.char_eval(m.name, p, 1j * g.omega, False)
        assert abs(D) <= 1e-10 * abs(Dl)
        re_beta = ext.mms(m.name, p, g.omega)[-2]
        assert abs(re_beta) < 1e-8


@pytest.mark.parametrize("omega, match", [(0.3, "not at a Hopf point"), (0.0, "omega must be > 0"),
                                          (float("nan"), "omega must be a finite")])
def test_criticality_away_from_hopf_is_an_error(omega, match):
    with pytest.raises(ValueError, match=match):
        mms_coefficients("friction_lugre", {"Kc": 0.5}, "v_b", omega)


def test_unknown_bifurcation_parameter():
    (h, _) = hopf_points("friction_lugre", {"Kc": 0.5, "T": 1.0}, "v_b", (0.05, 3.0))
    with pytest.raises(ValueError, match="no parameter 'vb'"):
        mms_coefficients("friction_lugre", h.params, "vb", h.omega)


def test_hopf_cli_reports_criticality(tmp_path):
    import json
    import subprocess
    import sys
    r = subprocess.run([sys.executable, "-m", "codegen", "hopf", "--vary", "v_b", "--range", "0.05", "3",
                        "--set", "Kc=0", "--json"], cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    pts = out["hopf_points"]
    assert [p["kind"] for p in pts] == ["supercritical", "subcritical"]
    for p in pts:
        assert p["re_beta"] / p["first_lyapunov_coefficient"] == pytest.approx(1.0, rel=1e-8)
        assert p["lyapunov"] == p["first_lyapunov_coefficient"] and "lyapunov" in out["deprecated"]
        assert p["amplitude_coefficient"] > 0


def test_double_hopf_point_is_refused():
    """Where two Hopf curves of the (Kc, T) chart at v_b = 0.4 cross, two pairs sit on the
    imaginary axis: criticality there is a clear error, not a number."""
    from scipy.optimize import fsolve

    m = get_model("friction_lugre")
    ext = load_extension()
    base = m.resolve({"v_b": 0.4})

    def F(z):
        K, T, w1, w2 = z
        p = np.array(m.param_vector(m.resolve(dict(base, Kc=K, T=T))))
        d1 = ext.char_eval(m.name, p, 1j * w1, False)[0]
        d2 = ext.char_eval(m.name, p, 1j * w2, False)[0]
        return [d1.real, d1.imag, d2.real, d2.imag]

    # start: the crossing read off the continuation curves (bench chart, v_b = 0.4)
    K, T, w1, w2 = fsolve(F, [1.4057, 6.5134, 1.3874, 1.0174], xtol=1e-14)
    assert abs(w1 - w2) > 0.1 and max(map(abs, F([K, T, w1, w2]))) < 1e-9
    with pytest.raises(ValueError, match="double Hopf"):
        mms_coefficients(m, dict(base, Kc=K, T=T), "Kc", w1)


@pytest.mark.parametrize("call", ["mms_coefficients", "lyapunov_coefficient"])
def test_huge_values_are_a_value_error(call):
    """Found by the public-API fuzzer: abs() of D(i omega) near 1e308 raised OverflowError."""
    big = 1.7976931348623157e308
    args = ("linear_dde", {"a": big}, "T", big) if call == "mms_coefficients" \
        else ("linear_dde", {"a": big}, big)
    with pytest.raises(ValueError, match="Hopf point"):
        getattr(codegen, call)(*args)
