"""Hopf points of models with several constant delays: scans that cannot miss a crossing, Newton in C.

The characteristic function of the emitted kernels is
``D(lam) = sum_m c_m(lam) exp(-lam sum_k m_k tau_k)`` for any number of delays.
Two scans locate the Hopf points along one parameter; each candidate is then
polished by Newton on ``D(i w; q) = 0`` in C (``csrc/dde_hopf.c``, generic in the
delays) and its direction is ``Re dlam/dq = Re(-D_q / D_lam)``.

* **Along a delay** ``tau_j`` that enters linearly (``m_j in {0, 1}``) and not in
  the coefficients: ``D = A(lam) + B(lam) e^{-lam tau_j}`` with ``A, B``
  independent of ``tau_j``.  The crossing frequencies solve
  ``|A(i w)|^2 = |B(i w)|^2`` -- whatever ``tau_j`` -- and the delays follow,
  ``tau_j = (-arg(-A/B) mod 2 pi + 2 pi k)/w`` (Cooke & van den Driessche's
  reduction with ``A, B`` quasi-polynomials).  ``w`` is bounded: no root with
  ``|c_0(i w)| > sum_{m != 0} |c_m(i w)|``; on ``(0, w_max]`` the function is
  sampled finer than its oscillation (``pi/(16 s)``, ``s`` the largest delay sum
  in ``A, B``) and every sign change bracketed.
* **Along any other parameter**: the number of unstable roots of the
  pseudospectral discretisation (:func:`count_unstable`) on a grid; an interval
  where it changes is bisected onto the crossing, the frequency is read from
  the rightmost roots there.  Intervals where the count does not change but a
  root pair sits within a tenth of the interval's count-changing reach of the
  axis at either end are also bisected, so pairs crossing in and out within
  one interval are separated.

References
----------
K. L. Cooke, P. van den Driessche, Funkcialaj Ekvacioj 29 (1986) 77-90.
D. Breda, S. Maset, R. Vermiglio, SIAM J. Sci. Comput. 27 (2005) 482-495.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

from ..model import DDEModel
from .charfun import HopfPoint, polish_candidates

__all__ = ["char_terms", "char_on_axis", "delay_split", "hopf_points_multi"]


def char_terms(ext, name: str, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Coefficients ``c`` (shape (terms, degree + 1), ascending) and powers (terms, nd) of ``D``."""
    nt, deg, powers, coef = ext.char_coef(name, p)
    c = np.frombuffer(coef, dtype=float).reshape(nt, deg + 1).copy()
    pw = np.asarray(powers, dtype=int).reshape(nt, -1)
    return c, pw


def char_on_axis(c: np.ndarray, powers: np.ndarray, taus: np.ndarray, w: np.ndarray,
                 rows: np.ndarray | None = None) -> np.ndarray:
    """``sum_m c_m(i w) exp(-i w powers_m . taus)`` over ``rows`` (all terms by default), shape of ``w``."""
    w = np.asarray(w, dtype=float)
    lam = 1j * w
    out = np.zeros(w.shape, dtype=complex)
    for m in (range(len(c)) if rows is None else rows):
        out += np.polynomial.polynomial.polyval(lam, c[m]) * np.exp(-lam * float(powers[m] @ taus))
    return out


def delay_split(c, powers, taus, j):
    """Rows of ``A`` and ``B`` in ``D = A + B e^{-lam tau_j}`` and the delays of ``A, B`` without ``tau_j``.

    Returns ``None`` when ``tau_j`` enters with a power other than 0 or 1.
    """
    pj = powers[:, j]
    if np.any((pj != 0) & (pj != 1)):
        return None
    rest = taus.copy()
    rest[j] = 0.0
    return np.flatnonzero(pj == 0), np.flatnonzero(pj == 1), rest


def _omega_bound(c: np.ndarray, powers: np.ndarray) -> float:
    """``w_max``: beyond it ``|c_0(i w)| > sum_{m != 0} |c_m(i w)|`` (no root on the axis)."""
    i0 = np.flatnonzero(~powers.any(axis=1))
    if len(i0) != 1:
        return math.inf
    ws = np.geomspace(1e-6, 1e8, 1401)
    lam = 1j * ws
    a0 = np.abs(np.polynomial.polynomial.polyval(lam, c[i0[0]]))
    rest = sum(np.abs(np.polynomial.polynomial.polyval(lam, c[m])) for m in range(len(c)) if m != i0[0])
    bad = np.flatnonzero(a0 <= rest)
    if len(bad) and bad[-1] >= len(ws) - 2:
        return math.inf  # neutral or not dominated: no bound
    return float(ws[bad[-1] + 1]) if len(bad) else 1e-6


