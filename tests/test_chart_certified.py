"""Certified stability charts against closed forms and an argument principle written here.

Every characteristic function below is written by hand from the model's
equation (not taken from the package), and the number of its zeros in the
right half-plane is counted by the winding of ``D`` along the boundary of a
half-disc ``{Re lam > 0, |lam| < R}``, with ``R`` from a bound on the roots:
for ``Re lam >= 0`` every ``|exp(-lam tau)| <= 1``, so a root obeys
``|lam|^2 <= a |lam| + b`` and ``|lam| <= a/2 + sqrt(a^2/4 + b)``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import codegen
from codegen.analysis.raster import line_crossings
from codegen.model import DDEModel, Param, delayed_symbol, param_symbol, state_symbol

ZETA = 0.05


def _chatter() -> DDEModel:
    """Regenerative (machine-tool chatter) oscillator: x'' + 2 zeta x' + x = -w (x - x(t - tau)) - x^3."""
    x, v = state_symbol("x"), state_symbol("v")
    zeta, w = param_symbol("zeta"), param_symbol("w")
    return DDEModel("chatter", states=["x", "v"],
                    params=[Param("zeta", ZETA), Param("w", 0.1), Param("tau", 10.0)], delays=["tau"],
                    rhs=[v, -2 * zeta * v - x - w * (x - delayed_symbol("x", "tau")) - x ** 3])


def _velocity_feedback() -> DDEModel:
    """Delayed velocity feedback: x'' + 2 zeta x' + x = -K x'(t - T) - x^3."""
    x, v = state_symbol("x"), state_symbol("v")
    zeta, K = param_symbol("zeta"), param_symbol("K")
    return DDEModel("cc_vfb", states=["x", "v"],
                    params=[Param("zeta", ZETA), Param("K", 0.5), Param("T", 1.0)], delays=["T"],
                    rhs=[v, -2 * zeta * v - x - K * delayed_symbol("v", "T") - x ** 3])


def _winding(f, t0: float, t1: float, n0: int) -> float:
    """Change of arg f(t) over [t0, t1]: samples refined until no step turns by more than pi/8."""
    t = np.linspace(t0, t1, n0)
    z = f(t)
    for _ in range(40):
        d = np.angle(z[1:] / z[:-1])
        bad = np.flatnonzero(np.abs(d) > math.pi / 8)
        if len(bad) == 0:
            return float(np.sum(d))
        tm = 0.5 * (t[bad] + t[bad + 1])
        t = np.insert(t, bad + 1, tm)
        z = np.insert(z, bad + 1, f(tm))
    raise AssertionError("argument principle: the contour passes (nearly) through a zero")


def zeros_right(D, R: float, tau_max: float) -> int:
    """Zeros of ``D`` in the half-disc of radius ``R`` (right half-plane), by the argument principle."""
    n0 = int(20 * R * tau_max + 400)   # the phase of exp(-lam tau) turns < 0.1 per initial step
    arc = _winding(lambda th: D(R * np.exp(1j * th)), -math.pi / 2, math.pi / 2, n0)
    axis = _winding(lambda s: D(1j * s), R, -R, n0)
    total = (arc + axis) / (2 * math.pi)
    n = round(total)
    assert abs(total - n) < 1e-6, total
    return int(n)


def _root_bound(a: float, b: float) -> float:
    return 1.05 * (a / 2 + math.sqrt(a * a / 4 + b)) + 0.05


def _check_labels(ch, D_at, bound_at, tau_at) -> None:
    assert ch.certified, ch.certificate.to_json()
    assert ch.unstable.dtype.kind == "i" and ch.unstable.min() >= 0
    assert not np.any(ch.unresolved)
    for j, yv in enumerate(ch.gy):
        for i, xv in enumerate(ch.gx):
            n = zeros_right(lambda lam, a=xv, b=yv: D_at(lam, a, b), bound_at(xv, yv), tau_at(xv, yv))
            assert ch.unstable[j, i] == n, (ch.x_name, xv, ch.y_name, yv, ch.unstable[j, i], n)


