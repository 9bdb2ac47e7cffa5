"""The fold system's linear algebra and the one-way trace, against independent computations.

* Block elimination on the bordered collocation LU (:mod:`.fold_linear`) against the whole
  extended Jacobian as :meth:`FoldSystem.system` assembles it (one CSC from triplets): backward
  error of the block solution, and a dense solve of that matrix.
* The tangent refined from the Newton blocks against the tangent of the dense matrix at the point.
* Newton with a border that makes the bordered matrix singular: the extended LU takes over and the
  same fold is found.
* ``fold_curve(direction=+1)`` traces one way only: its points are those of the curve traced both
  ways (the same steps from the same start), from the start on, to the Newton tolerance.
"""

from __future__ import annotations

import numpy as np
import pytest

import codegen
from codegen.analysis.orbits.collocation import phase_row
from codegen.analysis.orbits.fold_curves import fold_curve, fold_curves
from codegen.analysis.orbits.fold_linear import refined
from codegen.analysis.orbits.fold_system import FoldSystem, null_vector

BOX = (("v_b", 0.3, 1.2), ("Kc", -0.05, 0.5))


@pytest.fixture(scope="module")
def lugre():
    return codegen.get_model("friction_lugre")


@pytest.fixture(scope="module")
def fold(lugre):
    """A converged fold state of the P0 family at Kc = 0 (12 intervals) with its references."""
    b = codegen.orbit_branch(lugre, {"Kc": 0.0}, "v_b", (0.55, 0.95), intervals=12, stop_at_fold=True)
    orb = b.folds()[0].orbit
    fs = FoldSystem(lugre, ("v_b", "Kc"), orb.mesh, orb.degree, orb.params)
    prow = phase_row(orb.mesh, orb.degree, orb.profile)
    q = null_vector(fs, orb, prow)
    z = np.concatenate([orb.profile.ravel(), [orb.period, orb.params["v_b"], orb.params["Kc"]], q])
    fix = np.zeros_like(z)
    fix[fs.N + 2] = 1.0
    ref = (prow, q.copy(), orb.profile.ravel().copy())
    z, _ = fs.correct(z, (z.copy(), fix), *ref)
    return fs, z, ref, orb


def test_block_elimination_solves_the_extended_system(fold):
    fs, z, (prow, qref, yref), _ = fold
    rng = np.random.default_rng(3)
    # away from the solution too (a Newton iterate): the blocks hold for any state
    for zz in (z, z + 1e-3 * rng.standard_normal(len(z)) * np.abs(z)):
        extra = fs.weights() * rng.standard_normal(len(z))
        _, A = fs.system(zz, prow, qref, yref, extra=extra)
        _, fb = fs.blocks(zz, prow, qref, yref)
        anorm = float(abs(A).sum(axis=1).max())
        for _ in range(2):
            rhs = rng.standard_normal(len(z))
            got = fb.solve(rhs, extra)
            # normwise backward error against the matrix assembled the other way (triplets of the
            # whole system): a stable solve leaves eps times a modest growth (measured 1e-18;
            # the matrix's condition number, 1e8..1e10 unscaled, does not enter)
            berr = np.abs(A @ got - rhs).max() / (anorm * np.abs(got).max() + np.abs(rhs).max())
            assert berr < 1e-12
            # and the dense solve of that matrix agrees to its own accuracy
            x = np.linalg.solve(A.toarray(), rhs)
            assert np.abs(got - x).max() <= 1e-8 * np.abs(x).max()


def test_refined_tangent_equals_the_tangent_of_the_matrix_at_the_point(fold):
    fs, z, ref, _ = fold
    prev = np.zeros_like(z)
    prev[fs.N + 2] = 1.0
    w = fs.weights() * prev
    # blocks factored at a state 1e-5 away (the last Newton iterate before convergence)
    zk = z + 1e-5 * np.abs(z) * np.random.default_rng(5).standard_normal(len(z))
    _, fb = fs.blocks(zk, *ref)
    e = np.zeros(len(z))
    e[-1] = 1.0
    t = refined(fb, fs._matvec(z, ref[0], ref[1], w), e, w)
    assert t is not None
    _, A = fs.system(z, *ref, extra=w)
    t_dense = np.linalg.solve(A.toarray(), e)
    # refined to 1e-8 relative (above the rounding of the central-difference block)
    assert np.abs(t - t_dense).max() <= 1e-7 * np.abs(t_dense).max()


def test_a_singular_border_falls_back_to_the_extended_lu(fold):
    fs, z, ref, _ = fold
    fix = np.zeros_like(z)
    fix[fs.N + 2] = 1.0
    start = z.copy()
    start[fs.N + 1] += 1e-4                    # off the fold in v_b
    good, _ = fs.correct(start, (start.copy(), fix), *ref)
    fs._psi = np.zeros(fs.N + 1)               # the border b = 0: the bordered matrix is singular
    try:
        bad, _ = fs.correct(start, (start.copy(), fix), *ref)
    finally:
        fs._psi = None
    assert fs._lu is not None                  # the extended LU did the work
    np.testing.assert_allclose(bad, good, rtol=0, atol=1e-9)
    assert abs(good[fs.N + 1] - z[fs.N + 1]) < 1e-9      # and both are the fold


def test_one_way_trace_is_the_upper_half_of_the_two_way_curve(lugre, fold):
    orb = fold[3]
    one = fold_curve(lugre, orb, *BOX, direction=1, max_points=6)
    both, = fold_curves(lugre, orb, *BOX, max_points=6)
    k0 = int(np.argmin(np.hypot(both.x - orb.params["v_b"], both.y - orb.params["Kc"])))
    assert one.end_kinds == ["start", both.end_kinds[1]]
    assert len(one.x) == len(both.x) - k0 >= 6
    # the same steps; each point is a Newton solution (tolerance 1e-10) on a plane whose normal, the
    # refined tangent, is defined to 1e-8 relative (the border differs after the other way's trace)
    np.testing.assert_allclose(one.x, both.x[k0:], rtol=0, atol=1e-9)
    np.testing.assert_allclose(one.y, both.y[k0:], rtol=0, atol=1e-9)
    assert np.all(np.diff(one.y) > 0)          # the way towards larger Kc
