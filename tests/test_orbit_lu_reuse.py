"""Solves that reuse an LU instead of factorising again, against direct solves (orbits/linsolve).

* ``refined_solve`` with the LU of a nearby matrix and a replaced row
  (Sherman-Morrison) against ``spsolve`` of the exact matrix: the backward
  error it stops at (1e-14) bounds the forward error by ``cond * 1e-14``;
  the random system here has cond ~1.4e2 (measured), so 1e-9 relative is
  loose; and no new factorisation when the LU is near.
* ``coo_to_csc`` against scipy's own conversion (duplicates summed), and its
  cache untouched by an in-place ``eliminate_zeros``.
* The branch tangent from the corrector's LU (pseudo-arclength: other phase
  row; fixed parameter: bordering) against the tangent by a new
  factorisation, on an orbit of the P0 branch at ``Kc = 0.1`` next to the
  Hopf point: both solve the same system, a unit vector, to 1e-10.  The
  fixed-parameter matrix has cond ~7e9 there; with refinement stopped at a
  backward error of 1e-13 instead of 1e-14 the two were 3e-9 apart, at
  1e-14 6e-14 (measured): 1e-10 catches a solve that stops early.
* ``illinois_many`` against ``illinois`` bracket by bracket.
* ``one_blas_thread``: one BLAS thread inside, the previous count after.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.sparse as sps
import scipy.sparse.linalg as spla

import codegen
from codegen.analysis.orbits import branch_steps, linsolve
from codegen.analysis.orbits.collocation import Orbit, adapt_mesh, correct, interpolate_orbit
from codegen.analysis.orbits.special import illinois, illinois_many, switching_times


def _system(n: int, seed: int) -> sps.csc_matrix:
    rng = np.random.default_rng(seed)
    A = sps.random(n, n, density=0.05, random_state=rng, format="csc") + sps.identity(n, format="csc") * 4
    return A.tocsc()


@pytest.mark.parametrize("stale", [0.0, 1e-6, 1e-3])
def test_refined_solve_with_a_replaced_row(stale, monkeypatch):
    n = 200
    A = _system(n, 1)
    rng = np.random.default_rng(2)
    b = rng.standard_normal(n)
    row_new = rng.standard_normal(n)
    A_exact = A.tolil()
    A_exact[n - 1, :] = row_new
    A_exact = A_exact.tocsc()
    # B: the old row and every entry off by a relative `stale` (an LU from an earlier Newton iterate)
    B = A.copy()
    B.data *= 1.0 + stale * rng.standard_normal(B.nnz)
    lu = spla.splu(B.tocsc())
    delta = row_new - B.toarray()[n - 1]
    calls = []
    monkeypatch.setattr(linsolve, "factorize", lambda *a, **k: calls.append(a) or spla.splu(a[0]))
    x = linsolve.refined_solve(lu, A_exact, b, "test system", row=n - 1, delta=delta)
    ref = spla.spsolve(A_exact, b)
    assert np.max(np.abs(x - ref)) <= 1e-9 * np.max(np.abs(ref))
    assert not calls                                 # refinement converged: no new factorisation


def test_refined_solve_falls_back_when_the_lu_is_far():
    # B unrelated to A: refinement diverges, the answer is still A's (a new factorisation)
    A, B = _system(150, 3), _system(150, 4)
    b = np.ones(150)
    x = linsolve.refined_solve(spla.splu(B), A, b, "test system")
    ref = spla.spsolve(A, b)
    assert np.max(np.abs(x - ref)) <= 1e-10 * np.max(np.abs(ref))
    assert linsolve.refined_solve(spla.splu(B), A, b, "test system", fallback=False) is None


def test_coo_to_csc_equals_scipy_and_keeps_its_cache():
    rng = np.random.default_rng(5)
    r, c = rng.integers(0, 50, 600), rng.integers(0, 60, 600)     # many duplicates
    v = rng.standard_normal(600)
    v[:20] = 0.0
    ref = sps.csc_matrix((v, (r, c)), shape=(50, 60))
    a = linsolve.coo_to_csc(r, c, v, (50, 60))
    assert np.array_equal(a.indptr, ref.indptr) and np.array_equal(a.indices, ref.indices)
    np.testing.assert_allclose(a.data, ref.data, rtol=0, atol=1e-14)
    a.eliminate_zeros()                              # in place on the returned matrix only
    b = linsolve.coo_to_csc(r, c, 2 * v, (50, 60))
    assert np.array_equal(b.indptr, ref.indptr)
    np.testing.assert_allclose(b.toarray(), 2 * ref.toarray(), rtol=0, atol=1e-14)


@pytest.fixture(scope="module")
def step():
    """A pseudo-arclength step of the P0 branch at Kc = 0.1 (30 intervals), by hand."""
    m = codegen.get_model("friction_lugre")
    br = codegen.orbit_branch(m, {"Kc": 0.1, "T": 1.0}, "v_b", (0.5, 0.95), intervals=30, max_points=3)
    ctx = branch_steps.Ctx(m, "v_b", 30)
    orb = br.points[-1].orbit
    prev = np.zeros(orb.profile.size + 2)
    prev[-1] = -1.0
    t = branch_steps.tangent(ctx, orb, prev)
    z = branch_steps.zvec(ctx, orb)
    return ctx, orb, t, z


def test_tangent_from_the_corrector_lu(step):
    ctx, orb, t, z = step
    zp = z + 0.02 * t
    out: dict = {}
    new, _ = correct(ctx.ext, ctx.m, branch_steps.from_z(ctx, zp, orb), ivary=ctx.iv, plane=(zp, t), ref=orb,
                     out=out)
    assert out["plane"] and out["lu"] is not None
    fresh = branch_steps.tangent(ctx, new, t)
    reused = branch_steps.tangent(ctx, new, t, out)
    w = branch_steps.weights(new, ctx.m.n)
    assert math.isclose(float(np.sum(w * reused ** 2)), 1.0, rel_tol=1e-12)
    assert np.max(np.abs(reused - fresh)) <= 1e-10


def test_tangent_by_bordering_from_a_fixed_parameter_lu(step):
    ctx, orb, t, _ = step
    nm = adapt_mesh(orb, 30, snap=switching_times(ctx.m, orb, ctx.switch))
    guess = Orbit(dict(orb.params), nm, orb.degree, interpolate_orbit(orb, nm), orb.period)
    out: dict = {}
    new, _ = correct(ctx.ext, ctx.m, guess, eager_chord=True, out=out)
    assert out["plane"] is False
    fresh = branch_steps.carry_tangent(ctx, orb, t, new)
    reused = branch_steps.carry_tangent(ctx, orb, t, new, out)
    assert np.max(np.abs(reused - fresh)) <= 1e-10


def test_illinois_many_equals_illinois():
    c = np.array([0.1, -0.3, 0.7, 0.95])
    a, b = np.zeros(4), np.full(4, 3.0)                 # cos(x) - c changes sign once in [0, 3]
    got = illinois_many(lambda x, i: np.cos(x) - c[i], a, np.cos(a) - c, b, np.cos(b) - c, xtol=1e-13)
    for k in range(4):
        one = illinois(lambda x, ck=c[k]: math.cos(x) - ck, 0.0, 1.0 - c[k], 3.0, math.cos(3.0) - c[k],
                       xtol=1e-13)
        assert abs(got[k] - one) <= 1e-13 and abs(got[k] - math.acos(c[k])) <= 1e-12


def test_one_blas_thread_and_restore():
    threadpoolctl = pytest.importorskip("threadpoolctl")
    ctl = threadpoolctl.ThreadpoolController()
    before = [i["num_threads"] for i in ctl.info() if i["user_api"] == "blas"]
    with linsolve.one_blas_thread():
        with linsolve.one_blas_thread():                # nested: the outer limit stays
            pass
        inside = [i["num_threads"] for i in ctl.info() if i["user_api"] == "blas"]
    after = [i["num_threads"] for i in ctl.info() if i["user_api"] == "blas"]
    assert all(k == 1 for k in inside) and after == before
