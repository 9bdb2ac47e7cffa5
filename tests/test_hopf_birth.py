"""Hopf points where a pair of crossing frequencies is born: the lowest point of a stability lobe.

For the regenerative (chatter) oscillator ``x'' + 2 zeta x' + x = -w (x - x(t - tau))``,
``D(lam) = lam^2 + 2 zeta lam + 1 + w (1 - exp(-lam tau))``.  Along ``w`` at fixed
``tau`` the crossing polynomial has real roots only for ``w >= w_min = 2 zeta (1 + zeta)``
(the two frequencies are born there), and at the tau of a lobe's lowest point the Hopf point
lies just above ``w_min`` (``w - w_min ~ 0.026 (tau - tau_k)^2``): no sign change of the
phase is left to bracket between the birth and the next sample.  The expected point is
solved here from ``D(i omega) = 0`` written by hand (SciPy's ``fsolve``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import fsolve

import codegen
from tests.test_chart_certified import ZETA, _chatter

W_MIN = 2 * ZETA * (1 + ZETA)
OMEGA_MIN = math.sqrt(1 + 2 * ZETA)
# exp(-i omega tau) = 1 - (omega^2 - 1 - 2 i zeta omega) / w at the lowest point; lobe k = 2
TAU_K = (2 * math.pi * 2 - np.angle(1 - (OMEGA_MIN**2 - 1 - 2j * ZETA * OMEGA_MIN) / W_MIN)) / OMEGA_MIN


def _by_hand(tau: float) -> tuple[float, float]:
    def f(z):
        w, om = z
        d = -om * om + 2j * ZETA * om + 1 + w * (1 - np.exp(-1j * om * tau))
        return [d.real, d.imag]
    w, om = fsolve(f, [W_MIN, OMEGA_MIN], xtol=1e-12)
    assert max(abs(v) for v in f([w, om])) < 1e-12
    return float(w), float(om)


@pytest.fixture(scope="module")
def chatter():
    return _chatter()


@pytest.mark.parametrize("engine", ["compiled", "python"])
@pytest.mark.parametrize("dtau", [0.0, 1e-6, -1e-4, 1e-3, -3e-3])
def test_hopf_point_just_above_the_birth_of_its_frequency_is_found(chatter, engine, dtau):
    tau = TAU_K + dtau
    w, om = _by_hand(tau)
    pts = codegen.hopf_points(chatter, {"tau": tau}, "w", (0.0, 0.4), engine=engine)
    assert len(pts) == 1, pts
    # Newton in C to tol 1e-13 (relative); fsolve to 1e-12: both far below 1e-10
    assert abs(pts[0].value - w) < 1e-10 and abs(pts[0].omega - om) < 1e-10
    assert pts[0].crossing == "+"
