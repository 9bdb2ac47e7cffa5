"""Hopf points, curves, charts and criticality of a model with two delays, against closed forms."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.optimize import brentq

import codegen
from codegen.analysis.hopf_multi import char_on_axis, char_terms
from codegen.build.extension import extension_for_model

MODEL = "two_delay_oscillator"
DEFAULTS = codegen.get_model(MODEL).resolve(None)


def _A(w, v):
    """A(i w) = -w^2 + 2 i zeta w + 1 + kd i w e^{-i w tau2}, written from the model's equation."""
    return -w**2 + 2j * v["zeta"] * w + 1 + v["kd"] * 1j * w * np.exp(-1j * w * v["tau2"])


def _roots(f, a, b, n=20000):
    ws = np.linspace(a, b, n)
    fv = f(ws)
    return [brentq(f, ws[i], ws[i + 1], xtol=1e-15) for i in np.flatnonzero(fv[:-1] * fv[1:] < 0)]


def _closed_form_tau1(v, lo, hi):
    """|A(i w)| = kp gives the frequencies (w <= 3 bounds them: |A| > w^2 - 1 - 0.4 w); tau1 follows."""
    out = []
    for w in _roots(lambda w: np.abs(_A(w, v)) - v["kp"], 1e-6, 3.0):
        base = (-np.angle(-_A(w, v) / v["kp"])) % (2 * math.pi) / w
        out += [(base + 2 * math.pi * k / w, w) for k in range(20) if lo <= base + 2 * math.pi * k / w <= hi]
    return sorted(out)


def test_hopf_points_along_a_delay_match_the_closed_form():
    pts = codegen.hopf_points(MODEL, None, "tau1", (0.05, 30.0))
    want = _closed_form_tau1(DEFAULTS, 0.05, 30.0)
    assert len(want) >= 6  # two frequencies, several branches each
    assert len(pts) == len(want)
    for h, (t1, w) in zip(pts, want):
        assert h.value == pytest.approx(t1, rel=1e-10) and h.omega == pytest.approx(w, rel=1e-10)


def test_hopf_points_sit_on_the_rightmost_roots_and_cross_as_said():
    for h in codegen.hopf_points(MODEL, None, "tau1", (0.05, 10.0)):
        r = codegen.rightmost_roots(MODEL, h.params, k=8)
        z = r[np.argmin(np.abs(r - 1j * h.omega))]
        assert abs(z - 1j * h.omega) < 1e-9 * h.omega
        below = codegen.count_unstable(MODEL, dict(h.params, tau1=h.value - 1e-4))
        above = codegen.count_unstable(MODEL, dict(h.params, tau1=h.value + 1e-4))
        assert above - below == (2 if h.crossing == "+" else -2)


def test_hopf_points_along_a_gain_match_the_closed_form():
    """Along kp (not a delay: the unstable-root-count scan): arg(-A(i w)) = -w tau1 (mod 2 pi), kp = |A|."""
    v = dict(DEFAULTS, tau1=2.0)

    def g(w):
        return np.angle(-_A(w, v) * np.exp(1j * w * v["tau1"]))

    want = sorted(abs(_A(w, v)) for w in _roots(g, 1e-6, 3.0)
                  if abs(g(w - 1e-7) - g(w + 1e-7)) < 1 and abs(_A(w, v)) <= 2.0)
    pts = codegen.hopf_points(MODEL, {"tau1": 2.0}, "kp", (0.0, 2.0), grid=40)
    assert len(want) >= 1 and [h.value for h in pts] == pytest.approx(want, rel=1e-10)


def test_characteristic_terms_on_the_axis_are_the_model_equation():
    ext = extension_for_model(MODEL)
    m = codegen.get_model(MODEL)
    p = np.ascontiguousarray(m.param_vector(DEFAULTS))
    c, pw = char_terms(ext, MODEL, p)
    assert pw.shape == (len(c), 2)
    w = np.linspace(0.1, 3, 7)
    got = char_on_axis(c, pw, np.array([DEFAULTS["tau1"], DEFAULTS["tau2"]]), w)
    want = _A(w, DEFAULTS) + DEFAULTS["kp"] * np.exp(-1j * w * DEFAULTS["tau1"])
    np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-13)


def test_chart_labels_are_the_unstable_counts():
    ch = codegen.stability_chart(MODEL, None, x=("tau1", 0.05, 6.0), y=("tau2", 0.05, 3.0), labels=6)
    assert len(ch.curves) >= 2
    brute = np.array([[codegen.count_unstable(MODEL, {"tau1": x, "tau2": y}) for x in ch.gx] for y in ch.gy])
    np.testing.assert_array_equal(ch.unstable, brute)
    assert brute.min() == 0 and brute.max() >= 2


