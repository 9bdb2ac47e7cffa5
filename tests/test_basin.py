"""Basin stability: labels, fractions and margin against independent references.

* Labels at ``Kc = 0`` (the friction oscillator is then an ODE): each perturbation
  of a grid integrated by ``scipy.integrate.solve_ivp`` on the right-hand side
  written here from SPEC section 1.  The slow flow is planar (the bristle state is
  slaved to the belt), so the unstable cycle born at the subcritical Hopf point
  (radius about 0.26 in ``(x - x*, v)`` at ``v_b = 0.76``) separates the plane: a
  trajectory that reaches sticking (``v = v_b``) has left the basin for good, one
  that comes within 0.1 of the equilibrium has entered it for good.  Both are
  terminal events, so the reference needs no threshold on a late amplitude.
* Fractions: Wright's equation ``y' = -a y(t-1)(1 + y)`` with ``a <= 3/2`` takes
  every constant past ``y0 > -1`` to 0 (E. M. Wright, J. reine angew. Math. 194
  (1955) 66), and one below -1 diverges: the exact basin fraction of
  ``y0 ~ U(-2, 2)`` is 3/4.  Estimates from independent seeds must scatter
  like ``sqrt(p (1 - p) / n)`` at two sample sizes (a chi-square test).
* Margin: bisection by plain simulation (``codegen.integrate``, its own
  classification by the late distance to the equilibrium) along one ray.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.stats import chi2

import codegen
from codegen.analysis.basin import draw_perturbations, wilson_interval
from codegen.sweep.basin import basin_stability

LUGRE = codegen.models.friction_oscillator("lugre")
BISTABLE = {"Kc": 0.0, "v_b": 0.76}      # between the subcritical Hopf point and the fold of cycles


def _ode_label(p: dict, d: tuple[float, float]) -> str:
    """Reference label of ``(x* + dx, dv, z*)`` by the ODE of SPEC section 1 (Kc = 0)."""
    def g(vr):
        return p["mu_k"] + (p["mu_s"] - p["mu_k"]) * math.exp(-(vr / p["v_s"]) ** 2)

    def rhs(t, u):
        x, v, z = u
        vr = p["v_b"] - v
        dz = vr - p["sigma0"] * abs(vr) * z / g(vr)
        f = p["sigma0"] * z + p["sigma1"] * dz + p["sigma2"] * vr
        return [v, -2 * p["xi"] * v - x + p["N0"] * f, dz]

    xs = p["N0"] * (g(p["v_b"]) + p["sigma2"] * p["v_b"])

    def stick(t, u):
        return u[1] - p["v_b"]

    def near(t, u):
        return (u[0] - xs) ** 2 + u[1] ** 2 - 0.1 ** 2
    stick.terminal = near.terminal = True
    near.direction = -1
    # LSODA (stiff BDF): Radau at this tolerance needs 5-10x the time for the same events
    s = solve_ivp(rhs, (0.0, 3000.0), [xs + d[0], d[1], g(p["v_b"]) / p["sigma0"]], method="LSODA",
                  rtol=1e-9, atol=1e-12, events=[stick, near])
    if len(s.t_events[0]):
        return "cycle"
    return "equilibrium" if len(s.t_events[1]) else "undecided"


def test_labels_agree_with_an_independent_ode_integration():
    p = LUGRE.resolve(BISTABLE)
    grid = [(0.1, 0.1), (-0.1, 0.1), (-0.1, -0.1), (0.1, -0.1),            # norm 0.14
            (0.35, 0.1), (-0.1, 0.35), (-0.35, -0.1), (0.1, -0.35),          # norm 0.36
            (0.35, 0.35), (-0.35, -0.35)]                                    # norm 0.49
    pert = np.array([[a, b, 0.0] for a, b in grid])
    r = basin_stability(LUGRE, BISTABLE, perturbations=pert, margin_rays=0, workers=2)
    ours = [("cycle" if s.startswith("cycle") else s) for s in r.labels]
    ref = [_ode_label(p, d) for d in grid]
    assert "equilibrium" in ref and "cycle" in ref          # the grid straddles the basin boundary
    # a disagreement counts as a boundary sample only if the reference itself flips within 2 % of it
    for d, a, b in zip(grid, ours, ref):
        if a != b:
            flips = {_ode_label(p, (s * d[0], s * d[1])) for s in (0.98, 1.02)}
            assert len(flips) > 1, f"perturbation {d}: basin_stability {a}, ODE {b}"
    assert sum(a != b for a, b in zip(ours, ref)) <= 1
    assert r.fractions["equilibrium"] == pytest.approx(ours.count("equilibrium") / len(grid))


def test_fractions_scatter_like_one_over_sqrt_n_around_the_exact_basin():
    p, reps = 0.75, 16
    for n in (40, 160):
        est = np.array([basin_stability("wright", {"a": 1.0}, samples=n, amplitude=2.0, seed=s,
                                        t_settle=10.0, window=20.0, t_max=400.0, margin_rays=0,
                                        workers=2).fractions["equilibrium"]
                        for s in range(100 * n, 100 * n + reps)])
        # n * sum((p_hat - p)^2) / (p (1 - p)) is about chi-square with reps degrees of freedom
        stat = n * float(np.sum((est - p) ** 2)) / (p * (1 - p))
        assert chi2.ppf(0.0005, reps) < stat < chi2.ppf(0.9995, reps), (n, est)


def test_wilson_interval_and_the_apart_counts():
    lo, hi = wilson_interval(0, 10)
    assert lo == 0.0 and hi == pytest.approx(0.27753, abs=1e-5)      # 3.84 / 13.84
    r = basin_stability("wright", {"a": 1.0}, samples=60, amplitude=2.0, seed=3, t_settle=10.0, window=20.0,
                        t_max=400.0, margin_rays=0, workers=1)
    failed = r.count("failed")
    assert failed > 0 and r.status == "partial" and "counted apart" in r.message
    assert r.count("equilibrium") + failed == 60
    assert all(y0 < -1 for y0, lab in zip(_wright_pasts(60, 3), r.labels) if lab == "failed")


def _wright_pasts(n: int, seed: int) -> list[float]:
    return [float(d[0]) for d in draw_perturbations(codegen.get_model("wright"), np.array([2.0]), n,
                                                     "constant", seed, 1.0, 0.01)]


def test_unclassified_samples_are_counted_apart_never_in_a_class():
    # t_max too short for a decay from 0.1 at rate 0.0048: nothing can be classified
    r = basin_stability(LUGRE, BISTABLE, perturbations=[[0.1, 0.0, 0.0], [0.0, 0.1, 0.0]], t_settle=10.0,
                        window=20.0, t_max=50.0, workers=1)
    assert list(r.labels) == ["unsettled", "unsettled"]
    assert r.fractions["equilibrium"] == 0.0 and r.fractions["unsettled"] == 1.0
    assert r.margin is None and r.status == "partial"


def _escapes_by_simulation(d: np.ndarray, u_eq: np.ndarray) -> bool:
    r = codegen.integrate(LUGRE, BISTABLE, (0.0, 3000.0), u_eq + d, t_eval=np.linspace(2900.0, 3000.0, 2001))
    assert r.status == 0
    dist = np.hypot(r.y[0] - u_eq[0], r.y[1])
    assert dist.max() < 0.05 or dist.max() > 0.5, "reference not settled"
    return bool(dist.max() > 0.5)


def test_margin_against_bisection_by_simulation_along_one_ray():
    r = basin_stability(LUGRE, BISTABLE, samples=24, amplitude={"x": 0.6, "v": 0.6}, seed=5, margin_rays=1,
                        margin_tol=1e-3, workers=2)
    assert r.status == "ok" and r.margin is not None
    ray = r.rays[0]
    esc = [i for i, lab in enumerate(r.labels) if lab.startswith("cycle")]
    i = min(esc, key=lambda k: r.norms[k])
    assert r.margin_samples == pytest.approx(r.norms[i])
    assert ray["returned"] < r.margin == ray["escaped"] <= r.margin_samples
    d = r.offsets[i]
    assert d[2] == 0.0 and np.linalg.norm(d) == pytest.approx(r.norms[i])
    u_eq = r.equilibrium
    lo, hi = 0.0, 1.0
    for _ in range(8):                                   # to 0.4 % of the sample's norm
        s = 0.5 * (lo + hi)
        lo, hi = (lo, s) if _escapes_by_simulation(s * d, u_eq) else (s, hi)
    # the two brackets overlap (within the reference's width)
    assert lo * r.norms[i] <= ray["escaped"] and ray["returned"] <= hi * r.norms[i]
    # the cycle reached is the stick-slip one: the same in every escaping sample
    cyc = [a for a in r.attractors if a.label.startswith("cycle")]
    assert len(cyc) == 1 and cyc[0].ptp["x"] > 1.0 and 6.0 < cyc[0].period < 6.6


def test_smooth_pasts_keep_the_bound_and_have_exact_derivatives():
    amp = np.array([0.5, 0.2, 0.0])
    pasts = draw_perturbations(LUGRE, amp, 20, "smooth", 7, 1.0, 0.001)
    for ts, y, dy in pasts:
        assert np.all(np.abs(y) <= amp[:, None] * (1 + 1e-12))
        assert not np.any(y[2])
        fd = np.gradient(y, ts, axis=1, edge_order=2)
        np.testing.assert_allclose(dy[:, 5:-5], fd[:, 5:-5], atol=1e-4 * max(1.0, np.abs(dy).max()))
    sup = np.array([np.abs(y[0]).max() for _, y, _ in pasts])
    assert sup.min() < 0.25 < sup.max()                   # sup norms spread over (0, A)
    r = basin_stability(LUGRE, {"Kc": 0.5, "v_b": 0.6}, samples=4, amplitude={"x": 0.2, "v": 0.2},
                        history="smooth", margin_rays=0, workers=2)
    assert r.labels.tolist() == ["equilibrium"] * 4


@pytest.mark.parametrize("kw, name", [
    ({"samples": 0}, "samples"), ({"amplitude": -1.0}, "amplitude"), ({"amplitude": {"w": 1.0}}, "amplitude"),
    ({"history": "noisy"}, "history"), ({"t_max": 10.0}, "t_max"), ({"eq_tol": 0.0}, "eq_tol"),
    ({"perturbations": [[1.0, 0.0]]}, "perturbations"),
    ({"perturbations": [[np.nan, 0.0, 0.0]]}, "perturbations"),
    ({"workers": 0}, "workers"), ({"seed": -1}, "seed"), ({"scheduler": 3}, "scheduler"),
    ({"perturbations": [[0.1, 0, 0]], "history": "smooth"}, "history"), ({"margin_rays": -1}, "margin_rays"),
    ({"orbits": 3.0}, "orbits"), ({"orbits": [1.0]}, "orbits"),
])
def test_bad_input_names_the_parameter(kw, name):
    with pytest.raises(ValueError, match=name):
        basin_stability(LUGRE, BISTABLE, **kw)
    with pytest.raises(ValueError, match="v_b"):
        basin_stability(LUGRE, {"v_b": -1.0})


def test_reproduce_step_draws_and_reports_what_it_computed(tmp_path, monkeypatch):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.image as mpimg

    from codegen.paper import basin as step
    from codegen.paper.report import Report
    monkeypatch.setitem(step.SETTINGS, True, dict(a=16, b=8, b_vb=(0.6,), map=4, grid=(2, 2)))
    rep, files = Report(), []
    bs = step.basin_step(LUGRE, True, [], None, None, tmp_path, files, rep)
    assert sorted(files) == sorted(f"basin_{k}.{e}" for k in ("uncontrolled", "map") for e in ("png", "pdf"))
    img = mpimg.imread(tmp_path / "basin_map.png")[..., :3]
    assert (img < 0.9).any(axis=2).mean() > 0.03
    text = "\n".join(rep.lines)
    r, (c,) = bs["uncontrolled"], bs["controlled"]
    assert f"equilibrium {r.count('equilibrium')}/16" in text
    assert f"{c.count('equilibrium')} of 8 samples with |x - x*|, |v| <= 1 returned" in text
    nums = rep.numbers["basin_stability"]
    assert np.array(nums["map"]["fraction"]).shape == (2, 2)
    assert nums["uncontrolled"]["counts"] == {k: r.count(k) for k in r.fractions}


def test_early_stops_do_not_change_the_labels():
    kw = dict(samples=30, amplitude=2.0, seed=11, t_settle=10.0, window=20.0, t_max=400.0, margin_rays=0,
              workers=2)
    on = basin_stability("wright", {"a": 1.0}, **kw)
    off = basin_stability("wright", {"a": 1.0}, early_stop=False, **kw)
    assert on.labels.tolist() == off.labels.tolist()
    assert np.all(off.t_used[off.labels == "equilibrium"] > 350.0)     # run to t_max ...
    assert np.all(on.t_used[on.labels == "equilibrium"] < 200.0)       # ... or stopped early


def test_cycles_are_matched_to_continued_orbits_and_an_unstable_match_is_unsettled():
    from types import SimpleNamespace
    pert = [[0.1, 0.0, 0.0], [0.8, 0.0, 0.0], [0.0, -0.8, 0.0]]
    kw = dict(perturbations=pert, margin_rays=0, workers=1)
    plain = basin_stability(LUGRE, BISTABLE, **kw)
    assert plain.labels.tolist() == ["equilibrium", "cycle0", "cycle0"]
    cyc = plain.attractors[1]
    orbit = SimpleNamespace(period=cyc.period * 1.01, peak_to_peak={"x": cyc.ptp["x"] * 0.99}, stable=True)
    far = SimpleNamespace(period=cyc.period * 1.05, peak_to_peak={"x": cyc.ptp["x"]}, stable=True)
    r = basin_stability(LUGRE, BISTABLE, orbits=[far, orbit], **kw)
    assert r.attractors[1].orbit["source"] == "orbit 1" and r.attractors[1].orbit["stable"] is True
    orbit.stable = False
    r = basin_stability(LUGRE, BISTABLE, orbits=[orbit], **kw)
    assert r.labels.tolist() == ["equilibrium", "unsettled", "unsettled"]
    assert [a.label for a in r.attractors] == ["equilibrium"] and r.status == "partial"
    assert r.margin is None and "unstable continued orbit" in r.message


def test_basin_task_refuses_unknown_options():
    from codegen.sweep.basin import BasinTask
    with pytest.raises(ValueError, match="not_an_option"):
        BasinTask("friction_lugre", {}, options={"not_an_option": 1.0})


def test_a_refused_stability_count_gives_no_margin_and_says_why(monkeypatch):
    import codegen.sweep.basin as sb

    def refusing(m, params=None, **kw):
        raise codegen.CountNotCertified("count_unstable: the count of unstable roots is not certified: test")

    monkeypatch.setattr(sb, "count_unstable", refusing)
    # one sample that returns, one that reaches the stick-slip cycle: an escaping sample, yet no margin
    r = basin_stability(LUGRE, BISTABLE, perturbations=[[0.02, 0.0, 0.0], [0.0, 0.8, 0.0]], margin_rays=1,
                        workers=1)
    assert list(r.labels) == ["equilibrium", "cycle0"]
    assert r.margin is None and r.rays == [] and r.status == "partial"
    assert "not certified" in r.message and "no margin" in r.message
