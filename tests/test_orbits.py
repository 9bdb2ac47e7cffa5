"""Periodic orbits: each test against something independent of the collocation code.

Tolerances: the collocation error of a smooth orbit is O(h^(d+1)) (Engelborghs
et al. 2000); with d = 4 and the adapted meshes used here it is far below the
1e-4 asked of the comparisons with simulation, which are limited by the
simulation (rtol 1e-10) and by the kink of the stick-slip orbits (grazing:
the local order drops to 1 in the interval holding the kink, whose width the
mesh adaptation shrinks).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import codegen
from codegen.analysis.orbits import Orbit, OrbitSolveError, orbit_branch
from codegen.analysis.orbits.collocation import assemble, correct, uniform_mesh
from codegen.analysis.orbits.floquet import multipliers
from codegen.build.extension import extension_for_model
from codegen.cli.orbits import orbits_at
from codegen.models import get_model

HOPF_P0 = 0.7385559482          # subcritical Hopf point of P0 at Kc = 0 (hopf_points)


@pytest.fixture(scope="module")
def lugre():
    return get_model("friction_lugre")


@pytest.fixture(scope="module")
def branch0(lugre):
    """P0 at Kc = 0 from the subcritical Hopf point, through the fold, down the stick-slip branch."""
    return orbit_branch(lugre, {"Kc": 0.0}, "v_b", (0.6, 0.95), intervals=60)


def _simulated_cycle(model, params, u0, t_end=600.0, window=60.0):
    """Period (mean of the last upward crossings of x through its mid-range) and peak-to-peak of x."""
    r = codegen.integrate(model, params, (0.0, t_end), u0, rtol=1e-10, atol=1e-12, dense_output=True)
    assert r.success
    t = np.linspace(t_end - window, t_end, 600_001)
    x = r.sol(t)[0]
    xm = 0.5 * (x.max() + x.min())
    up = np.where((x[:-1] < xm) & (x[1:] >= xm))[0]
    # cubic-accurate crossing times from the dense output (secant refinement)
    tc = []
    for i in up:
        a, b = t[i], t[i + 1]
        for _ in range(30):
            fa, fb = r.sol(a)[0] - xm, r.sol(b)[0] - xm
            c = b - fb * (b - a) / (fb - fa)
            a, b = b, c
            if abs(b - a) < 1e-13:
                break
        tc.append(b)
    per = np.diff(tc)
    return float(np.mean(per[-4:])), float(np.ptp(x)), r


def test_branch_shape_p0(branch0):
    """The Kc = 0 branch: starts at the Hopf point, unstable, one fold, then stable; the grazing is passed."""
    b = branch0
    assert b.status == "ok", b.reason
    assert b.start["kind"] == "hopf" and b.start["value"] == pytest.approx(HOPF_P0, abs=1e-9)
    assert "reached the bound" in b.reason
    folds = b.folds()
    assert len(folds) == 1
    kinds = [s.kind for s in b.special_points]
    assert "grazing" in kinds
    assert not b.points[1].stable                       # the unstable cycle of a subcritical Hopf point
    assert b.points[-1].stable
    f = folds[0].value
    assert f > HOPF_P0
    # every point is a converged orbit with an accurate trivial multiplier
    assert all(p.trivial_error < 1e-3 for p in b.points)


def test_fold_is_mesh_independent(lugre, branch0):
    """The fold location on a coarser mesh agrees to 1e-8 (its orbit is smooth: collocation order)."""
    f60 = branch0.folds()[0].value
    b20 = orbit_branch(lugre, {"Kc": 0.0}, "v_b", (0.7, 0.95), intervals=20)
    assert b20.folds()[0].value == pytest.approx(f60, abs=1e-8)


def test_stable_branch_matches_simulation(lugre, branch0):
    """Period and peak-to-peak of stable cycles vs long simulations, 1e-4 relative."""
    for v in (0.81, 0.7):
        orbs = [o for o in orbits_at(lugre, [branch0], v) if o.stable]
        assert len(orbs) == 1
        o = orbs[0]
        u0 = o.orbit(0.0)[0]
        P, ptp, _ = _simulated_cycle(lugre, o.orbit.params, u0)
        assert o.period == pytest.approx(P, rel=1e-4)
        assert o.peak_to_peak["x"] == pytest.approx(ptp, rel=1e-4)


def test_leading_multiplier_vs_decay(lugre, branch0):
    """The leading nontrivial multiplier of a stable cycle vs the decay of a perturbation per period."""
    o = [q for q in orbits_at(lugre, [branch0], 0.81) if q.stable][0]
    mu = sorted(o.multipliers, key=lambda z: abs(z - 1))[1]
    assert abs(mu.imag) < 1e-12 and 0 < mu.real < 1
    u0 = o.orbit(0.0)[0] + np.array([1e-3, 0.0, 0.0])
    r = codegen.integrate(lugre, o.orbit.params, (0.0, 40 * o.period), u0, rtol=1e-11, atol=1e-13,
                          dense_output=True)
    # the deviation on the section v = 0 (upward) contracts by mu per return
    t = np.linspace(0, 40 * o.period, 2_000_001)
    u = r.sol(t)
    v = u[1]
    idx = np.where((v[:-1] < 0) & (v[1:] >= 0))[0]
    xs = u[0][idx] - v[idx] * (u[0][idx + 1] - u[0][idx]) / (v[idx + 1] - v[idx])
    d = np.abs(np.diff(xs))
    ratios = d[6:30] / d[5:29]
    # the ratio approaches mu as the deviation shrinks (nonlinear terms O(deviation))
    assert np.median(ratios[-8:]) == pytest.approx(mu.real, rel=1e-3)


def test_unstable_cycle_vs_shooting(lugre, branch0):
    """At Kc = 0 the model is an ODE: shooting with solve_ivp (Radau, rtol 1e-11), multipliers included."""
    from scipy.integrate import solve_ivp
    o = [q for q in orbits_at(lugre, [branch0], 0.78) if not q.stable][0]
    ext = extension_for_model(lugre.name)
    prm = o.orbit.params
    p = np.array([prm[k] for k in lugre.param_names])
    ud = np.zeros(3)

    def f(t, y):
        return np.frombuffer(ext.kernel(lugre.name, "rhs", 0.0, np.ascontiguousarray(y), ud, p), float)

    def fv(t, Y):
        y = Y[:3]
        A = np.frombuffer(ext.kernel(lugre.name, "jac_u", 0.0, np.ascontiguousarray(y), ud, p),
                          float).reshape(3, 3)
        return np.concatenate([f(t, y), (A @ Y[3:].reshape(3, 3)).ravel()])

    def jv(t, Y):
        y = Y[:3]
        A = np.frombuffer(ext.kernel(lugre.name, "jac_u", 0.0, np.ascontiguousarray(y), ud, p),
                          float).reshape(3, 3)
        J = np.zeros((12, 12))
        J[:3, :3] = A
        J[3:, 3:] = np.kron(A, np.eye(3))        # the second derivatives are left out (Newton only)
        return J

    # shooting: unknowns (x0, z0, P) with v0 = 0 on the section; start 1e-3 off the collocation orbit
    s = np.linspace(0, 1, 4001)
    uu = o.orbit(s)
    k = int(np.argmin(np.abs(uu[:, 1]) + 10 * (np.gradient(uu[:, 1]) < 0)))
    y0 = uu[k].copy()
    y0[1] = 0.0
    y0[0] += 1e-3
    P = o.period * (1 + 1e-4)
    for _ in range(8):
        sol = solve_ivp(fv, (0, P), np.concatenate([y0, np.eye(3).ravel()]), method="Radau",
                        rtol=1e-11, atol=1e-13, jac=jv)
        yP = sol.y[:3, -1]
        M = sol.y[3:, -1].reshape(3, 3)
        F = yP - y0
        Jm = np.column_stack([(M - np.eye(3))[:, 0], (M - np.eye(3))[:, 2], f(0, yP)])
        dx = np.linalg.solve(Jm, -F)
        y0[0] += dx[0]
        y0[2] += dx[1]
        P += dx[2]
        if np.max(np.abs(dx)) < 1e-11:
            break
    mu_shoot = np.sort(np.abs(np.linalg.eigvals(M)))[::-1]
    assert o.period == pytest.approx(P, rel=1e-8)
    mu_col = np.sort(np.abs(o.multipliers))[::-1][:2]
    np.testing.assert_allclose(mu_col, mu_shoot[:2], rtol=1e-6)


def test_amplitude_vs_mms_first_order(lugre, branch0):
    """Near the Hopf point the amplitude approaches the MMS law, the relative error O(delta)."""
    from codegen.analysis.criticality import mms_coefficients
    from codegen.analysis.hopf import hopf_points
    hp = hopf_points(lugre, {"Kc": 0.0}, "v_b", (0.7, 0.8))[0]
    c = mms_coefficients(lugre, hp.params, "v_b", hp.omega)
    assert c.kind == "subcritical" and c.side == 1
    errs = []
    deltas = [2e-4, 4e-4, 8e-4]
    for dl in deltas:
        o = orbits_at(lugre, [branch0], hp.value + dl)[0]
        pred = c.amplitude_coefficient * math.sqrt(dl)
        errs.append(abs(o.peak_to_peak["x"] / 2 - pred) / pred)
    orders = np.log2(np.array(errs[1:]) / np.array(errs[:-1]))
    assert errs[0] < 0.05
    assert np.all((orders > 0.7) & (orders < 1.3)), (errs, orders)


def test_wright_small_orbits_closed_form():
    """Wright's equation: y ~ sqrt(40/(3 pi - 2)) sqrt(a - pi/2) cos(pi t / 2), period -> 4 at a = pi/2."""
    m = get_model("wright")
    b = orbit_branch(m, {}, "a", (1.2, 1.9), intervals=20)
    assert b.start["value"] == pytest.approx(math.pi / 2, abs=1e-10)
    c = math.sqrt(40 / (3 * math.pi - 2))
    errs = []
    deltas = [1e-3, 2e-3, 4e-3, 8e-3]
    for dl in deltas:
        o = orbits_at(m, [b], math.pi / 2 + dl)[0]
        assert o.stable
        assert o.period == pytest.approx(4.0, rel=5 * dl)
        pred = c * math.sqrt(dl)
        errs.append(abs(o.peak_to_peak["y"] / 2 - pred) / pred)
    errs = np.array(errs)
    assert errs.max() < 3e-3
    # first order in delta: err/delta roughly constant (within a factor 1.5)
    r = errs / np.array(deltas)
    assert r.max() / r.min() < 1.5


