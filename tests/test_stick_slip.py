"""Stick-slip cycles of P0 at Kc = 0: multipliers, the period-doubling window, stability flags.

At ``Kc = 0`` the delayed term vanishes and the flagship is an ODE, so the
reference is shooting with the variational equations (SciPy LSODA, rtol 1e-11,
``benchmarks/stick_slip_window.ode_shooting``),
integrated piecewise between the kinks ``v = v_b`` of ``|v_r|`` (a terminal
event stops the integrator on each kink and it restarts there; the vector field
is continuous, so the monodromy needs no saltation matrix).  Nothing of the
collocation, Floquet or continuation code is used by the reference except
its starting guess.

Tolerances: the issue's target is 1e-5 for the multipliers and the window
ends.  The reference's own accuracy is ~1e-8 (the trivial multiplier of the
shooting is checked to 1e-7, and the multipliers agree to 2e-9 between
rtol 1e-11 and 1e-12, with and without the piecewise restart, measured).
A window end is checked by shooting on both sides of it, ``+-1e-5``: the
reference multiplier must cross -1 in between.
"""

from __future__ import annotations

import numpy as np
import pytest
from stick_slip_window import ode_shooting  # benchmarks/: the reference, beside the peers

import codegen
from codegen.analysis.orbits import orbit_branch
from codegen.cli.orbits import orbits_at

KC0 = {"Kc": 0.0}
BOUNDS = (0.7, 0.95)
END_TOL = 1e-5


@pytest.fixture(scope="module")
def lugre():
    return codegen.get_model("friction_lugre")


def _reference(model, orbit):
    """Shooting from the collocation orbit at its own parameters: (period, nontrivial multipliers)."""
    P, mu = ode_shooting(model, orbit.params, orbit(np.array([0.0]))[0], orbit.period)
    k = int(np.argmin(np.abs(mu - 1)))
    return P, np.delete(mu, k)


_BRANCHES: dict = {}


def _branch(model, intervals: int):
    if intervals not in _BRANCHES:
        _BRANCHES[intervals] = orbit_branch(model, KC0, "v_b", BOUNDS, intervals=intervals)
    return _BRANCHES[intervals]


@pytest.fixture(scope="module", params=[60, 120], ids=["default_mesh", "mesh_x2"])
def branch(request, lugre):
    return _branch(lugre, request.param)


def _leading(mu):
    """The nontrivial multiplier of largest modulus (the trivial one is the one nearest 1)."""
    mu = np.delete(np.asarray(mu), int(np.argmin(np.abs(np.asarray(mu) - 1))))
    return complex(mu[np.argmax(np.abs(mu))])


def _large(model, branch, v):
    return max(orbits_at(model, [branch], v), key=lambda q: q.peak_to_peak["x"])


def test_leading_multipliers_vs_shooting(lugre, branch):
    """The leading nontrivial multiplier of the stick-slip cycle at three v_b, to 1e-5."""
    for v in (0.745, 0.76, 0.78):
        o = _large(lugre, branch, v)
        assert o.stability == "stable" and o.trivial_error <= 1e-6
        P, rest = _reference(lugre, o.orbit)
        mu = _leading(o.multipliers)
        assert o.period == pytest.approx(P, rel=1e-8)
        assert abs(mu - rest[0]) < END_TOL, (v, mu, rest[0])


def test_period_doubling_window_ends_vs_shooting(lugre, branch):
    """Both ends of the window are located (multiplier -1 to 1e-6) and bracket the shooting's ends."""
    pds = [s for s in branch.special_points if s.kind == "period_doubling"]
    graze = [s for s in branch.special_points if s.kind == "grazing"]
    assert len(graze) >= 1 and all(s.located for s in graze)
    assert len(pds) == 2, [(s.value, s.status) for s in pds]
    for s in pds:
        assert s.located, (s.value, s.bracket, s.info)
        assert abs(s.info["multiplier_re"] + 1) <= 1e-6 and s.info["trivial_multiplier_error"] <= 1e-6
        signs = []
        for dv in (-END_TOL, END_TOL):
            o = _large(lugre, branch, s.value + dv)
            _, rest = _reference(lugre, o.orbit)
            real = rest[np.abs(rest.imag) < 1e-9]
            signs.append(np.sign(-real.real.min() - 1) if len(real) else 0.0)
        assert signs[0] * signs[1] < 0, (s.value, signs)
    assert pds[0].value < pds[1].value < graze[0].value


