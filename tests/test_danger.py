"""The danger zone: fold curves from every subcritical Hopf segment, their ends, dense output, labels.

The user model is written here: a delayed velocity feedback oscillator with a
destabilising cubic and a stabilising quintic damping,

    x'' + 2 zeta x' + x = k x'(t - tau) + a x'^3 - b x'^5,

whose characteristic equation ``lam^2 + 2 zeta lam + 1 - k lam e^{-lam tau} = 0``
is checked in closed form on the traced Hopf curve.  The cubic term feeds
energy into small cycles (first-order averaging: ``r' = -D r / 2 + 3 a r^3 / 8
- 5 b r^5 / 16`` with ``D`` the net linear damping), so the Hopf bifurcation
is subcritical, and the quintic one removes it from large cycles, so the
branch folds back (``D_fold = 9 a^2 / (40 b)``).  In the plane ``(tau, k)``
the whole Hopf curve of the box is subcritical and there is no generalised
Hopf point: the bistable zone must come from the segment itself.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import codegen
from codegen.analysis.criticality import criticality_along
from codegen.analysis.orbits.danger import danger_zone
from codegen.analysis.orbits.fold_curves import fold_curve
from codegen.model import DDEModel, Param, delayed_symbol, param_symbol, state_symbol
from codegen.models import friction_oscillator

_x, _v = state_symbol("x"), state_symbol("v")
_zeta, _k, _a, _b = (param_symbol(s) for s in ("zeta", "k", "a", "b"))
DZ = DDEModel("dz_vfb_osc", states=["x", "v"],
              params=[Param("zeta", 0.1), Param("k", 0.1), Param("a", 1.0), Param("b", 2.0),
                      Param("tau", 0.5)],
              delays=["tau"],
              rhs=[_v, -2 * _zeta * _v - _x + _k * delayed_symbol("v", "tau") + _a * _v**3 - _b * _v**5])
DZ_BOX = (("tau", 0.1, 1.0), ("k", 0.0, 0.5))
P0_BOX = (("v_b", 0.05, 1.5), ("Kc", 0.0, 0.5))
LUGRE = friction_oscillator("lugre")


@pytest.fixture(scope="module")
def dz_chart():
    return danger_zone(DZ, {}, *DZ_BOX, labels=12, intervals=16)


@pytest.fixture(scope="module")
def p0_chart():
    return danger_zone(LUGRE, {"T": 1.0}, *P0_BOX, labels=10)


def _settled_amplitude(params: dict, x0: float, t_end: float = 300.0) -> float:
    """Peak-to-peak of x over the last 50 time units, from a constant past (x0, 0)."""
    r = codegen.integrate(DZ, params, (0.0, t_end), [x0, 0.0], rtol=1e-8,
                          t_eval=np.linspace(t_end - 50.0, t_end, 2001))
    assert r.success, r.message
    return float(np.ptp(r.y[0]))


def test_whole_subcritical_hopf_curve_gives_a_bistable_zone_confirmed_by_simulation(dz_chart):
    ch = dz_chart
    vals = DZ.resolve({})
    # the traced Hopf curve solves the characteristic equation (closed form), and is subcritical throughout
    assert len(ch.hopf_curves) == 1
    c = ch.hopf_curves[0]
    lam = 1j * c.omega
    res = lam**2 + 2 * vals["zeta"] * lam + 1 - c.y * lam * np.exp(-lam * c.x)
    assert np.max(np.abs(res)) < 1e-8
    rb, gh = criticality_along(DZ, {}, c)
    assert gh == [] and np.all(rb > 0)
    # before: no generalised Hopf point, no fold curve, 0 % bistable
    assert len(ch.fold_curves) == 1 and ch.fold_curves[0].complete
    assert ch.fractions["bistable"] > 0.05 and np.any(ch.regions == 1)
    assert not ch.incomplete, ch.notes
    # a point labelled bistable: the middle of the bistable run of the middle column
    j = int(np.argmin(np.abs(ch.gx - 0.55)))
    rows = np.nonzero(ch.regions[:, j] == 1)[0]
    assert len(rows) >= 2
    kb = float(ch.gy[rows[len(rows) // 2]])
    pb = {"tau": float(ch.gx[j]), "k": kb}
    assert _settled_amplitude(pb, 0.01) < 1e-4                    # a small disturbance dies out
    assert _settled_amplitude(pb, 1.5) > 0.5                      # a large one ends on a cycle
    # a point of the same column labelled equilibrium, below the fold curve: no cycle to end on
    below = [i for i in range(rows[0]) if ch.regions[i, j] == 0]
    assert below
    pe = {"tau": float(ch.gx[j]), "k": float(ch.gy[below[-1]])}
    assert _settled_amplitude(pe, 1.5) < 1e-4


def test_labels_where_the_fold_curve_leaves_the_box(dz_chart):
    """The fold curve leaves through the left and right edges: every stable grid point between it and
    the Hopf curve is bistable, also on rows that cross neither curve (the fold orbits at the point
    give the side: between the fold and the Hopf curve of each column)."""
    ch = dz_chart
    f = ch.fold_curves[0]
    assert f.end_kinds == ["box_edge", "box_edge"]
    assert {round(float(f.x[0]), 12), round(float(f.x[-1]), 12)} == {0.1, 1.0}   # Newton points on the edges
    # first-order averaging at a small delay, where k v(t - tau) ~ k cos(tau) v (omega ~ 1): the fold
    # is at a net damping 2 zeta - k cos(tau) = 9 a^2 / (40 b); averaging errs by O(eps^2) relative,
    # eps ~ 0.2 the size of the damping terms, so 5 % is a safe bound
    (kf0, _, _), = f.crossings(x=0.1)
    assert kf0 == pytest.approx((0.2 - 9 / 80) / math.cos(0.1), rel=0.05)
    c = ch.hopf_curves[0]
    for j, tau in enumerate(ch.gx):
        kf = f.at(x=float(tau))
        assert len(kf) == 1 and kf[0].converged
        order = np.argsort(c.x)
        kh = float(np.interp(tau, c.x[order], c.y[order]))
        for i, k in enumerate(ch.gy):
            if ch.regions[i, j] == 2:
                continue
            want = 1 if kf[0].y < k < kh else 0
            if min(abs(k - kf[0].y), abs(k - kh)) > 1e-3:            # not on a curve
                assert ch.regions[i, j] == want, (tau, k)


def test_p0_danger_command_over_the_whole_box_ends_at_the_generalised_hopf_point(capsys):
    """The command that ended in `fold Newton diverges` runs; its fold curve ends on the edge Kc = 0
    and at the generalised Hopf point of criticality_along, where the fold amplitude vanishes."""
    from codegen.cli.danger import main
    assert main(["--x", "v_b", "0.05", "1.5", "--y", "Kc", "0", "0.5", "--set", "T=1", "--labels", "10",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert len(out["fold_curves"]) == 1 and out["incomplete"] is False
    f = out["fold_curves"][0]
    assert f["end_kinds"] == ["box_edge", "generalised_hopf"]
    assert f["y"][0] == pytest.approx(0.0, abs=1e-12)
    # the generalised Hopf point, independently: Re beta = 0 on the Hopf curves of the chart
    vals = LUGRE.resolve({"T": 1.0})
    chart = codegen.stability_chart(LUGRE, vals, *P0_BOX, labels=10)
    ghs = [g for c in chart.curves for g in criticality_along(LUGRE, vals, c)[1]]
    assert len(ghs) == 1
    g = ghs[0]
    x, y, a = np.array(f["x"]), np.array(f["y"]), np.array(f["peak_to_peak"])
    assert (x[-1], y[-1]) == pytest.approx((g.x, g.y), abs=1e-12)
    d = np.hypot((x[:-1] - g.x) / 1.45, (y[:-1] - g.y) / 0.5)     # box units, Newton points only
    assert d[-1] < 5e-3
    # near a generalised Hopf point the fold amplitude squared grows linearly with the distance
    # (Bautin normal form): extrapolated from the last three Newton points it vanishes at g
    slope, icpt = np.polyfit(d[-3:], a[-4:-1] ** 2, 1)
    assert abs(icpt) < 0.02 * a[-4] ** 2
    # it never doubles back (before: traced down again past the generalised Hopf point)
    ch = np.diff(np.c_[x / 1.45, y / 0.5], axis=0)
    assert np.all(np.sum(ch[1:] * ch[:-1], axis=1) > 0)


def test_fold_curve_at_matches_a_one_parameter_fold(p0_chart):
    """at(y=...) (Newton on the fold system at Kc fixed) against the fold of a cycle branch in v_b at
    that Kc (pseudo-arclength + Illinois on the tangent: an independent computation).  Both use 30
    intervals of degree 4 on meshes adapted to their own orbits; their discretisation errors are
    about 1.5e-10 in v_b (30 against 60 intervals, measured), so they must agree to 1e-8.  The dense
    curve (Hermite) must give the same crossing to 1e-6."""
    f = p0_chart.fold_curves[0]
    assert f.dense_error < 1e-6
    for kc in (0.05, 0.17):
        pts = f.at(y=kc)
        assert len(pts) == 1 and pts[0].converged
        b = codegen.orbit_branch(LUGRE, {"T": 1.0, "Kc": kc}, "v_b", (0.5, 1.2), intervals=30,
                                 stop_at_fold=True)
        assert pts[0].x == pytest.approx(b.folds()[0].value, abs=1e-8)
        (xh, _, side), = f.crossings(y=kc)
        assert xh == pytest.approx(pts[0].x, abs=1e-6)
        assert side == -1               # the fold's cycles lie towards the Hopf point (smaller v_b)
        assert b.points[-1].value < b.folds()[0].value


def test_fold_curve_without_the_generalised_hopf_point_does_not_run_through_it(p0_chart):
    f = p0_chart.fold_curves[0]
    c = fold_curve(LUGRE, f.orbits[3], *P0_BOX, direction=1)
    assert c.end_kinds == ["start", "generalised_hopf_unlisted"]
    g = p0_chart.generalised_hopf[0]
    assert math.hypot((c.x[-1] - g.x) / 1.45, (c.y[-1] - g.y) / 0.5) < 0.02


@pytest.mark.parametrize("kw, name", [
    ({"params": {"T": 5.0}}, "params"), ({"params": {"T": float("nan")}}, "T"),
    ({"params": {"nope": 1.0}}, "nope"), ({"step": 0.0}, "step"), ({"step": -1.0}, "step"),
    ({"max_points": 0}, "max_points"), ({"adapt_every": 0}, "adapt_every"),
    ({"adapt_every": -2}, "adapt_every"), ({"direction": 2}, "direction"),
])
def test_fold_curve_rejects_bad_arguments(p0_chart, kw, name):
    orb = p0_chart.fold_curves[0].orbits[0]
    with pytest.raises(ValueError, match=name):
        fold_curve(LUGRE, orb, *P0_BOX, **kw)


def test_fold_curve_rejects_the_same_parameter_twice(p0_chart):
    orb = p0_chart.fold_curves[0].orbits[0]
    with pytest.raises(ValueError, match="two different parameters"):
        fold_curve(LUGRE, orb, ("Kc", 0, 0.5), ("Kc", 0, 0.5))


@pytest.mark.parametrize("kw, name", [
    ({"intervals": 3}, "intervals"), ({"offset": float("nan")}, "offset"), ({"offset": 0.0}, "offset"),
    ({"verify": -1}, "verify"), ({"labels": 1}, "labels"), ({"margin": float("inf")}, "margin"),
])
def test_danger_zone_rejects_bad_arguments(kw, name):
    with pytest.raises(ValueError, match=name):
        danger_zone(LUGRE, {"T": 1.0}, *P0_BOX, **kw)


def test_one_fold_curve_serving_two_subcritical_segments_is_traced_once():
    """(Kc, T) at v_b = 0.7: the box cuts the one subcritical Hopf curve into two; the fold curve of
    both stays inside, so the second segment's fold lies on the curve traced from the first."""
    ch = danger_zone(LUGRE, {"v_b": 0.7}, ("Kc", 0.085, 1.0), ("T", 0.1, 3.0), labels=8, intervals=16)
    assert len(ch.hopf_curves) == 2 and len(ch.segments) == 2
    assert len(ch.fold_curves) == 1 and ch.fold_curves[0].complete and not ch.incomplete
    f = ch.fold_curves[0]
    for seg in ch.segments:
        kc, t_fold = seg["fold"]      # the fold of the branch in T at that Kc (orbit_branch)
        # two discretisations with 16 intervals on meshes adapted to their own orbits: 1e-6 is loose
        assert min(abs(p.y - t_fold) for p in f.at(x=kc)) < 1e-6


def test_a_curve_cut_short_says_so(p0_chart):
    """A curve stopped before its natural end is reported incomplete, with the reason, not raised."""
    f = p0_chart.fold_curves[0]
    c = fold_curve(LUGRE, f.orbits[5], *P0_BOX, max_points=3, generalised_hopf=p0_chart.generalised_hopf)
    assert "max_points" in c.end_kinds and not c.complete
    assert any("max_points = 3" in e for e in c.ends)
    assert c.to_json()["complete"] is False


def test_danger_zone_plane_defaults_only_for_the_friction_oscillator():
    """No friction box for other models: the declared plane, else x and y are required."""
    with pytest.raises(ValueError, match="x is required"):
        codegen.danger_zone("linear_dde", {})
    with pytest.raises(ValueError, match="no parameter 'v_b'|unknown parameter 'v_b'|'v_b'"):
        codegen.danger_zone("linear_dde", {}, ("v_b", 0.3, 1.2), ("a", 0.0, 1.0))