def test_collocation_order_convergence_study():
    """Mesh refinement on Wright's (smooth) orbit: observed order of the period error >= d + 1 - 1/2."""
    m = get_model("wright")
    ext = extension_for_model(m.name)
    b = orbit_branch(m, {}, "a", (1.2, 1.9), intervals=20)
    start = orbits_at(m, [b], 1.8)[0].orbit

    def period(L, d):
        mesh = uniform_mesh(L)
        s = (mesh[:-1, None] + (np.arange(d) / d)[None, :] * np.diff(mesh)[:, None]).ravel()
        o, _ = correct(ext, m, Orbit(start.params, mesh, d, start(s), start.period), tol=1e-13, maxiter=30)
        return o.period

    ref = period(160, 6)
    for d, Ls in ((2, (20, 40, 80)), (3, (10, 20, 40, 80)), (4, (10, 20, 40))):
        e = np.array([abs(period(L, d) - ref) for L in Ls])
        order = np.polyfit(np.log(Ls), np.log(e), 1)[0]
        assert -order >= d + 1 - 0.5, (d, e, order)


def test_exact_jacobian_matches_differences(lugre, branch0):
    """The C Jacobian (profile, period, parameter) against central differences of the C residual."""
    o = [q for q in orbits_at(lugre, [branch0], 0.78) if not q.stable][0].orbit
    prm = dict(o.params, Kc=0.3)             # a delayed coupling, so jac_ud matters
    ext = extension_for_model(lugre.name)
    p = np.array([prm[k] for k in lugre.param_names])
    iv = lugre.param_names.index("T")        # the delay itself as the parameter
    a = assemble(ext, lugre, p, o.mesh, o.degree, o.profile, o.period, iv)
    Ld = len(o.profile)
    J = a.periodic_matrix(Ld, 3).toarray()
    rng = np.random.default_rng(1)
    dy = rng.standard_normal(o.profile.shape) * 1e-6
    eps = 1.0

    def res(y, P, pp):
        return assemble(ext, lugre, pp, o.mesh, o.degree, y, P, -1, jacobian=False).res
    fd = (res(o.profile + eps * dy, o.period, p) - res(o.profile - eps * dy, o.period, p)) / 2
    np.testing.assert_allclose(J @ dy.ravel(), fd, atol=1e-9 * np.max(np.abs(fd)) + 1e-14)
    h = 1e-6
    fdP = (res(o.profile, o.period + h, p) - res(o.profile, o.period - h, p)) / (2 * h)
    np.testing.assert_allclose(a.dP, fdP, atol=1e-6 * np.max(np.abs(fdP)))
    p1, p2 = p.copy(), p.copy()
    p1[iv] += h
    p2[iv] -= h
    fdp = (res(o.profile, o.period, p1) - res(o.profile, o.period, p2)) / (2 * h)
    np.testing.assert_allclose(a.dpar, fdp, atol=1e-6 * np.max(np.abs(fdp)))
    ivb = lugre.param_names.index("v_b")
    a2 = assemble(ext, lugre, p, o.mesh, o.degree, o.profile, o.period, ivb)
    p1, p2 = p.copy(), p.copy()
    p1[ivb] += h
    p2[ivb] -= h
    fdv = (res(o.profile, o.period, p1) - res(o.profile, o.period, p2)) / (2 * h)
    np.testing.assert_allclose(a2.dpar, fdv, atol=1e-6 * np.max(np.abs(fdv)))


