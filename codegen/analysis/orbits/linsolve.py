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
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse.linalg as spla

__all__ = ["SolverSettings", "chord_next", "factorize", "settings", "solver_settings"]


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
        return spla.splu(A, permc_spec=permc_spec or settings().permc_spec)
    except RuntimeError as e:
        raise OrbitSolveError(f"singular {system} ({e})") from None


def finite(dz: np.ndarray, step: str) -> np.ndarray:
    """``dz`` or OrbitSolveError when it has a non-finite entry."""
    from .collocation import OrbitSolveError
    if not np.all(np.isfinite(dz)):
        raise OrbitSolveError(f"{step} is not finite")
    return dz
