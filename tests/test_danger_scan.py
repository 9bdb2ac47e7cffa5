"""Every label of a user model's danger-zone chart against brute-force simulation.

The model is written here: an oscillator with delayed *velocity* feedback and
a destabilising cubic, stabilising quintic velocity damping,

    x'' + 2 zeta x' + x = k x'(t - tau) + a x'^3 - b x'^5,   b = 1,

so that its Hopf curve in ``(zeta, a)`` is subcritical (``a > 0``: the cubic
term feeds small cycles) and a fold of cycles bounds a bistable band on the
stable side.  The chart is computed by continuation (Hopf curves, cycle
branches, fold-of-cycles curves); the check integrates the DDE at *every*
grid point from four constant pasts of growing size and reads the label off
the outcome: ``unstable`` where the smallest one does not decay, ``bistable``
where it decays and a larger one ends on a cycle, ``equilibrium`` where all
decay.  Nothing of the continuation enters the check.
"""

from __future__ import annotations

import numpy as np
import pytest

import codegen
from codegen.model import DDEModel, Param, delayed_symbol, param_symbol, state_symbol

_x, _v = state_symbol("x"), state_symbol("v")
_zeta, _a, _k, _b = (param_symbol(s) for s in ("zeta", "a", "k", "b"))
# the equations (and name) of tests/test_danger.py's model, other defaults: one build for both
MODEL = DDEModel("dz_vfb_osc", states=["x", "v"],
                 params=[Param("zeta", 0.1), Param("k", 0.2), Param("a", 1.0), Param("b", 1.0),
                         Param("tau", 1.0)],
                 delays=["tau"],
                 rhs=[_v, -2 * _zeta * _v - _x + _k * delayed_symbol("v", "tau") + _a * _v**3 - _b * _v**5])
BOX = (("zeta", 0.0, 0.4), ("a", 0.2, 1.5))
#: sizes of the constant past x(t <= 0) = amp, v = 0: a small one and three up to beyond the cycles
AMPS = (0.01, 0.5, 1.0, 2.0)


def _outcomes(params: dict) -> list[float]:
    """Peak-to-peak of x over the last 500 time units of a run to t = 3000, per amplitude."""
    out = []
    for amp in AMPS:
        r = codegen.integrate(MODEL, params, (0.0, 3000.0), [amp, 0.0], rtol=1e-8,
                              t_eval=np.linspace(2500.0, 3000.0, 2001))
        assert r.success, r.message
        out.append(float(np.ptp(r.y[0])))
    return out


@pytest.fixture(scope="module")
def chart():
    return codegen.danger_zone(MODEL, {}, *BOX, labels=10, verify=2)


def test_every_label_agrees_with_simulation(chart):
    # decay: the linear rate is at least ~1e-3 one grid step away from the Hopf curve, so over
    # 2500 time units the small perturbation shrinks far below 1e-4; a cycle has peak-to-peak ~1
    disagree, bistable_seen = [], 0
    for j, a in enumerate(chart.gy):
        for i, z in enumerate(chart.gx):
            ptp = _outcomes({"zeta": float(z), "a": float(a)})
            small_decays = ptp[0] < 1e-4
            cycle = any(p > 0.05 for p in ptp)
            code = int(chart.regions[j, i])
            if code == 2:
                ok = not small_decays
            elif code == 1:
                ok = small_decays and cycle
                bistable_seen += ok
            else:
                ok = not cycle and all(p < 1e-4 for p in ptp)
            if not ok:
                disagree.append((float(z), float(a), code, ptp))
    assert disagree == []
    assert bistable_seen == int(np.sum(chart.regions == 1))


def test_chart_is_complete_and_verified(chart):
    assert chart.chart_certified and not chart.incomplete, chart.notes
    assert chart.fold_curves and all(f.complete for f in chart.fold_curves)
    assert chart.verification is not None and chart.verification.ok
    assert chart.verification.false_safe == []
