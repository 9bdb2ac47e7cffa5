"""Unstable characteristic roots counted by the argument principle on the imaginary axis.

For a retarded DDE, ``D(lam) = det(lam I - A_0 - sum_k A_k exp(-lam tau_k))``
behaves as ``lam^n`` on large half-circles in ``Re lam >= 0`` (there
``|exp(-lam tau)| <= 1``), so with no root on the axis the number of roots in
the open right half-plane is::

    N = n/2 - (1/pi) * (change of arg D(i omega) for omega from 0 to infinity).

The change is accumulated on ``[0, Omega]`` on samples that are *certified*:
on ``[a, b]``, ``|D(i omega) - D(i a)| <= L (b - a)`` with ``L`` a bound on
``|D'|`` (Hadamard's inequality on the columns of the matrix and of its
derivative), so ``L (b - a) < |D(i a)|`` keeps ``D`` in a disc that excludes
0 and the argument turns by less than ``pi/2`` between the samples.
Intervals that fail are bisected (vectorised rounds).  Beyond
``Omega = b / sin(pi / (4 n))`` (``b`` a bound of ``||A_0|| + sum ||A_k||``)
``arg D(i omega) - n pi/2 = arg det(I - B / (i omega))`` stays within
``pi/4`` and tends to 0: the tail is that angle at ``Omega``.

The count is refused (``None``, with the reason) rather than guessed when a
root may lie within ``rho = 1e-7 max(omega, 1/tau_max)`` of the axis (the
certified margin ``L rho`` is not met: there the count depends on the
tolerance of :func:`codegen.analysis.spectrum.count_unstable`, which decides),
when ``D(0)`` is near zero, when the sample budget is exhausted, when
``tau_max Omega eps > 1/4`` (the oscillation of ``exp(-i omega tau)`` is finer
than the doubles near ``Omega``), or when the
winding is not within 1e-3 of an integer (rounding).  The cost grows with
``tau_max * Omega`` (the oscillation of ``exp(-i omega tau)``), not with the
size of a discretisation: milliseconds at ``tau = 60``.

References
----------
G. Stepan, Retarded Dynamical Systems: Stability and Characteristic
Functions, Longman 1989 (the argument formula on the imaginary axis);
J. Hadamard's determinant inequality ``|det M| <= prod_j ||M e_j||``.
"""

from __future__ import annotations

import math

import numpy as np

from .pseudospectral import balance

__all__ = ["MARGIN", "count_by_argument"]

MAX_SAMPLES = 400_000
MAX_STATES = 8          # the bound on |D'| is a product of n - 1 column norms: loose for many states
MARGIN = 1e-7          # relative distance from the axis within which a root makes the count refuse
_EPS = np.finfo(float).eps


def _dets(w: np.ndarray, B0: np.ndarray, B: np.ndarray, taus: np.ndarray) -> np.ndarray:
    """``D(i w)`` for a vector ``w``."""
    n = B0.shape[0]
    M = (1j * w)[:, None, None] * np.eye(n)[None] - B0[None]
    for Bk, t in zip(B, taus):
        M = M - np.exp(-1j * w * t)[:, None, None] * Bk[None]
    return np.linalg.det(M)


