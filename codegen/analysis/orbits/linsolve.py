"""Sparse LU settings of the orbit solvers (collocation Newton, tangents, monodromy, fold systems).

One place for the SuperLU options and the chord rule, so that the old choice
stays callable beside the new one (``benchmarks/bench_orbits.py`` times both
in one run through :func:`solver_settings`).

Column ordering, measured on the bordered collocation Jacobians of the P0
branch at ``Kc = 0.1, T = 1`` (60 intervals, degree 4, 722 unknowns, 12k
nonzeros; fill of ``L + U`` and factorisation time): COLAMD 86k-126k, 3.9-6.8
ms; MMD_AT_PLUS_A 57k-66k, 2.7-3.1 ms; MMD_ATA 160k-250k, 13-22 ms; NATURAL
140k-190k, 4-7 ms (residuals 1e-12 for all).  The matrix is nearly
structurally symmetric (a collocation row references its own interval and
the delayed one), which is what ``A + A^T`` orderings exploit.  The fold
extended system (two such blocks, a second-derivative block and dense
normalisation rows; 484 unknowns at 20 intervals) is the other way round:
COLAMD 43k fill, 2.3 ms; MMD_AT_PLUS_A 68k, 4.4 ms; MMD_ATA and NATURAL 143k.

Chord steps (:func:`chord_next`): Newton keeps the LU of an iteration for the
next one only when that next one is predicted to be the last: the quadratic
rate of the last two Newton steps, ``s_{k+1} ~ c s_k^2`` with ``c = s_k /
s_{k-1}^2``, puts it below a tenth of the tolerance (and ``s_k <
chord_start``).  The chord step then equals the Newton step to a relative
``O(s_k)`` and the iteration count of Newton is kept (the step control of the
branches and fold curves reads it); a chord step that does not contract by
``chord_rate`` is refused and the Jacobian refactored at the same point.  On
the P0 branch at ``Kc = 0.1`` this saves one factorisation in three to four.
A looser rule (chord as soon as the step is below ``1e-4``) saved more but
let chord runs of 4-5 linear steps raise the reported iteration count, and
the branch at ``Kc = 0`` then took 154 points instead of 105 (measured).

One BLAS thread (:func:`one_blas_thread`): the dense pieces of the orbit
solvers are small (SuperLU's supernodal updates, the reduced monodromy
matrices' ``eigvals``), and a multi-threaded OpenBLAS spends more time
handing them between threads than computing them: the P0 branch at ``Kc =
0.1`` took about 2.5 times as long on a 2-core machine with the default two
threads as with one (measured).  The limit is taken once by the outermost
entry (``threadpoolctl``) and the previous count restored on its exit.
"""

from __future__ import annotations

import contextlib
import functools
import math
import threading
from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse as sps
import scipy.sparse.linalg as spla

__all__ = ["SolverSettings", "chord_next", "coo_to_csc", "factorize", "one_blas_thread", "refined_solve",
           "settings", "solver_settings"]


@dataclass(frozen=True)
class SolverSettings:
    """``permc_spec`` of SuperLU; chord steps on/off, when they start and the contraction they need."""

    permc_spec: str = "MMD_AT_PLUS_A"
    fold_permc_spec: str = "COLAMD"
    chord: bool = True
    chord_start: float = 1e-4
    chord_rate: float = 0.1
    floquet: str = "auto"


_CURRENT = [SolverSettings()]
#: The settings before the sparse Floquet path and the ordering study (for comparisons).
OLD = SolverSettings(permc_spec="COLAMD", fold_permc_spec="COLAMD", chord=False, floquet="dense")


def settings() -> SolverSettings:
    """The settings in force."""
    return _CURRENT[-1]


@contextlib.contextmanager
def solver_settings(base: SolverSettings | None = None, **changes):
    """Run a block with other settings, e.g. ``with solver_settings(OLD): ...`` (not thread-local)."""
    new = replace(base or settings(), **changes)
    for spec in (new.permc_spec, new.fold_permc_spec):
        if spec not in ("COLAMD", "MMD_AT_PLUS_A", "MMD_ATA", "NATURAL"):
            raise ValueError(f"permc_spec must be a SuperLU ordering, got {spec!r}")
    _CURRENT.append(new)
    try:
        yield new
    finally:
        # by identity, not equality: an equal outer entry (the defaults) must stay
        del _CURRENT[max(i for i, s in enumerate(_CURRENT) if s is new)]


_BLAS = {"depth": 0, "limiter": None, "controller": None}
_BLAS_LOCK = threading.Lock()


def _controller():
    # built lazily, once: scanning the loaded libraries takes ~20 ms, a limit on the result ~40 us
    if _BLAS["controller"] is None:
        try:
            from threadpoolctl import ThreadpoolController
        except ImportError:                         # the limit is a speed-up only: run without it
            _BLAS["controller"] = False
        else:
            _BLAS["controller"] = ThreadpoolController()
    return _BLAS["controller"]


@contextlib.contextmanager
def _one_blas_thread():
    with _BLAS_LOCK:
        if _BLAS["depth"] == 0:
            ctl = _controller()
            _BLAS["limiter"] = ctl.limit(limits=1, user_api="blas") if ctl else None
        _BLAS["depth"] += 1
    try:
        yield
    finally:
        with _BLAS_LOCK:
            _BLAS["depth"] -= 1
            if _BLAS["depth"] == 0 and _BLAS["limiter"] is not None:
                _BLAS["limiter"].restore_original_limits()
                _BLAS["limiter"] = None