def test_curves_are_hopf_points():
    curves = codegen.hopf_curves(MODEL, None, x=("tau1", 0.05, 6.0), y=("tau2", 0.05, 3.0))
    ext = extension_for_model(MODEL)
    m = codegen.get_model(MODEL)
    p = np.ascontiguousarray(m.param_vector(DEFAULTS))
    ix, iy = m.param_names.index("tau1"), m.param_names.index("tau2")
    checked = 0
    for c in curves:
        for k in range(1, len(c.x) - 1, 5):  # interior points (the ends are interpolated onto the box)
            p[ix], p[iy] = c.x[k], c.y[k]
            D, Dl, _ = ext.char_eval(MODEL, p, 1j * c.omega[k], False)
            assert abs(D) < 1e-9 * max(1.0, abs(Dl))
            checked += 1
    assert checked >= 10


def test_mms_and_normal_form_agree_at_two_delay_hopf_points():
    pts = codegen.hopf_points(MODEL, None, "tau1", (0.05, 10.0))
    kinds = set()
    for h in pts:
        c = codegen.mms_coefficients(MODEL, h.params, "tau1", h.omega)
        c1 = codegen.lyapunov_coefficient(MODEL, h.params, h.omega)
        assert c.beta == pytest.approx(c1, rel=1e-9)       # phi_1 = 1 in both: the same number
        assert c.alpha.real == pytest.approx(h.re_dlam, rel=1e-9)
        kinds.add(c.kind)
    assert kinds == {"subcritical", "supercritical"}


def test_hopf_cli_on_the_two_delay_model(capsys):
    from codegen.cli import main
    assert main(["hopf", "--model", MODEL, "--vary", "tau1", "--range", "0.05", "10", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    want = _closed_form_tau1(DEFAULTS, 0.05, 10.0)
    assert [h["value"] for h in d["hopf_points"]] == pytest.approx([t for t, _ in want], rel=1e-10)


def test_no_delay_and_bad_range_are_refused():
    from codegen.model import DDEModel, Param, param_symbol, state_symbol
    y = state_symbol("y")
    ode = DDEModel("no_delay_h", states=["y"], params=[Param("a", 1.0)], delays=[],
                   rhs=[-param_symbol("a") * y])
    with pytest.raises(ValueError, match="delays"):
        codegen.hopf_points(ode, None, "a", (0.0, 1.0))
    with pytest.raises(ValueError, match="bounds"):
        codegen.hopf_points(MODEL, None, "tau1", (2.0, 1.0))


USER_TWO_DELAY = '''
from codegen.model import DDEModel, Param, delayed_symbol, param_symbol, state_symbol
x, v = state_symbol("x"), state_symbol("v")
MODEL = DDEModel("user_two_delay", states=["x", "v"],
                 params=[Param("zeta", 0.05), Param("kp", 0.6), Param("kd", 0.3), Param("tau1", 1.0),
                         Param("tau2", 0.5)], delays=["tau1", "tau2"],
                 rhs=[v, -2 * param_symbol("zeta") * v - x - param_symbol("kp") * delayed_symbol("x", "tau1")
                      - param_symbol("kd") * delayed_symbol("v", "tau2") - x**3])
'''


def test_hopf_cli_on_a_two_delay_user_model_file(tmp_path):
    """`build --model FILE.py`, then `hopf --model FILE.py --vary tau1`: every Hopf point of the file."""
    import os
    import subprocess
    import sys
    src = tmp_path / "two_delay.py"
    src.write_text(USER_TWO_DELAY)
    env = dict(os.environ, CODEGEN_LIB_DIR=str(tmp_path / "lib"))
    b = subprocess.run([sys.executable, "-m", "codegen", "build", "--model", str(src), "--out",
                        str(tmp_path / "gen"), "--build-dir", str(tmp_path / "cmake")], cwd=tmp_path, env=env,
                       capture_output=True, text=True)
    assert b.returncode == 0, b.stderr
    r = subprocess.run([sys.executable, "-m", "codegen", "hopf", "--model", str(src), "--vary", "tau1",
                        "--range", "0.05", "10", "--json"], cwd=tmp_path, env=env, capture_output=True,
                       text=True)
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    want = _closed_form_tau1(dict(DEFAULTS, gamma=1.0), 0.05, 10.0)
    assert [h["value"] for h in d["hopf_points"]] == pytest.approx([t for t, _ in want], rel=1e-10)
    assert [h["kind"] for h in d["hopf_points"]] == ["subcritical", "supercritical", "subcritical"]


def test_check_model_equilibria():
    mg = codegen.get_model("mackey_glass")
    assert codegen.equilibrium(mg, {"beta": 0.3, "gamma": 0.1, "nexp": 4.0})[0] == pytest.approx(2 ** 0.25)
    with pytest.raises(ValueError, match="beta"):
        codegen.equilibrium(mg, {"beta": 0.05})
    np.testing.assert_array_equal(codegen.equilibrium(codegen.get_model(MODEL), None), [0.0, 0.0])