def test_delay_longer_than_period():
    """Wright's equation with the delay 2.5 periods long: the orbit solves y' = -a y(t - T)(1 + y)."""
    m = get_model("wright")
    # T = 1 + 4k/(...): for T -> T + P the same orbit solves the equation; use the a = 1.8 orbit, P ~ 4.18
    b = orbit_branch(m, {}, "a", (1.2, 1.9), intervals=20)
    o = orbits_at(m, [b], 1.8)[0].orbit
    P = o.period
    T2 = 1.0 + 2 * P                          # the delay exceeds the period twice
    ext = extension_for_model(m.name)
    o2, _ = correct(ext, m, Orbit(dict(o.params, T=T2), o.mesh, o.degree, o.profile.copy(), P))
    assert o2.period == pytest.approx(P, rel=1e-10)
    mu1 = multipliers(ext, m, o)
    mu2 = multipliers(ext, m, o2)
    # the same solution; the trivial multiplier is 1 in both discretisations
    assert min(abs(mu1 - 1)) < 1e-6 and min(abs(mu2 - 1)) < 1e-6


def test_start_from_simulation_matches_branch(lugre, branch0):
    """A branch started from a simulated stick-slip attractor meets the Hopf-started branch."""
    from codegen.analysis.orbits import from_simulation
    o = from_simulation(lugre, {"Kc": 0.0, "v_b": 0.7}, t_end=300, intervals=60)
    ref = [q for q in orbits_at(lugre, [branch0], 0.7) if q.stable][0]
    assert o.period == pytest.approx(ref.period, rel=1e-6)
    b = orbit_branch(lugre, {"Kc": 0.0}, "v_b", (0.6, 0.72), start=o, max_points=6)
    assert b.start["kind"] == "orbit" and len(b.points) >= 2