def _alternation(model, params, u0, t_end):
    """|x_max(k) - x_max(k - 1)| over the last returns of a simulation from ``u0`` (period 1: -> 0)."""
    r = codegen.integrate(model, params, (0.0, t_end), u0, rtol=1e-9, atol=1e-11, dense_output=True)
    assert r.success, r.message
    t = np.linspace(t_end - 40 * 6.28, t_end, 400_001)
    x = r.sol(t)[0]
    k = np.where((x[1:-1] > x[:-2]) & (x[1:-1] >= x[2:]))[0] + 1
    return np.abs(np.diff(x[k]))[-6:]


def test_stability_flags_vs_simulation_across_the_lower_end(lugre):
    """Below the window's lower end a perturbation of the period-1 cycle decays, above it period 2 grows."""
    b = _branch(lugre, 60)
    end = [s for s in b.special_points if s.kind == "period_doubling"][0].value
    for v, stable in ((end - 3e-4, True), (end + 3e-4, False)):
        o = _large(lugre, b, v)
        assert o.stability == ("stable" if stable else "unstable")
        u0 = o.orbit(np.array([0.0]))[0] + np.array([1e-3, 0.0, 0.0])
        alt = _alternation(lugre, o.orbit.params, u0, 2500.0)
        if stable:
            assert alt.max() < 1e-5, alt
        else:
            assert alt.min() > 1e-3, alt


def test_branch_joining_two_hopf_points_ends_at_the_second(lugre):
    """P0 at Kc = 0.5, T = 1: the cycles born at the lower Hopf point die at the upper one; both ends
    are the Hopf points of the characteristic equation (hopf_points, Newton to 1e-10)."""
    from codegen.analysis.hopf import hopf_points
    prm = {"Kc": 0.5, "T": 1.0}
    pts = hopf_points(lugre, prm, "v_b", (0.05, 3.0))
    assert len(pts) == 2
    b = orbit_branch(lugre, prm, "v_b", (0.05, 3.0), start=pts[0], intervals=20, max_points=150)
    assert b.status == "ok" and "reached the Hopf point" in b.reason, b.reason
    hopf = [s for s in b.special_points if s.kind == "hopf"]
    assert len(hopf) == 2 and all(s.located for s in hopf)
    for s, hp in zip(hopf, pts):
        assert s.value == pytest.approx(hp.value, abs=1e-9)
    assert len(b.points) < 150


# ---- the period-2 branch switched onto at the window's lower end (orbit_branch(start=<period doubling>))

_P2: dict = {}


def _period_two(model):
    """The period-2 branch from the lower end of the window, up to just past its own period doubling."""
    if not _P2:
        pd = _branch(model, 60).specials("period_doubling")[0]
        _P2["b"] = orbit_branch(model, KC0, "v_b", (0.789, 0.7942), start=pd, max_points=80)
    return _P2["b"]


def _maxima(x: np.ndarray) -> np.ndarray:
    k = np.where((x[1:-1] > x[:-2]) & (x[1:-1] >= x[2:]))[0] + 1
    return x[k]