def count_by_argument(A0: np.ndarray, A: np.ndarray, taus: np.ndarray,
                      max_samples: int = MAX_SAMPLES) -> tuple[int | None, dict]:
    """Number of roots of ``det(lam I - A0 - sum_k A[k] exp(-lam taus[k]))`` with ``Re lam > 0``.

    Parameters
    ----------
    A0 : ndarray, shape (n, n)
    A : ndarray, shape (nd, n, n)
    taus : ndarray, shape (nd,)
        Delays (>= 0).
    max_samples : int
        Budget of evaluations of ``D`` on the axis.

    Returns
    -------
    count : int or None
        ``None`` when the count cannot be certified (see the module notes).
    info : dict
        ``samples``, ``omega_max``, ``winding`` (the computed ``N`` before
        rounding) and ``reason`` (``"certified"`` or why not); ``unresolvable``
        (True) when ``tau_max Omega eps > 1/4``.
    """
    n = A0.shape[0]
    if n > MAX_STATES:
        return None, {"samples": 0, "omega_max": 0.0, "winding": float("nan"),
                      "reason": f"{n} states: Hadamard's bound is too loose above {MAX_STATES}"}
    live = [k for k in range(len(taus)) if np.any(A[k] != 0.0)]
    B0, B = balance(A0, A[live]) if live else (A0, A[:0])
    tk = np.asarray(taus, float)[live]
    tmax = float(tk.max()) if len(tk) else 1.0
    info = {"samples": 0, "omega_max": 0.0, "winding": float("nan"), "reason": ""}
    c = np.linalg.norm(B0, axis=0) + sum(np.linalg.norm(Bk, axis=0) for Bk in B)   # column bounds
    bnorm = np.linalg.norm(B0, 2) + sum(np.linalg.norm(Bk, 2) for Bk in B)
    omega = max(bnorm / math.sin(math.pi / (4 * n)), 1.0 / tmax)
    info["omega_max"] = omega
    # exp(-i omega tau) turns once per 2 pi / tau: when that is below the spacing of the doubles
    # near Omega no sampling resolves it (and a huge delay makes the first step subnormal)
    if tmax * omega * _EPS > 0.25:
        info["reason"] = (f"the delay {tmax:.3g} times the frequency bound {omega:.3g}: its oscillation "
                          "on the axis is not resolved in double precision")
        info["unresolvable"] = True
        return None, info
    sd = sum((t * np.linalg.norm(Bk, axis=0) for Bk, t in zip(B, tk)), np.zeros(n))

    def rho_at(w):          # the margin from the axis
        return MARGIN * np.maximum(w, 1.0 / tmax)

    def lip(w):             # bound of |D'| on the discs of radius rho around i [0, w]
        g = np.exp(rho_at(w) * tmax)[:, None]                 # |exp(-lam tau)| for Re lam >= -rho
        cols = (w + rho_at(w))[:, None] + c[None, :] * g      # column norms of the matrix
        d = 1.0 + g * sd[None, :]                             # ... and of its derivative
        out = np.zeros(len(w))
        for j in range(n):
            out += d[:, j] * np.prod(np.delete(cols, j, axis=1), axis=1)
        return out

    def floor(w):           # rounding of det by LU: n eps prod of column norms, with room
        return 64 * n * _EPS * np.prod(w[:, None] + c[None, :], axis=1)

    # start: steps of a quarter of the delay's oscillation, then geometric to Omega
    h0 = math.pi / (4 * tmax)
    lin = np.arange(0.0, min(omega, 64 / tmax), h0)
    w = np.unique(np.concatenate([lin, np.geomspace(max(lin[-1], h0), omega, 64), [omega]]))
    D = _dets(w, B0, B, tk)
    for _ in range(200):
        a, b = w[:-1], w[1:]
        need = lip(b) * ((b - a) + rho_at(b)) + floor(b)
        bad = np.abs(D[:-1]) <= need
        if not bad.any():
            break
        # an interval that cannot shrink below the margin: a root may be that close to the axis
        if np.any(bad & (np.abs(D[:-1]) <= lip(b) * 2 * rho_at(b) + floor(b))):
            info.update(samples=len(w), reason="a root may lie within the margin of the imaginary axis")
            return None, info
        mid = 0.5 * (a[bad] + b[bad])
        if len(w) + len(mid) > max_samples:
            info.update(samples=len(w), reason=f"more than {max_samples} samples needed")
            return None, info
        w = np.concatenate([w, mid])
        D = np.concatenate([D, _dets(mid, B0, B, tk)])
        order = np.argsort(w, kind="stable")
        w, D = w[order], D[order]
    else:
        info.update(samples=len(w), reason="refinement did not finish")
        return None, info
    info["samples"] = len(w)
    if abs(D[0]) <= floor(np.zeros(1))[0] + lip(np.zeros(1))[0] * rho_at(np.zeros(1))[0]:
        info["reason"] = "D(0) is near zero (a root at or near lam = 0)"
        return None, info
    turn = float(np.sum(np.angle(D[1:] / D[:-1])))
    Bt = B0 + sum(np.exp(-1j * omega * t) * Bk for Bk, t in zip(B, tk))
    tail = -float(np.angle(np.linalg.det(np.eye(n) - Bt / (1j * omega))))
    N = n / 2 - (turn + tail) / math.pi
    info["winding"] = N
    if abs(N - round(N)) > 1e-3 or round(N) < 0:
        info["reason"] = f"the winding {N:.6f} is not an integer"
        return None, info
    info["reason"] = "certified"
    return int(round(N)), info