# ------------------------------------------------------------------ bad input

def test_bad_input(lugre):
    with pytest.raises(ValueError, match="vary"):
        orbit_branch(lugre, {"Kc": 0.0}, "nope", (0.5, 0.9))
    with pytest.raises(ValueError, match="unknown parameter"):
        orbit_branch(lugre, {"Kq": 0.0}, "v_b", (0.5, 0.9))
    with pytest.raises(ValueError, match="no Hopf point"):
        orbit_branch(lugre, {"Kc": 0.0}, "v_b", (1.5, 2.0))
    with pytest.raises(ValueError, match="not a Hopf point"):
        orbit_branch(lugre, {"Kc": 0.0}, "v_b", (0.5, 0.9), start=0.6)
    with pytest.raises(ValueError, match="intervals"):
        orbit_branch(lugre, {"Kc": 0.0}, "v_b", (0.5, 0.9), intervals=2)
    with pytest.raises(ValueError, match="intervals"):
        orbit_branch(lugre, {"Kc": 0.0}, "v_b", (0.5, 0.9), intervals=10**6)
    with pytest.raises(ValueError, match="degree"):
        orbit_branch(lugre, {"Kc": 0.0}, "v_b", (0.5, 0.9), degree=1)
    with pytest.raises(ValueError, match="bounds"):
        orbit_branch(lugre, {"Kc": 0.0}, "v_b", (0.9, 0.5))
    with pytest.raises(ValueError, match="start"):
        orbit_branch(lugre, {"Kc": 0.0}, "v_b", (0.5, 0.9), start="somewhere")