def _delay_candidates(c, powers, taus, j, lo, hi) -> list[tuple[float, float]] | None:
    split = delay_split(c, powers, taus, j)
    if split is None:
        return None
    ia, ib, rest = split
    if len(ib) == 0 or not np.any(c[ib]):
        return []  # tau_j plays no part in D: no crossing along it
    wmax = _omega_bound(c, powers)
    if not math.isfinite(wmax):
        return None
    s = max([float(powers[m] @ rest) for m in range(len(c))] + [1e-12])
    dw = min(wmax / 4000.0, math.pi / (16.0 * s))
    ws = np.linspace(0.0, wmax, int(math.ceil(wmax / dw)) + 1)[1:]

    def h(w):
        a = char_on_axis(c, powers, rest, np.atleast_1d(w), ia)
        b = char_on_axis(c, powers, rest, np.atleast_1d(w), ib)
        return np.abs(a) ** 2 - np.abs(b) ** 2

    hv = h(ws)
    roots = [float(ws[i]) for i in np.flatnonzero(hv == 0.0)]
    for i in np.flatnonzero(hv[:-1] * hv[1:] < 0):
        roots.append(brentq(lambda x: float(h(x)[0]), ws[i], ws[i + 1], xtol=1e-14, rtol=1e-14))
    out = []
    for w in roots:
        a = char_on_axis(c, powers, rest, np.array([w]), ia)[0]
        b = char_on_axis(c, powers, rest, np.array([w]), ib)[0]
        if b == 0:
            continue
        base = (-np.angle(-a / b)) % (2 * math.pi) / w
        k0 = max(0, math.floor((lo - base) * w / (2 * math.pi)))
        k = k0
        while True:
            tj = base + 2 * math.pi * k / w
            if tj > hi + 1e-9 * max(1.0, abs(hi)):
                break
            if tj >= lo - 1e-9 * max(1.0, abs(lo)):
                out.append((tj, w))
            k += 1
    return out


def _count_candidates(m: DDEModel, vals: dict, vary: str, lo: float, hi: float,
                      grid: int) -> list[tuple[float, float]]:
    from .spectrum import count_unstable, rightmost_roots

    def count(q):
        return count_unstable(m, dict(vals, **{vary: q}))

    def near_axis(q):
        r = rightmost_roots(m, dict(vals, **{vary: q}), k=6)
        r = r[r.imag > 1e-9]
        return r

    qs = np.linspace(lo, hi, grid)
    counts = [count(q) for q in qs]
    out: list[tuple[float, float]] = []

    def locate(a, ca, b, cb, depth):
        if depth > 40 or b - a <= 1e-12 * max(1.0, abs(a)):
            r = near_axis(0.5 * (a + b))
            if len(r):
                z = r[np.argmin(np.abs(r.real))]
                out.append((0.5 * (a + b), float(z.imag)))
            return
        mid = 0.5 * (a + b)
        cm = count(mid)
        if cm != ca:
            locate(a, ca, mid, cm, depth + 1)
        if cm != cb:
            locate(mid, cm, b, cb, depth + 1)

    for i in range(grid - 1):
        a, b = qs[i], qs[i + 1]
        if counts[i] != counts[i + 1]:
            locate(a, counts[i], b, counts[i + 1], 0)
        else:
            # a pair could cross in and out within the interval: split while a pair sits close
            ra, rb = near_axis(a), near_axis(b)
            close = [z for z in (*ra, *rb) if abs(z.real) < 0.05 * max(abs(z), 1e-3)]
            if close:
                sub = np.linspace(a, b, 9)
                cs = [count(q) for q in sub]
                for k in range(8):
                    if cs[k] != cs[k + 1]:
                        locate(sub[k], cs[k], sub[k + 1], cs[k + 1], 0)
    return out


def hopf_points_multi(m: DDEModel, ext, vals: dict, vary: str, lo: float, hi: float, *,
                      grid: int = 400, tol: float = 1e-13) -> list[HopfPoint]:
    """All Hopf points of a model with several delays as ``vary`` runs over ``[lo, hi]``.

    Parameters
    ----------
    m : DDEModel
        A compiled model with characteristic kernels and ``>= 1`` delays.
    ext : module
        Its extension.
    vals : dict
        All parameter values (resolved).
    vary : str
        The parameter to vary.
    lo, hi : float
        The range.
    grid : int
        Grid points of the counting scan (not used along a delay entering
        linearly: that scan is exact).
    tol : float
        Newton tolerance.

    Returns
    -------
    list of HopfPoint
        Sorted by ``value``, then ``omega``.
    """
    iv = m.param_names.index(vary)
    p0 = np.ascontiguousarray(m.param_vector(vals), dtype=float)
    taus = np.array([vals[d] for d in m.delays], dtype=float)
    cands = None
    if vary in m.delays:
        j = m.delays.index(vary)
        c, pw = char_terms(ext, m.name, p0)
        p1 = p0.copy()
        p1[iv] = p0[iv] * 1.37 + 0.5
        c1, _ = char_terms(ext, m.name, p1)
        if np.allclose(c, c1, rtol=1e-14, atol=0.0):  # coefficients free of tau_j
            cands = _delay_candidates(c, pw, taus, j, lo, hi)
    if cands is None:
        cands = _count_candidates(m, vals, vary, lo, hi, grid)
    return polish_candidates(ext, m, vals, p0, iv, vary, (lo, hi), cands, tol)
