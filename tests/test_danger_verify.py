"""The danger-zone chart checked by simulation (``verify_danger``, ``danger --verify``).

The model is written here: a delayed oscillator with a destabilising cubic and
a stabilising quintic velocity damping,

    x'' + 2 zeta x' + x + k x(t - tau) = mu x'^3 - nu x'^5,

whose Hopf line ``zeta = zeta_c(k, tau)`` is subcritical for ``mu > 0`` (the
cubic term pumps energy into small cycles, the quintic one removes it from
large ones): a fold of cycles bounds a bistable wedge, ``zeta_c < zeta <
zeta_fold(mu)``, that opens from the generalised Hopf point at ``mu = 0``
(averaging: ``zeta_fold - zeta_c ~ 9 mu^2 / (80 nu)``).  The verdicts of
``verify_danger`` are compared with a fixed-step RK4 method of steps in NumPy
written in this file, started from the same constant pasts.
"""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from codegen.analysis.orbits import danger_zone, verify_danger
from codegen.model import DDEModel, Param, delayed_symbol, param_symbol, state_symbol

_x, _v = state_symbol("x"), state_symbol("v")
_zeta, _k, _mu, _nu = (param_symbol(s) for s in ("zeta", "k", "mu", "nu"))
MODEL_SRC = '''
from codegen.model import DDEModel, Param, delayed_symbol, param_symbol, state_symbol

x, v = state_symbol("x"), state_symbol("v")
zeta, k, mu, nu = (param_symbol(s) for s in ("zeta", "k", "mu", "nu"))
MODEL = DDEModel("dv_osc", states=["x", "v"],
                 params=[Param("zeta", 0.3), Param("k", 0.5), Param("mu", 0.5), Param("nu", 1.0),
                         Param("tau", 1.0)],
                 delays=["tau"],
                 rhs=[v, -2 * zeta * v - x - k * delayed_symbol("x", "tau") + mu * v**3 - nu * v**5])
'''
MODEL = DDEModel("dv_osc", states=["x", "v"],
                 params=[Param("zeta", 0.3), Param("k", 0.5), Param("mu", 0.5), Param("nu", 1.0),
                         Param("tau", 1.0)],
                 delays=["tau"],
                 rhs=[_v, -2 * _zeta * _v - _x - _k * delayed_symbol("x", "tau") + _mu * _v**3 - _nu * _v**5])
BOX = (("zeta", 0.1, 0.45), ("mu", -0.5, 1.0))


@pytest.fixture(scope="module")
def chart():
    return danger_zone(MODEL, {}, *BOX, labels=12, intervals=16)


@pytest.fixture(scope="module")
def verification(chart):
    return verify_danger(MODEL, chart, 2)