def test_newton_failure_is_an_error_not_an_orbit(lugre):
    """A guess far from any orbit: OrbitSolveError, never a non-converged orbit."""
    prm = lugre.resolve({"Kc": 0.0, "v_b": 0.7})
    mesh = uniform_mesh(20)
    y = np.random.default_rng(0).standard_normal((80, 3)) * 5
    with pytest.raises(OrbitSolveError):
        correct(extension_for_model(lugre.name), lugre, Orbit(prm, mesh, 4, y, 3.0), maxiter=6)
    with pytest.raises(ValueError, match="mesh"):
        extension_for_model(lugre.name).orbit_assemble(
            lugre.name, np.zeros(11), np.array([0.0, 0.7, 0.5, 1.0]), 4, np.zeros(36), 1.0, -1, True)
    with pytest.raises(ValueError, match="period"):
        extension_for_model(lugre.name).orbit_assemble(lugre.name, np.zeros(11), uniform_mesh(3), 4,
                                                       np.zeros(36), -1.0, -1, True)


def test_cli_orbits_json(capsys):
    from codegen.cli import main
    rc = main(["orbits", "--vary", "v_b", "--range", "0.7", "0.95", "--set", "Kc=0", "--json",
               "--intervals", "20", "--at", "0.8"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    br = out["branches"][0]
    assert br["start"]["kind"] == "hopf"
    pt = br["points"][0]
    assert {"value", "period", "peak_to_peak", "stable", "multipliers"} <= set(pt)
    assert set(pt["peak_to_peak"]) == {"x", "v", "z"}
    kinds = {s["kind"] for s in br["special_points"]}
    assert {"hopf", "fold"} <= kinds
    at = out["at"][0]
    assert at["value"] == 0.8 and len(at["orbits"]) == 2
    assert sorted(o["stable"] for o in at["orbits"]) == [False, True]
    rc = main(["orbits", "--vary", "v_b", "--range", "1.5", "2", "--set", "Kc=0", "--json"])
    assert rc == 0
    assert json.loads(capsys.readouterr().out)["branches"] == []
    assert main(["orbits", "--vary", "nope", "--range", "0.5", "0.9"]) == 2


@pytest.fixture(scope="module")
def stick_slip_orbit(lugre):
    from codegen.analysis.orbits.branch import from_simulation
    return from_simulation(lugre, {"Kc": 0.0, "v_b": 0.76}, intervals=120)


def test_stick_slip_multipliers_vs_monodromy(lugre, stick_slip_orbit):
    """A cycle with stick phases against the monodromy matrix of the ODE (Kc = 0; peers.ode_monodromy,
    LSODA rtol 1e-10).  Mesh points sit on the switching times (v_r = 0), so no polynomial spans the
    |v_r| kink.  Convergence study (intervals: error of |mu_2|): with the snapped mesh 40: 9e-4,
    60: 1.8e-4, 120: 5e-7; before it, 60: 1.5e-2, 120: 1.1e-3 -- the tolerance 1e-5 at 120 bites."""
    from peers import ode_monodromy
    period, mu_ref = ode_monodromy({"Kc": 0.0, "v_b": 0.76})
    o = stick_slip_orbit
    mu = np.sort(np.abs(multipliers(extension_for_model(lugre.name), lugre, o)))[::-1]
    assert o.period == pytest.approx(period, rel=1e-8)
    assert mu[0] == pytest.approx(1.0, abs=1e-6)                      # the trivial multiplier
    assert mu[1] == pytest.approx(np.sort(np.abs(mu_ref))[::-1][1], rel=1e-5)


def test_mesh_points_on_the_switching_times(lugre, stick_slip_orbit):
    from codegen.analysis.orbits.collocation import snap_mesh
    from codegen.analysis.orbits.special import switching_times
    o = stick_slip_orbit
    ts = switching_times(lugre, o)
    assert len(ts) == 2                        # into and out of the stick phase
    h = float(np.mean(np.diff(o.mesh)))
    dist = np.min(np.abs(o.mesh[None, :] - ts[:, None]), axis=1)
    assert np.all(dist < 1e-3 * h)             # up to the drift of the last Newton correction
    # snap_mesh moves the nearest interior point, and skips a move that would crowd a neighbour
    mesh = uniform_mesh(10)
    np.testing.assert_array_equal(snap_mesh(mesh, [0.33]), np.r_[mesh[:3], 0.33, mesh[4:]])
    np.testing.assert_array_equal(snap_mesh(mesh, [0.01, 0.999]), mesh)


def test_danger_fractions_exact_along_rows(lugre):
    """The region shares of the danger chart come from exact row lengths, not the label grid.

    On a row Kc = const the unstable interval ends at the Hopf point (hopf_points, Newton: to
    1e-8) and the bistable one runs from there to the fold of cycles (a branch at that Kc,
    30 intervals; the chart's fold curve has 12 here, and the two folds differ by up to 3e-4
    in v_b, measured)."""
    from codegen.analysis.charts import stability_chart
    from codegen.analysis.hopf import hopf_points
    from codegen.analysis.orbits.danger import danger_zone, region_fractions
    from codegen.analysis.raster import chart_raster
    box = (("v_b", 0.3, 1.2), ("Kc", 0.0, 0.5))
    ch = danger_zone(lugre, {"T": 1.0}, *box, labels=8, intervals=12)
    vals = lugre.resolve({"T": 1.0})
    r = chart_raster(lugre, vals, stability_chart(lugre, vals, *box, labels=8), nx=8, ny=100)
    frac, rows = region_fractions(r, ch.fold_curves, rows=True)
    assert sum(frac.values()) == pytest.approx(1.0, abs=1e-12)
    assert frac["bistable"] == pytest.approx(ch.fractions["bistable"], rel=1e-2)   # 100 vs 400 rows
    for j in (0, 30):
        y = float(r.ys[j])
        hp = hopf_points(lugre, dict(vals, Kc=y), "v_b", (0.6, 0.9))
        assert len(hp) == 1
        assert rows[j, 2] == pytest.approx(hp[0].value - 0.3, abs=1e-8)
        fold = codegen.orbit_branch(lugre, dict(vals, Kc=y), "v_b", (0.5, 1.2), intervals=30).folds()[0]
        assert rows[j, 1] == pytest.approx(fold.value - hp[0].value, abs=1e-3)