def one_blas_thread(fn=None):
    """Run a block (``with one_blas_thread():``) or a function (``@one_blas_thread``) with one BLAS
    thread; nested and concurrent uses share the outermost limit (see the module notes)."""
    if fn is None:
        return _one_blas_thread()

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with _one_blas_thread():
            return fn(*args, **kwargs)
    return wrapper


def chord_next(step: float, last: float, chord_now: bool, tol: float) -> bool:
    """Whether the next Newton iteration may reuse this iteration's LU (see the module notes)."""
    opt = settings()
    if not opt.chord or chord_now or not (step < opt.chord_start and 0 < last < math.inf):
        return False
    return (step / last ** 2) * step * step < 0.1 * tol


def factorize(A, system: str, permc_spec: str | None = None):
    """SuperLU of ``A`` (the current collocation ordering unless ``permc_spec``); a singular matrix
    raises OrbitSolveError naming ``system``."""
    from .collocation import OrbitSolveError
    try:
        with _one_blas_thread():
            return spla.splu(A, permc_spec=permc_spec or settings().permc_spec)
    except RuntimeError as e:
        raise OrbitSolveError(f"singular {system} ({e})") from None


def finite(dz: np.ndarray, step: str) -> np.ndarray:
    """``dz`` or OrbitSolveError when it has a non-finite entry."""
    from .collocation import OrbitSolveError
    if not np.all(np.isfinite(dz)):
        raise OrbitSolveError(f"{step} is not finite")
    return dz


_PATTERNS: dict = {}
_PATTERNS_LOCK = threading.Lock()


def _pattern(rows: np.ndarray, cols: np.ndarray, shape: tuple[int, int]):
    lin = cols * shape[0] + rows
    uniq, slot = np.unique(lin, return_inverse=True)
    indptr = np.concatenate([[0], np.cumsum(np.bincount(uniq // shape[0], minlength=shape[1]))])
    return rows, cols, slot.ravel(), indptr.astype(np.int32), (uniq % shape[0]).astype(np.int32)


def coo_to_csc(rows: np.ndarray, cols: np.ndarray, vals: np.ndarray, shape: tuple[int, int]):
    """``csc_matrix((vals, (rows, cols)), shape)`` (duplicates summed, indices sorted), with the
    conversion cached per sparsity pattern: along a branch the pattern of the collocation matrices
    changes only when a delayed point moves to another mesh interval, and the COO sort of scipy
    cost more than the C assembly of the entries (measured on the P0 branch at ``Kc = 0.1``)."""
    rows = np.asarray(rows, np.int64)
    cols = np.asarray(cols, np.int64)
    key = (tuple(shape), len(rows))
    with _PATTERNS_LOCK:
        cands = list(_PATTERNS.get(key, ()))
    pat = next((p for p in cands if np.array_equal(p[0], rows) and np.array_equal(p[1], cols)), None)
    if pat is None:
        pat = _pattern(rows, cols, shape)
        with _PATTERNS_LOCK:
            if len(_PATTERNS) > 64:
                _PATTERNS.clear()
            _PATTERNS[key] = [pat] + cands[:3]
    data = np.bincount(pat[2], weights=vals, minlength=len(pat[4]))
    # copies of the cached index arrays: in-place methods (eliminate_zeros) must not change the cache
    return sps.csc_matrix((data, pat[4].copy(), pat[3].copy()), shape=shape)


def refined_solve(lu, A, b: np.ndarray, system: str, *, row: int | None = None,
                  delta: np.ndarray | None = None, rtol: float = 1e-14, maxiter: int = 5,
                  fallback: bool = True) -> np.ndarray | None:
    """``A^-1 b`` from the LU of a nearby matrix ``B`` (no new factorisation when it suffices).

    ``B`` is the last matrix a Newton iteration factorised (at a point within
    the last step of ``A``'s, or a few steps for a chord iteration), with row
    ``row`` differing from ``A``'s by ``-delta`` when given (the phase row of
    another reference orbit), which the Sherman-Morrison formula corrects
    exactly.  Iterative refinement on ``A`` itself then runs until the
    backward error ``|b - A x|_inf <= rtol (|A|_inf |x|_inf + |b|_inf)`` --
    that of a direct solve, near the rounding level -- and a fresh LU of ``A``
    is used when it does not get there in ``maxiter`` steps (``B`` too far
    from ``A``, e.g. next to a fold for the fixed-parameter matrix); without
    ``fallback`` None is returned then.
    """
    solve = lu.solve
    if row is not None:
        e = np.zeros(A.shape[0])
        e[row] = 1.0
        w = lu.solve(e)
        den = 1.0 + float(delta @ w)
        if abs(den) > 1e-8 * (1.0 + float(np.abs(delta) @ np.abs(w))):
            def solve(v, w=w, den=den):
                x = lu.solve(v)
                return x - w * (float(delta @ x) / den)
        else:
            solve = None
    if solve is not None:
        anorm = float(abs(A).sum(axis=1).max())
        bnorm = float(np.max(np.abs(b)))
        x = solve(b)
        for _ in range(maxiter + 1):
            r = b - A @ x
            if not np.all(np.isfinite(r)):
                break
            if np.max(np.abs(r)) <= rtol * (anorm * float(np.max(np.abs(x))) + bnorm):
                return x
            x = x + solve(r)
    if not fallback:
        return None
    return finite(factorize(A, system).solve(b), system)