def _lobes(w: np.ndarray, zeta: float):
    """Closed-form lobes ``(w(om), theta(om))`` with ``om tau = theta + 2 pi k``.

    At ``D(i om) = 0``: ``1 - e^{-i om tau} = (om^2 - 1 - 2i zeta om)/w``, whose modulus gives
    ``w(om) = ((om^2-1)^2 + 4 zeta^2 om^2) / (2 (om^2-1))`` (``om > 1``) and whose real and
    imaginary parts give ``cos(om tau) = 1 - (om^2-1)/w``, ``sin(om tau) = -2 zeta om / w``.
    """
    u = w ** 2 - 1
    wl = (u ** 2 + 4 * zeta ** 2 * w ** 2) / (2 * u)
    th = np.mod(np.arctan2(-2 * zeta * w / wl, 1 - u / wl), 2 * math.pi)
    return wl, th


@pytest.fixture(scope="module")
def lobe_chart():
    m = _chatter()
    return m, codegen.stability_chart(m, {}, ("tau", 1.0, 100.0), ("w", 0.0, 0.5), labels=8)


def test_lobes_match_closed_form_and_all_present(lobe_chart):
    """Every curve point on a closed-form lobe; every lobe in the box traced; minimum 2 zeta (1 + zeta)."""
    _, ch = lobe_chart
    pts = np.concatenate([np.c_[c.x, c.y, c.omega] for c in ch.curves])
    wl, th = _lobes(pts[:, 2], ZETA)
    assert np.all(pts[:, 2] > 1.0)
    np.testing.assert_allclose(pts[:, 1], wl, rtol=1e-8, atol=1e-10)   # Newton points, tol 1e-12 box units
    k = (pts[:, 0] * pts[:, 2] - th) / (2 * math.pi)
    np.testing.assert_allclose(k, np.round(k), atol=1e-7)
    # the closed form's lobes in the box: k with tau_k(om) in [1, 100] for some om with w(om) <= 0.5
    om = np.linspace(1 + 1e-6, 2.0, 200001)
    wf, thf = _lobes(om, ZETA)
    inbox = wf <= 0.5
    want = {kk for kk in range(200) if np.any(((thf + 2 * math.pi * kk) / om)[inbox] <= 100.0)
            and np.any(((thf + 2 * math.pi * kk) / om)[inbox] >= 1.0)}
    got = {int(round(v)) for v in np.unique(np.round(k))}
    assert len(want) >= 20 and got == want
    # minimum of the lobes: no crossing just below 2 zeta (1 + zeta), two per lobe just above
    wmin = 2 * ZETA * (1 + ZETA)
    assert not line_crossings(ch.curves, 1, wmin * (1 - 1e-4))
    assert wl.min() >= wmin * (1 - 1e-12)
    # just above it, the row crosses the lobes where the closed form says: w(om) = w* has two roots
    # om^2 - 1 = u, u^2 - 2 w* u + 4 zeta^2 (u + 1) = 0, each giving tau_k = (theta + 2 pi k)/om
    ws = wmin * (1 + 1e-2)
    us = np.roots([1.0, 4 * ZETA ** 2 - 2 * ws, 4 * ZETA ** 2]).real
    oms = np.sqrt(1 + us)
    _, tho = _lobes(oms, ZETA)
    taus = sorted(t for o, t0 in zip(oms, tho) for kk in range(200)
                  if 1.0 < (t := (t0 + 2 * math.pi * kk) / o) < 100.0)
    above = sorted(x for x, _ in line_crossings(ch.curves, 1, ws))
    assert len(taus) >= 30 and len(above) == len(taus)
    np.testing.assert_allclose(above, taus, rtol=1e-3)   # interpolated on the polyline near a lobe tip


def test_lobe_chart_labels_by_argument_principle(lobe_chart):
    def D(lam, tau, w):
        return lam ** 2 + 2 * ZETA * lam + 1 + w * (1 - np.exp(-lam * tau))

    _, ch = lobe_chart
    _check_labels(ch, D, lambda tau, w: _root_bound(2 * ZETA, 1 + 2 * w), lambda tau, w: tau)


def test_delay_delay_chart_two_delay_oscillator():
    """x'' + 2 zeta x' + x = -kp x(t - tau1) - kd x'(t - tau2) - gamma x^3 at kp = 0.3, kd = 0.2."""
    kp, kd = 0.3, 0.2
    m = codegen.get_model("two_delay_oscillator")
    zeta = m.resolve({})["zeta"]
    ch = codegen.stability_chart(m, {"kp": kp, "kd": kd}, ("tau1", 0.05, 10.0), ("tau2", 0.05, 10.0),
                                 labels=8)

    def D(lam, t1, t2):
        return lam ** 2 + 2 * zeta * lam + 1 + kp * np.exp(-lam * t1) + kd * lam * np.exp(-lam * t2)

    _check_labels(ch, D, lambda t1, t2: _root_bound(2 * zeta + kd, 1 + kp), lambda t1, t2: max(t1, t2))
    assert len(np.unique(ch.unstable)) >= 2


