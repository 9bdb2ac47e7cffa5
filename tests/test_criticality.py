"""Criticality: MMS against the numerical normal form, a published result, and simulation."""

from __future__ import annotations

import math

import numpy as np
import pytest

import codegen
from codegen.analysis import hopf_curves, hopf_points
from codegen.analysis.criticality import criticality_along, lyapunov_coefficient, mms_coefficients
from codegen.build.extension import load_extension
from codegen.models import get_model
from codegen.simulate.equilibrium import equilibrium

CASES = [("friction_lugre", "v_b", (0.05, 2.0)), ("friction_lugre_vdamp", "v_b", (0.05, 2.0)),
         ("friction_stribeck", "v_b", (0.05, 2.0)), ("friction_lugre", "Kc", (0.0, 3.0)),
         ("friction_lugre", "T", (0.05, 10.0)), ("wright", "a", (0.5, 6.0)),
         ("delayed_duffing", "k", (0.02, 2.0))]


@pytest.mark.parametrize("model, vary, bounds", CASES)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_mms_beta_equals_normal_form_c1(model, vary, bounds, seed):
    """Random parameters, every Hopf point in the range: Re beta / Re c1 = 1 (both scale
    phi_1 = 1), to 1e-8 relative; the imaginary parts agree too."""
    m = get_model(model)
    rng = np.random.default_rng(seed)
    vals = m.defaults
    for k in vals:
        if k != vary:
            vals[k] = (vals[k] if vals[k] != 0 else 0.3) * rng.uniform(0.8, 1.2)
    if "mu_s" in vals:
        vals["mu_s"] = vals["mu_k"] * rng.uniform(1.3, 1.9)
    if "Kc" in vals and vary != "Kc":
        vals["Kc"] = rng.choice([0.0, 0.5, 1.0]) * rng.uniform(0.8, 1.2)
    pts = hopf_points(m, vals, vary, bounds)
    for h in pts:
        c = mms_coefficients(m, h.params, vary, h.omega)
        c1 = lyapunov_coefficient(m, h.params, h.omega)
        assert c.beta.real / c1.real == pytest.approx(1.0, rel=1e-8)
        assert abs(c.beta - c1) <= 1e-8 * abs(c1)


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


def test_simulated_amplitude_approaches_mms_prediction():
    """Supercritical point (Kc = 0.5, T = 1, lower boundary): amplitude at three small
    distances against 2 sqrt(-Re alpha delta / Re beta); the relative error falls with delta
    (the MMS amplitude is the leading term of an expansion in sqrt(delta))."""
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
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 0.05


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
    pts = json.loads(r.stdout)["hopf_points"]
    assert [p["kind"] for p in pts] == ["supercritical", "subcritical"]
    for p in pts:
        assert p["re_beta"] / p["lyapunov"] == pytest.approx(1.0, rel=1e-8)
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
