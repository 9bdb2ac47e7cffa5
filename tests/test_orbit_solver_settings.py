"""The default sparse solver path (orbits/linsolve) against the old one, on the same computations.

``linsolve.OLD`` is the path before the Floquet and Newton work: the dense
monodromy matrix on the whole history, COLAMD, full Newton for every step.
Both converge the same equations to the same Newton tolerance (1e-10 on the
scaled step), so branch points and fold points must agree to a few times
that: 1e-8 leaves room for the condition of the collocation systems
(~1e2 measured).  A fold curve's last point is the first sample past a
threshold of the amplitude (where the curve stops before a generalised Hopf
point) and moves with the step sequence: it is not compared.
"""

from __future__ import annotations

import numpy as np
import pytest

import codegen
from codegen.analysis.orbits import linsolve

TOL = 1e-8


@pytest.fixture(scope="module")
def lugre():
    return codegen.get_model("friction_lugre")


def _both(fn):
    out = []
    for st in (linsolve.OLD, linsolve.SolverSettings()):
        with linsolve.solver_settings(st):
            out.append(fn())
    return out


def test_branch_with_delay_same_on_both_paths(lugre):
    old, new = _both(lambda: codegen.orbit_branch(lugre, {"Kc": 0.1, "T": 1.0}, "v_b", (0.5, 0.95),
                                                  max_points=12, intervals=30))
    assert len(old.points) == len(new.points) >= 12
    np.testing.assert_allclose(new.values, old.values, rtol=0, atol=TOL)
    np.testing.assert_allclose(new.periods, old.periods, rtol=0, atol=TOL)
    for a, b in zip(old.points, new.points):
        k = min(len(a.multipliers), len(b.multipliers), 4)
        np.testing.assert_allclose(b.multipliers[:k], a.multipliers[:k], rtol=0, atol=1e-6)
        assert a.stability == b.stability


def test_fold_curve_same_on_both_paths(lugre):
    b = codegen.orbit_branch(lugre, {"Kc": 0.0}, "v_b", (0.55, 0.95), intervals=20, stop_at_fold=True)
    f = b.folds()[0].orbit
    old, new = _both(lambda: codegen.fold_curve(lugre, f, ("v_b", 0.3, 1.2), ("Kc", -0.05, 0.5),
                                                direction=1, max_points=12))
    k = min(len(old.x), len(new.x)) - 1
    assert k >= 5
    np.testing.assert_allclose(new.x[:k], old.x[:k], rtol=0, atol=TOL)
    np.testing.assert_allclose(new.y[:k], old.y[:k], rtol=0, atol=TOL)


def test_nested_settings_restore_by_identity():
    with linsolve.solver_settings(linsolve.OLD):
        with linsolve.solver_settings(linsolve.SolverSettings()):      # equal to the defaults
            assert linsolve.settings().chord
        assert not linsolve.settings().chord
    assert linsolve.settings() == linsolve.SolverSettings()


def test_bad_ordering():
    with pytest.raises(ValueError, match="permc_spec"):
        with linsolve.solver_settings(permc_spec="AMD"):
            pass