def test_gain_delay_chart_velocity_feedback():
    """(K, T) plane of x'' + 2 zeta x' + x = -K x'(t - T): D = lam^2 + 2 zeta lam + 1 + K lam e^{-lam T}."""
    m = _velocity_feedback()
    ch = codegen.stability_chart(m, {}, ("K", 0.0, 1.5), ("T", 0.05, 12.0), labels=8)

    def D(lam, K, T):
        return lam ** 2 + 2 * ZETA * lam + 1 + K * lam * np.exp(-lam * T)

    _check_labels(ch, D, lambda K, T: _root_bound(2 * ZETA + K, 1.0), lambda K, T: T)
    assert len(np.unique(ch.unstable)) >= 2
    js = ch.to_json()
    assert js["certificate"]["certified"] and len(js["unstable_roots"]) == len(ch.gy)


def test_real_root_through_zero_counted_and_drawn():
    """y' = b y - a y(t - T): D = lam - b + a e^{-lam T}; a real root crosses 0 on the line a = b."""
    y = state_symbol("y")
    a, b = param_symbol("a"), param_symbol("b")
    m = DDEModel("cc_zero_root", states=["y"], params=[Param("a", 1.0), Param("b", 0.5), Param("T", 1.0)],
                 delays=["T"], rhs=[b * y - a * delayed_symbol("y", "T")])
    ch = codegen.stability_chart(m, {}, ("a", -1.0, 3.0), ("T", 0.05, 3.0), labels=8)

    def D(lam, av, T):
        return lam - 0.5 + av * np.exp(-lam * T)

    # a root with Re lam >= 0 has |lam| <= |b| + |a|
    _check_labels(ch, D, lambda av, T: 1.05 * (0.5 + abs(av)) + 0.05, lambda av, T: T)
    assert {0, 1} <= set(np.unique(ch.unstable).tolist())
    assert ch.certificate.zero_root_crossings == len(ch.gy)   # each row crosses a = b once
    from codegen.analysis.raster import chart_raster
    r = chart_raster(m, {}, ch, 40, 20)
    for row in r.crossings:
        zero = [x for x, st in row if abs(st) == 1]
        assert len(zero) == 1 and abs(zero[0] - 0.5) < 1e-12


def test_raster_of_certified_chart_by_argument_principle(lobe_chart):
    """The fine shading: no pixel hatched, and pixels away from the curves hold the count written here."""
    from codegen.analysis.raster import chart_raster

    m, ch = lobe_chart
    r = chart_raster(m, {}, ch, 120, 60)
    assert not np.any(r.unresolved) and r.counts.min() >= 0
    rng = np.random.default_rng(1)
    checked = 0
    for _ in range(40):
        j, i = int(rng.integers(1, 59)), int(rng.integers(1, 119))
        if np.any(r.counts[j - 1:j + 2, i - 1:i + 2] != r.counts[j, i]):
            continue   # within a pixel of a curve
        tau, w = r.xs[i], r.ys[j]
        n = zeros_right(lambda lam, t=tau, g=w: lam ** 2 + 2 * ZETA * lam + 1 + g * (1 - np.exp(-lam * t)),
                        _root_bound(2 * ZETA, 1 + 2 * w), tau)
        assert r.counts[j, i] == n, (tau, w)
        checked += 1
    assert checked >= 20


def test_raster_rows_add_the_hopf_points_of_missing_curves(lobe_chart):
    """With lobes withheld from a certified chart, the exact row scans put their crossings back."""
    from dataclasses import replace

    from codegen.analysis.raster import chart_raster

    m, ch = lobe_chart
    kept = [c for c in ch.curves if not 20.0 < float(np.nanmin(c.x)) < 40.0]
    assert len(kept) < len(ch.curves)
    r = chart_raster(m, {}, replace(ch, curves=kept), 100, 40)
    assert r.line_fixes > 0
    full = chart_raster(m, {}, ch, 100, 40)
    assert full.line_fixes == 0
    np.testing.assert_array_equal(r.counts, full.counts)