def test_period_two_cycle_vs_simulation(lugre):
    """Inside the window (v_b = 0.7905) the stable period-2 cycle of the switched branch is the attractor
    a simulation from rest settles on: the same period (to 1e-6: the collocation's period agrees with
    shooting to 1e-8, the simulation's crossing times at rtol 1e-10 to ~1e-8) and the same two
    alternating maxima of x (to 1e-5: both sampled at 1e-3 of the period, where the parabola at a
    maximum is off by ~1e-6)."""
    b = _period_two(lugre)
    assert b.start["kind"] == "period_doubling" and b.status == "ok", b.reason
    v = 0.7905
    stable = [q for q in orbits_at(lugre, [b], v) if q.stability == "stable"]
    assert len(stable) == 1
    o = stable[0]
    assert o.trivial_error <= 1e-6 and o.orbit.intervals == 120
    s = np.linspace(0.0, 1.0, 12001)
    x_orb = o.orbit(s)[:, 0]
    t_end = 3000.0
    r = codegen.integrate(lugre, {"Kc": 0.0, "v_b": v}, (0.0, t_end), [1.0, 0.0, 0.0], rtol=1e-10, atol=1e-12,
                          dense_output=True)
    assert r.success, r.message
    t = np.linspace(t_end - 4 * o.period, t_end, 48001)
    x = r.sol(t)[0]
    xm = 0.5 * (x.max() + x.min())
    up = np.where((x[:-1] < xm) & (x[1:] >= xm))[0]
    tc = t[up] + (xm - x[up]) / (x[up + 1] - x[up]) * (t[1] - t[0])
    assert (tc[-1] - tc[-3]) == pytest.approx(o.period, rel=1e-6)
    m_sim = np.sort(_maxima(x)[-2:])
    m_orb = np.sort(_maxima(np.concatenate([x_orb, x_orb[1:3]])))
    assert len(m_orb) == 2 and abs(m_orb[1] - m_orb[0]) > 1e-3       # period 2, not a doubled cycle
    assert np.max(np.abs(m_sim - m_orb)) < 1e-5, (m_sim, m_orb)


def test_period_four_onset_vs_shooting(lugre):
    """The period doubling of the period-2 cycles (onset of period 4) is located (multiplier -1 to
    1e-6, trivial multiplier within 1e-6 on its own mesh) and brackets the ODE shooting's: shooting of
    the period-2 orbit (piecewise between the kinks, ``ode_shooting``) at ``d_2 -+ 1e-5`` gives a real
    multiplier on either side of -1."""
    b = _period_two(lugre)
    pds = [s for s in b.specials("period_doubling") if "end_of" not in s.info]
    assert len(pds) == 1 and pds[0].located, [(s.value, s.status) for s in pds]
    d2 = pds[0]
    assert abs(d2.info["multiplier_re"] + 1) <= 1e-6 and d2.info["trivial_multiplier_error"] <= 1e-6
    assert b.start["value"] < d2.value
    signs = []
    for dv in (-END_TOL, END_TOL):
        o = [q for q in orbits_at(lugre, [b], d2.value + dv) if q.period > 12][0]
        _, rest = _reference(lugre, o.orbit)
        real = rest[np.abs(rest.imag) < 1e-9]
        signs.append(np.sign(-real.real.min() - 1) if len(real) else 0.0)
    assert signs[0] * signs[1] < 0, (d2.value, signs)


def test_stiff_bristles_flag_uncertain_points(lugre):
    """At sigma0 = 1e5 the stick phase past grazing is a boundary layer the 60-interval mesh does not
    resolve: points whose trivial multiplier misses trivial_tol are reported "uncertain" (no stable /
    unstable verdict), with their accuracy; the accuracy is that of the reported orbit (recomputed)."""
    from codegen.analysis.orbits.floquet import multipliers, split_multipliers
    from codegen.build.extension import extension_for_model
    b = orbit_branch(lugre, {"Kc": 0.0, "sigma0": 1e5}, "v_b", BOUNDS, intervals=60, max_points=34)
    tol = b.settings["trivial_tol"]
    bad = [p for p in b.points if not p.trivial_error <= tol]
    assert bad, "the stiff case no longer exercises the flag: a larger sigma0 or fewer intervals"
    ext = extension_for_model(lugre)
    for p in b.points:
        err = abs(split_multipliers(multipliers(ext, lugre, p.orbit))[0] - 1)
        assert err == pytest.approx(p.trivial_error, rel=1e-6, abs=1e-13)
        js = p.to_json()
        assert js["trivial_multiplier_error"] == p.trivial_error
        if p.trivial_error > tol:
            assert p.stable is None and js["stability"] == "uncertain"
        else:
            assert p.stable in (True, False) and js["stability"] in ("stable", "unstable")