def rk4_method_of_steps(zeta, mu, x0, t_end: float, h: float = 0.02, k: float = 0.5, nu: float = 1.0,
                        tau: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """x(t) of every run (arrays of zeta, mu, x0: constant past (x0, 0)) on the grid t = 0, h, ...

    Classical RK4; the delayed x at the half steps from the cubic Hermite
    interpolant of the stored (x, v), so the scheme stays of order 4.
    """
    lag = int(round(tau / h))
    steps = int(np.ceil(t_end / h))
    nr = len(x0)
    xs = np.empty((steps + 1 + lag, nr))
    vs = np.empty_like(xs)
    xs[:lag + 1], vs[:lag + 1] = x0, 0.0          # constant past on [-tau, 0]

    def f(x, v, xd):
        return v, -2 * zeta * v - x - k * xd + mu * v**3 - nu * v**5

    for n in range(lag, lag + steps):
        a, b = n - lag, n - lag + 1               # delayed interval [t - tau, t - tau + h]
        xa, xb, va, vb = xs[a], xs[b], vs[a], vs[b]
        xm = 0.5 * (xa + xb) + h * (va - vb) / 8  # Hermite midpoint
        x, v = xs[n], vs[n]
        k1 = f(x, v, xa)
        k2 = f(x + h / 2 * k1[0], v + h / 2 * k1[1], xm)
        k3 = f(x + h / 2 * k2[0], v + h / 2 * k2[1], xm)
        k4 = f(x + h * k3[0], v + h * k3[1], xb)
        xs[n + 1] = x + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        vs[n + 1] = v + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    return np.arange(steps + 1) * h, xs[lag:]


def classify(t: np.ndarray, x: np.ndarray, a: float, window: float) -> str:
    """decays / cycle / other from the last two windows of one run (independent of the code under test)."""
    w2 = x[t > t[-1] - window]
    w1 = x[(t > t[-1] - 2 * window) & (t <= t[-1] - window)]
    p1, p2 = np.ptp(w1), np.ptp(w2)
    if p2 <= 0.1 * abs(a) and p2 < p1:
        return "decays"
    if p2 > 1e-2 and abs(p2 - p1) <= 1e-2 * p2:
        return "cycle"
    return "other"


def expected_verdict(label: str, outcomes: list[str]) -> str:
    small, large = outcomes[0], outcomes[1:]
    if label == "unstable":
        return {"decays": "disagree", "cycle": "agree"}.get(small, "inconclusive")
    if label == "bistable":
        if small == "cycle":
            return "disagree"
        if small == "decays":
            return "agree" if "cycle" in large else ("disagree" if all(o == "decays" for o in large)
                                                       else "inconclusive")
        return "inconclusive"
    if "cycle" in outcomes:
        return "disagree"
    return "agree" if all(o == "decays" for o in outcomes) else "inconclusive"


def test_verdicts_agree_with_direct_simulation(chart, verification):
    """Each run's outcome and each point's verdict, redone by RK4 in NumPy from the same pasts."""
    v = verification
    assert {p.label for p in v.points} == {"equilibrium", "bistable", "unstable"}
    runs = [(p, r) for p in v.points for r in p.runs]
    t_end = max(r.t_used for _, r in runs) + 2 * v.settings["window"]
    zeta = np.array([p.x for p, _ in runs])
    mu = np.array([p.y for p, _ in runs])
    x0 = np.array([p.equilibrium[0] + r.amplitude for p, r in runs])
    t, xs = rk4_method_of_steps(zeta, mu, x0, t_end)
    mine = [classify(t, xs[:, k], r.amplitude, v.settings["window"]) for k, (_, r) in enumerate(runs)]
    for (p, r), o in zip(runs, mine):
        if r.outcome in ("decays", "decaying", "cycle"):
            assert o == {"decaying": "decays"}.get(r.outcome, r.outcome), (p.label, p.x, p.y, r)
        if r.outcome == "cycle":   # the same cycle: RK4 at h = 0.02 is accurate to ~h^4
            k = runs.index((p, r))
            assert np.ptp(xs[t > t[-1] - v.settings["window"], k]) == pytest.approx(r.ptp, rel=1e-3)
    for p in v.points:
        outs = [o for (q, _), o in zip(runs, mine) if q is p]
        outs = [o if o != "other" else "unsettled" for o in outs]
        assert p.verdict == expected_verdict(p.label, outs), (p.label, p.x, p.y, outs, p.reason)


def test_summary_counts_and_json(chart, verification):
    v = verification
    js = json.loads(json.dumps(v.to_json()))      # plain JSON types only
    for name, s in v.summary.items():
        assert s["checked"] == s["agree"] + s["disagree"] + s["inconclusive"]
        assert js["summary"][name] == s
    assert js["settings"]["t_max"] > js["settings"]["window"] > 0 and js["settings"]["rtol"] == 1e-6
    assert len(js["points"]) == len(v.points)
    assert all(r["outcome"] in ("decays", "decaying", "cycle", "unsettled", "elsewhere", "failed")
               for p in js["points"] for r in p["runs"])
    names = {0: "equilibrium", 1: "bistable", 2: "unstable"}
    for p in v.points:                            # each point carries the chart's label of its grid point
        j, i = p.index
        assert p.label == names[int(chart.regions[j, i])]
        assert (p.x, p.y) == (chart.gx[i], chart.gy[j])
    assert sum(not p.edge for p in v.points if p.label == "bistable") == 2


def test_same_seed_same_runs_other_seed_other_offsets(chart, verification):
    def runs(v):
        return [(p.index, r.amplitude, r.outcome) for p in v.points for r in p.runs]
    again = verify_danger(MODEL, chart, 2)
    assert runs(again) == runs(verification)
    other = verify_danger(MODEL, chart, 2, seed=1)
    assert [p.index for p in other.points] == [p.index for p in verification.points]
    assert [r[1] for r in runs(other)] != [r[1] for r in runs(verification)]


def test_a_wrong_label_is_flagged(chart, verification):
    """A bistable point relabelled "equilibrium" in a copy of the chart is reported as a false safe."""
    good = [p for p in verification.points if p.label == "bistable" and p.verdict == "agree"]
    assert good, "no bistable point was confirmed by simulation"
    p = good[0]
    wrong = copy.copy(chart)              # shallow: the regions array is replaced, not written to
    wrong.regions = np.array(wrong.regions)
    wrong.regions[p.index] = 0
    v = verify_danger(MODEL, wrong, 1, edge=0, at=[(p.x, p.y)])
    q = next(q for q in v.points if q.index == p.index)
    assert q.label == "equilibrium" and q.verdict == "disagree" and q.false_safe
    assert not v.ok and q in v.false_safe and any("FALSE SAFE" in line for line in v.lines())


def test_a_missing_fold_curve_is_caught_at_the_edge(chart):
    """The chart without its fold curve (the wedge labelled "equilibrium"): the edge band finds a cycle."""
    wrong = copy.copy(chart)              # shallow: the regions array is replaced, not written to
    wrong.regions = np.where(np.asarray(wrong.regions) == 1, 0, wrong.regions)
    wrong.fold_curves = []
    v = verify_danger(MODEL, wrong, 2)
    assert v.false_safe and all(p.edge for p in v.false_safe)


def test_failed_runs_are_recorded_not_raised(chart, monkeypatch):
    import codegen.analysis.orbits.verify_runs as ver

    def boom(*a, **k):
        raise RuntimeError("solver exploded")
    monkeypatch.setattr(ver, "settle", boom)
    v = verify_danger(MODEL, chart, 1, edge=0)
    assert v.points and all(r.outcome == "failed" and "solver exploded" in r.message
                            for p in v.points for r in p.runs)
    assert all(p.verdict == "inconclusive" for p in v.points)


def test_a_point_without_equilibrium_is_inconclusive(chart, monkeypatch):
    import codegen.analysis.orbits.verify as ver

    def no_equilibrium(*a, **k):
        raise ValueError("Newton did not converge")
    monkeypatch.setattr(ver, "equilibrium", no_equilibrium)
    v = verify_danger(MODEL, chart, 1, edge=0)
    assert v.points and all(p.verdict == "inconclusive" and not p.runs and "Newton" in p.reason
                            for p in v.points)
    assert all("INCONCLUSIVE" in line for line in v.lines()[3:])


@pytest.mark.parametrize("kw, name", [({"n": 0}, "n"), ({"n": 1.5}, "n"), ({"n": True}, "n"),
                                      ({"seed": -1}, "seed"), ({"small": -1e-3}, "small"),
                                      ({"t_max": float("nan")}, "t_max"), ({"decay": 2.0}, "decay"),
                                      ({"method": "euler"}, "method"), ({"atol": -1.0}, "atol"),
                                      ({"at": [(5.0, 0.0)]}, "at"), ({"at": [1.0, 2.0, 3.0]}, "at"),
                                      ({"at": "here"}, "at"), ({"amplitudes": ()}, "amplitudes"),
                                      ({"window": 1e9}, "window")])
def test_bad_arguments_name_themselves(chart, kw, name):
    kw = {"n": 1, **kw}
    with pytest.raises(ValueError, match=name):
        verify_danger(MODEL, chart, **kw)


def test_not_a_chart_is_refused():
    with pytest.raises(ValueError, match="chart"):
        verify_danger(MODEL, object(), 1)


def test_cli_verify_json(tmp_path, capsys):
    from codegen.cli import main

    src = tmp_path / "dv_osc.py"
    src.write_text(MODEL_SRC)
    box = ["--x", "zeta", "0.15", "0.35", "--y", "mu", "0.2", "1.0", "--labels", "8"]
    assert main(["danger", "--model", str(src), *box, "--verify", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    v = out["verification"]
    assert set(v["summary"]) >= {"equilibrium", "bistable", "unstable"}
    assert v["settings"]["n"] == 1 and v["settings"]["t_max"] > 0
    assert sum(s["checked"] for s in v["summary"].values()) == len(v["points"]) >= 3
    assert main(["danger", "--model", str(src), *box, "--verify", "1"]) == 0
    text = capsys.readouterr().out
    assert "verification by simulation" in text and "bistable:" in text and " agree" in text
    assert main(["danger", "--model", str(src), *box, "--verify", "-1"]) == 2
    assert "--verify" in capsys.readouterr().err
