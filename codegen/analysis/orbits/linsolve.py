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

Chord steps: Newton keeps the LU of the previous iteration once its scaled
step is below ``chord_start`` (the Jacobian then differs from the current
one by ``O(step)``, so the next step contracts by ``O(step)`` too: the
iteration count of the quadratic method is kept) and refactors as soon as a
chord step fails to contract by ``chord_rate``.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse.linalg as spla

__all__ = ["SolverSettings", "factorize", "settings", "solver_settings"]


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
        _CURRENT.remove(new)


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
