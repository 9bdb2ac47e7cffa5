"""Floquet multipliers on the active history (dense and ARPACK) against the full monodromy matrix.

The reference is the eigenvalues of the whole ``H n x H n`` discretised
monodromy matrix (``method="dense"``, LAPACK ``geev``).  The reduced matrix
``M[S, S]`` has the same nonzero eigenvalues exactly (the dropped part is
nilpotent), so the two differ by rounding: 1e-10 is ~1e5 eps on matrices of
norm ~1 with condition numbers of the multipliers measured below 1e3.  ARPACK
is run at ``tol=0`` (machine precision of the Ritz residuals).
"""

from __future__ import annotations

import numpy as np
import pytest

import codegen
from codegen.analysis.orbits import floquet
from codegen.analysis.orbits.branch import from_simulation
from codegen.analysis.orbits.collocation import Orbit, correct
from codegen.analysis.orbits.special import switching_times
from codegen.build.extension import extension_for_model

TOL = 1e-10


@pytest.fixture(scope="module")
def lugre():
    return codegen.get_model("friction_lugre")


def _orbits(lugre):
    near_hopf = codegen.orbit_branch(lugre, {"Kc": 0.1, "T": 1.0}, "v_b", (0.5, 0.95), max_points=3)
    out = [("smooth, T = 1", near_hopf.points[-1].orbit)]
    for T in (1.0, 8.0):                              # T = 8 > period ~ 6.2: shift rows in the monodromy
        out.append((f"stick-slip, T = {T:g}", from_simulation(lugre, {"Kc": 0.1, "T": T, "v_b": 0.6},
                                                             intervals=60)))
    return out


@pytest.fixture(scope="module")
def orbits(lugre):
    return _orbits(lugre)


def _close(mu, ref):
    assert len(mu) == len(ref)
    np.testing.assert_allclose(mu, ref, rtol=0, atol=TOL)


def test_reduced_and_arnoldi_equal_dense(lugre, orbits):
    ext = extension_for_model(lugre)
    sizes = []
    for label, o in orbits:
        ref = floquet.multipliers(ext, lugre, o, method="dense")
        assert np.min(np.abs(ref - 1)) < 1e-3, label        # a converged orbit: trivial multiplier
        for meth in ("reduced", "arnoldi", "auto"):
            _close(floquet.multipliers(ext, lugre, o, method=meth), ref)
        sy = floquet.monodromy_system(ext, lugre, o)
        sizes.append((sy.H * sy.n, len(floquet.active_history(sy)), sy.H > sy.Ld))
    # the premises: the stick-slip orbits have kinks, the T = 8 one has shift rows, all reduce
    assert all(len(switching_times(lugre, o)) >= 2 for lab, o in orbits if lab.startswith("stick"))
    assert sizes[2][2] and all(s < h for h, s, _ in sizes)


def test_delay_twice_the_period_wright():
    """n = 1, delay 1 + 2P: almost every history value is carried by a shift row."""
    m = codegen.get_model("wright")
    b = codegen.orbit_branch(m, {}, "a", (1.2, 1.9), intervals=20, max_points=8)
    o = b.points[-1].orbit
    ext = extension_for_model(m)
    o2, _ = correct(ext, m, Orbit(dict(o.params, T=1.0 + 2 * o.period), o.mesh, o.degree,
                                  o.profile.copy(), o.period))
    for orb in (o, o2):
        ref = floquet.multipliers(ext, m, orb, method="dense")
        for meth in ("reduced", "arnoldi"):
            _close(floquet.multipliers(ext, m, orb, method=meth), ref)


def test_kc0_is_the_ode_monodromy(lugre):
    """Without delayed coupling the active history is the point s = 0: an n x n matrix."""
    b = codegen.orbit_branch(lugre, {"Kc": 0.0}, "v_b", (0.5, 0.95), max_points=3, intervals=20)
    o = b.points[-1].orbit
    ext = extension_for_model(lugre)
    sy = floquet.monodromy_system(ext, lugre, o)
    assert len(floquet.active_history(sy)) == lugre.n
    _close(floquet.multipliers(ext, lugre, o), floquet.multipliers(ext, lugre, o, method="dense"))


def test_bad_method(lugre, orbits):
    with pytest.raises(ValueError, match="method"):
        floquet.multipliers(extension_for_model(lugre), lugre, orbits[0][1], method="qr")
