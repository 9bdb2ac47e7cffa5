"""Rightmost characteristic roots of the linearisation at an equilibrium.

At the equilibrium ``u*`` the model linearises to::

    u'(t) = A_0 u(t) + sum_k A_k u(t - tau_k),

with ``A_0 = df/du`` and ``A_k = df/du(t - tau_k)`` from the compiled ``jac_u`` and
``jac_ud`` kernels.  Its characteristic roots are the zeros of
``det Delta(lam)``, ``Delta(lam) = lam I - A_0 - sum_k A_k exp(-lam tau_k)``.

They are computed in two stages:

1. **Pseudospectral discretisation** of the infinitesimal generator of the
   solution semigroup on ``C([-tau_max, 0], R^n)`` (Breda, Maset & Vermiglio
   2005): the generator ``phi -> phi'`` with domain
   ``phi'(0) = A_0 phi(0) + sum_k A_k phi(-tau_k)`` is collocated at the
   ``N + 1`` Chebyshev extremal nodes ``theta_j = tau_max (cos(j pi / N) - 1) / 2``.
   Rows ``j = 1..N`` are the Chebyshev differentiation matrix, the block row
   ``j = 0`` is the splicing condition with ``phi(-tau_k)`` by barycentric
   Lagrange interpolation.  The eigenvalues of this ``n (N + 1)`` square
   matrix (LAPACK ``geev`` through :func:`numpy.linalg.eigvals`) converge
   spectrally to the rightmost characteristic roots.  The state space is
   first balanced by a diagonal similarity, for stiff models.  ``N`` grows
   from 20 by x1.5 until the rightmost roots agree for two successive ``N``.
2. **Newton polishing** of each candidate on ``det Delta(lam) = 0`` with the
   step ``-1 / trace(Delta(lam)^{-1} Delta'(lam))`` (Jacobi's formula),
   ``Delta'(lam) = I + sum_k tau_k A_k exp(-lam tau_k)``.

References
----------
D. Breda, S. Maset, R. Vermiglio, Pseudospectral differencing methods for
characteristic roots of delay differential equations, SIAM J. Sci. Comput. 27
(2005) 482-495.

D. Breda, S. Maset, R. Vermiglio, TRACE-DDE: a tool for robust analysis and
characteristic equations for delay differential equations, in Topics in Time
Delay Systems, LNCIS 388, Springer 2009, 145-155.

L. N. Trefethen, Spectral Methods in MATLAB, SIAM 2000, ch. 6 (Chebyshev
differentiation matrix); J.-P. Berrut, L. N. Trefethen, Barycentric Lagrange
interpolation, SIAM Review 46 (2004) 501-517.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ..build.extension import extension_for_model
from ..model import DDEModel
from ..models import as_model
from ..simulate.equilibrium import equilibrium
from ..simulate.validate import check_int, check_memory, check_options
from .count_arg import MARGIN as ARG_MARGIN
from .count_arg import count_by_argument
from .pseudospectral import N_MIN, balance, generator_matrix

__all__ = [
    "N_MAX",
    "N_MIN",
    "N_START",
    "SpectrumInfo",
    "count_unstable",
    "crossing_direction",
    "generator_matrix",
    "linearization",
    "rightmost_roots",
]

#: First ``N`` of the automatic selection.
N_START = 20
#: Largest ``N`` of the automatic selection (the matrix has ``n (N_MAX + 1)`` rows).
N_MAX = 320

# Automatic N: N_START, then x1.5 (rounded to an even integer) up to N_MAX.
_N_GROWTH = 1.5
# Two successive N agree when every matched root moved by less than this,
# relative to max(|lam|, 1/tau_max): polished roots are exact to ~1e-15, raw
# pseudospectral ones to the discretisation error (spectral in N, but limited
# by rounding in eig, ~eps * ||A_N||, for stiff models).
_AGREE_POLISHED = 1e-9
_AGREE_RAW = 1e-7
# Newton stops when the step is below this (relative to the root scale) ...
_NEWTON_TOL = 1e-13
_NEWTON_MAXITER = 40
# ... and its result is kept only within this distance (relative to
# max(|candidate|, 1/tau_max)) of the candidate: otherwise the candidate was
# spurious or under-resolved and Newton ran to another root.
_NEAR = 1e-2
# Polished roots closer than this (relative) are the same root.
_DUPLICATE = 1e-8


@dataclass
class SpectrumInfo:
    """Diagnostics of :func:`rightmost_roots`.

    Attributes
    ----------
    N : int
        Number of Chebyshev intervals of the discretisation used (0 when the
        delayed Jacobians vanish and the roots are the eigenvalues of ``A_0``).
    tried : list of int
        Every ``N`` discretised, in order.
    converged : bool
        Whether the automatic selection found two successive ``N`` that agree
        (always true for a fixed ``N`` or a delay-free linearisation).
    polished : ndarray of bool, shape (m,)
        Per returned root: Newton converged near the candidate.
    residual : ndarray, shape (m,)
        Per returned root, the relative backward error
        ``sigma_min(Delta(lam)) / (|lam| + ||A_0|| + sum_k ||A_k|| |exp(-lam tau_k)|)``
        (2-norms, state-balanced matrices, see Notes of :func:`rightmost_roots`):
        ``lam`` is an exact root for Jacobians perturbed by this relative amount
        (Tisseur, Linear Algebra Appl. 309 (2000) 339-361).  ~1e-16 when polished.
    equilibrium : ndarray, shape (n,)
        The equilibrium ``u*``.
    A0 : ndarray, shape (n, n)
        ``df/du`` at ``u*``.
    A : ndarray, shape (nd, n, n)
        ``df/du(t - tau_k)`` at ``u*``.
    taus : ndarray, shape (nd,)
        The delays.
    notes : list of str
        Remarks on fallbacks taken.
    """

    N: int
    tried: list[int]
    converged: bool
    polished: np.ndarray
    residual: np.ndarray
    equilibrium: np.ndarray
    A0: np.ndarray
    A: np.ndarray
    taus: np.ndarray
    notes: list[str] = field(default_factory=list)


# -- linearisation ------------------------------------------------------------------------------

def linearization(model: str | DDEModel, params: Mapping[str, float] | None = None
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Equilibrium and Jacobians of the linearised DDE.

    Parameters
    ----------
    model : str or DDEModel
        A compiled model (built-in name or ``DDEModel``).
    params : mapping, optional
        Overrides of the default parameters, by name.

    Returns
    -------
    u : ndarray, shape (n,)
        The equilibrium ``u*``.
    A0 : ndarray, shape (n, n)
        ``df/du`` at ``(u*, u*, ..., u*)``.
    A : ndarray, shape (nd, n, n)
        ``A[k] = df/du(t - tau_k)`` for the ``nd`` delays, in ``model.delays`` order.
    taus : ndarray, shape (nd,)
        The delay values.

    Raises
    ------
    ValueError
        For invalid parameters (naming them), non-autonomous models, a failed
        equilibrium Newton, or non-finite Jacobians.
    """
    m = as_model(model)
    if not m.autonomous:
        raise ValueError(f"model {m.name} is not autonomous: its linearisation has no constant "
                         "characteristic equation")
    vals = m.resolve(params, scope="equilibrium")
    u = equilibrium(m, vals)
    n, nd = m.n, len(m.delays)
    p = np.ascontiguousarray(m.param_vector(vals), dtype=float)
    ext = extension_for_model(m)
    ud = np.ascontiguousarray(np.tile(u, nd))
    A0 = np.frombuffer(ext.kernel(m.name, "jac_u", 0.0, u, ud, p), dtype=float).reshape(n, n).copy()
    if nd:
        A = np.frombuffer(ext.kernel(m.name, "jac_ud", 0.0, u, ud, p),
                          dtype=float).reshape(nd, n, n).copy()
    else:
        A = np.zeros((0, n, n))
    if not (np.all(np.isfinite(A0)) and np.all(np.isfinite(A))):
        raise ValueError(f"the Jacobians of model {m.name} at the equilibrium {list(u)} are not finite")
    taus = np.array([vals[d] for d in m.delays], dtype=float)
    return u, A0, A, taus


# -- discretisation -------------------------------------------------------------------------------


# -- characteristic matrix and Newton ---------------------------------------------------------------

def _delta(lam: complex, A0: np.ndarray, A: np.ndarray, taus: np.ndarray
           ) -> tuple[np.ndarray, np.ndarray]:
    """``Delta(lam)`` and ``Delta'(lam)``, shape (n, n) each (``A`` without zero blocks)."""
    n = A0.shape[0]
    eye = np.eye(n)
    if not len(taus):
        return lam * eye - A0, eye
    with np.errstate(over="ignore", invalid="ignore"):
        e = np.exp(-lam * taus)[:, None, None]
        S = (e * A).sum(axis=0)
        dS = (e * taus[:, None, None] * A).sum(axis=0)
    return lam * eye - A0 - S, eye + dS


def _residual(lam: complex, A0, A, taus) -> float:
    """Backward error ``sigma_min(Delta) / (|lam| + ||A_0|| + sum ||A_k|| |exp(-lam tau_k)|)``."""
    Dl, _ = _delta(lam, A0, A, taus)
    if not np.all(np.isfinite(Dl)):
        return math.nan
    with np.errstate(over="ignore"):
        scale = abs(lam) + np.linalg.norm(A0, 2) + sum(
            np.linalg.norm(Ak, 2) * abs(np.exp(-lam * tk)) for Ak, tk in zip(A, taus))
    if not np.isfinite(scale) or scale == 0:
        return math.nan
    return float(np.linalg.svd(Dl, compute_uv=False)[-1] / scale)


def _newton(lam0: complex, A0, A, taus, scale: float, radius: float = math.inf
            ) -> tuple[complex, bool]:
    """Newton on ``det Delta(lam) = 0`` from ``lam0``: ``(root, converged)``.

    The step is ``-det / det' = -1 / trace(Delta^{-1} Delta')``; a real start
    stays real.  Gives up when an iterate leaves the disc ``|lam - lam0| <= radius``.
    """
    lam = complex(lam0)
    real = lam.imag == 0.0
    for _ in range(_NEWTON_MAXITER):
        Dl, dD = _delta(lam, A0, A, taus)
        if not (np.all(np.isfinite(Dl)) and np.all(np.isfinite(dD))):
            return lam, False
        try:
            tr = np.trace(np.linalg.solve(Dl, dD))
        except np.linalg.LinAlgError:
            return lam, True                 # Delta singular: lam is a root to working precision
        if not np.isfinite(tr) or tr == 0:
            return lam, False
        step = -1.0 / tr
        if real:
            step = complex(step.real, 0.0)
        lam = lam + step
        if not np.isfinite(lam) or abs(lam - lam0) > radius:
            return lam, False
        if abs(step) <= _NEWTON_TOL * max(abs(lam), scale):
            return lam, True
    return lam, False


# -- roots ------------------------------------------------------------------------------------------

def _order(roots: np.ndarray) -> np.ndarray:
    """Sort by decreasing real part; of a conjugate pair the one with Im > 0 first."""
    return np.lexsort((-roots.imag, -roots.real))


def _with_conjugates(roots: list[complex]) -> np.ndarray:
    out = [r for q in roots for r in ((q, q.conjugate()) if q.imag > 0 else (q,))]
    a = np.array(out, dtype=complex)
    return a[_order(a)]


def _polish_candidates(cands: np.ndarray, k: int, A0, A, taus, scale: float) -> np.ndarray:
    """Newton-polished roots from the candidates (sorted by decreasing real part).

    Upper-half-plane candidates are polished in turn; a result is kept when
    Newton converged within ``_NEAR max(|c|, scale)`` of the candidate ``c`` and
    is not a duplicate.  The scan stops once ``k`` roots (with conjugates) are
    known and no later candidate can polish to the right of the ``k``-th.
    Returns the roots with their conjugates, sorted.
    """
    found: list[complex] = []
    kth = -math.inf
    for c in cands:
        if c.imag < 0:
            continue
        rad = _NEAR * max(abs(c), scale)
        if c.real + rad < kth:
            break
        r, ok = _newton(c, A0, A, taus, scale, radius=2.0 * rad)
        if not ok or abs(r - c) > rad:
            continue
        if abs(r.imag) <= _DUPLICATE * max(abs(r), scale):
            r = complex(r.real, 0.0)
        elif r.imag < 0:
            r = r.conjugate()                # crossed the axis: its conjugate is the same pair
        if any(abs(r - q) <= _DUPLICATE * max(abs(r), scale) for q in found):
            continue
        found.append(r)
        allr = _with_conjugates(found)
        if len(allr) >= k:
            kth = allr[k - 1].real
    return _with_conjugates(found)


def _matched(ev: np.ndarray, prev: np.ndarray, tol: float, scale: float) -> np.ndarray:
    """The eigenvalues of ``ev`` with one of ``prev`` within ``tol max(|lam|, scale)``."""
    if not len(prev):
        return ev[:0]
    d = np.abs(ev[:, None] - prev[None, :]).min(axis=1)
    return ev[d <= tol * np.maximum(np.abs(ev), scale)]


def _take(roots: np.ndarray, k: int) -> int:
    """How many of the sorted ``roots`` to return: ``k``, or ``k + 1`` to keep a pair whole."""
    m = min(k, len(roots))
    if 0 < m < len(roots) and roots[m - 1].imag > 0 and roots[m] == roots[m - 1].conjugate():
        m += 1
    return m


def _agree(a: np.ndarray, b: np.ndarray, tol: float, scale: float) -> bool:
    if len(a) != len(b):
        return False
    return bool(np.all(np.abs(a - b) <= tol * np.maximum(np.abs(a), scale)))


def _n_sequence(n_start: int) -> list[int]:
    seq = [n_start]
    while seq[-1] < N_MAX:
        nxt = int(2 * math.ceil(_N_GROWTH * seq[-1] / 2))
        seq.append(min(nxt, N_MAX))
    return seq


def rightmost_roots(model: str | DDEModel, params: Mapping[str, float] | None = None, k: int = 6, *,
                    N: int | None = None, polish: bool = True, return_info: bool = False
                    ) -> np.ndarray | tuple[np.ndarray, SpectrumInfo]:
    """The ``k`` rightmost characteristic roots of the linearisation at the equilibrium.

    Parameters
    ----------
    model : str or DDEModel
        A compiled model (built-in name or ``DDEModel``).
    params : mapping, optional
        Overrides of the default parameters, by name.
    k : int
        Number of roots wanted, ``>= 1``.
    N : int, optional
        Number of Chebyshev intervals on ``[-tau_max, 0]`` (``>= N_MIN = 4``).
        By default it is chosen automatically from ``N_START = 20`` growing by
        x1.5 (even): ``N = 20, 30, 46, 70, 106, 160, 240, 320 = N_MAX``:

        * with ``polish``: stop at the first ``N`` whose ``k`` rightmost polished
          roots agree with those of the previous ``N`` (same number, each
          within ``1e-9 max(|lam|, 1/tau_max)``); typically ``N = 30``;
        * without: an eigenvalue of the discretisation is accepted when the
          previous ``N`` has one within ``1e-7 max(|lam|, 1/tau_max)``; stop at
          the first ``N`` with ``k`` accepted.

        If ``N_MAX`` is reached first, a ``RuntimeWarning`` is issued and the
        roots found at ``N_MAX`` are returned (``info.converged`` is false).
        With a given ``N`` and ``polish=False`` the ``k`` rightmost eigenvalues
        of that discretisation are returned unfiltered: they may include
        spurious ones of large modulus.
    polish : bool
        Refine each candidate by Newton's method on ``det Delta(lam) = 0``.  A
        polished value is kept only when Newton converged within
        ``1e-2 max(|candidate|, 1/tau_max)`` of the candidate; candidates that
        fail (spurious or under-resolved eigenvalues of the discretisation)
        are discarded, and roots equal to ``1e-8`` relative are merged.
        Without polishing, the eigenvalues of the discretisation are returned;
        besides being less accurate (~1e-12 relative for the examples of the
        tests), they may include pseudo-eigenvalues that are no roots, e.g.
        the eigenvalue of ``A_0`` of a fast non-delayed component (the LuGre
        bristle mode) which persists under refinement.
    return_info : bool
        Also return a :class:`SpectrumInfo`.

    Returns
    -------
    roots : ndarray of complex, shape (m,)
        Sorted by decreasing real part, the member with ``Im > 0`` of a
        conjugate pair first.  ``m = k``, or ``k + 1`` when the ``k``-th root's
        conjugate would be cut off (pairs are kept whole).  Real roots have
        zero imaginary part, and pairs are exact conjugates.  A multiple root
        is listed once.  When the delayed Jacobians vanish (e.g. ``Kc = 0`` for
        the friction oscillator) or the model has no delay, the characteristic
        function is a polynomial with exactly ``n`` roots, the eigenvalues of
        ``A_0`` (computed directly, then polished): ``m = min(k, n)``.
    info : SpectrumInfo
        Only with ``return_info=True``.

    Raises
    ------
    ValueError
        Naming the argument: ``k < 1``, ``N < N_MIN`` or not an integer,
        ``k`` larger than the discretisation's ``n (N + 1)`` eigenvalues,
        unknown or non-finite parameters (see :meth:`DDEModel.resolve`), no
        equilibrium, non-autonomous models.

    Notes
    -----
    The discretised spectrum approximates the characteristic roots of modulus
    up to about ``N / tau_max``, with an error decaying faster than any power
    of ``1/N``.  The eigenvalue of a fast component (the LuGre bristle mode
    near ``-sigma0 v_b / g(v_b)``) is far left and does not disturb the
    rightmost roots; with delayed feedback it is not a characteristic root
    (``det Delta`` is dominated by ``exp(-lam tau)`` there) and polishing
    discards it.  Roots with ``Re(lam) tau_max << -1`` are ill-conditioned
    in the discretisation (the eigenfunction ``exp(lam theta)`` spans many
    orders of magnitude), so asking for many roots of a weakly delayed
    system (say ``Kc = 1e-9``, whose third root has ``Re ~ -29``) may not
    settle before ``N_MAX``.
    The state space is first balanced by a diagonal similarity (powers of 2)
    of ``|A_0| + sum |A_k|``, which leaves the roots unchanged and keeps the
    discretisation accurate for stiff models (``sigma0 = 1e5`` gives
    ``|A_0| ~ 5e6``).  Only delays with a nonzero ``A_k`` enter (they set
    ``tau_max``).  A delay much smaller than ``tau_max`` needs a larger ``N``
    to resolve ``phi(-tau_k)``.

    References
    ----------
    D. Breda, S. Maset, R. Vermiglio, SIAM J. Sci. Comput. 27 (2005) 482-495.
    """
    k = check_int(k, "k", 1)
    if N is not None:
        N = check_int(N, "N", N_MIN, 1000, "a dense eigenproblem of size n (N + 1)")
    if not isinstance(polish, bool):
        raise ValueError(f"polish must be a bool, got {polish!r}")
    m = as_model(model)
    u, A0, A, taus = linearization(m, params)
    n = m.n
    check_memory(64.0 * (n * ((N or N_MAX) + 1)) ** 2, "N", "the discretised spectrum")
    # only delays with a nonzero Jacobian enter the linearisation (and set the interval)
    live = [i for i in range(len(taus)) if np.any(A[i] != 0.0)]
    Ad, td = A[live], taus[live]
    B0, Bd = balance(A0, Ad)
    scale = 1.0 / float(np.max(td)) if len(td) else (1.0 / float(np.max(taus)) if len(taus) else 1.0)
    notes: list[str] = []
    tried: list[int] = []
    converged = True

    if not len(td):
        ev = np.linalg.eigvals(B0)
        ev = ev[_order(ev)]
        roots, flags = ev, np.zeros(len(ev), dtype=bool)
        if polish:
            pol = _polish_candidates(ev, n, B0, Bd, td, scale)
            if len(pol) == len(ev):
                roots, flags = pol, np.ones(len(ev), dtype=bool)
            else:
                notes.append("a multiple eigenvalue of A0 or a failed Newton: eigenvalues unpolished")
        used = 0
    else:
        if N is not None:
            if k > n * (N + 1):
                raise ValueError(f"N={N} gives only {n * (N + 1)} eigenvalues, fewer than k={k}")
            seq = [N]
        else:
            seq = [s for s in _n_sequence(N_START) if n * (s + 1) >= k]
            if not seq:
                raise ValueError(f"k={k} exceeds the {n * (N_MAX + 1)} eigenvalues of the largest "
                                 f"discretisation (N_MAX={N_MAX})")
            converged = False
        prev: np.ndarray | None = None
        for Ni in seq:
            ev = np.linalg.eigvals(generator_matrix(B0, Bd, td, Ni))
            ev = ev[_order(ev)]
            tried.append(Ni)
            if N is not None:
                roots = _polish_candidates(ev, k, B0, Bd, td, scale) if polish else ev
                break
            if polish:
                roots = _polish_candidates(ev, k, B0, Bd, td, scale)
                cur = roots[:_take(roots, k)]
                if prev is not None and len(cur) >= k and _agree(cur, prev, _AGREE_POLISHED, scale):
                    converged = True
                    break
                prev = cur
            else:
                # raw eigenvalues: trust those reproduced by the previous N
                roots = _matched(ev, prev, _AGREE_RAW, scale) if prev is not None else ev[:0]
                if len(roots) >= k:
                    converged = True
                    break
                prev = ev
        used = tried[-1]
        flags = np.full(len(roots), polish, dtype=bool)
        if not converged:
            warnings.warn(f"rightmost_roots: the {k} rightmost roots of {m.name} did not settle up to "
                          f"N={used}; returning the {min(k, len(roots))} found at N={used}",
                          RuntimeWarning, stacklevel=2)
    mm = _take(roots, k)
    roots, flags = roots[:mm], flags[:mm]
    if not return_info:
        return roots
    res = np.array([_residual(r, B0, Bd, td) for r in roots])
    info = SpectrumInfo(N=used, tried=tried, converged=converged, polished=flags, residual=res,
                        equilibrium=u, A0=A0, A=A, taus=taus, notes=notes)
    return roots, info


def count_unstable(model: str | DDEModel, params: Mapping[str, float] | None = None, *,
                   tol: float = 1e-10, **kw) -> int:
    """Number of characteristic roots with positive real part.

    Parameters
    ----------
    model : str or DDEModel
    params : mapping, optional
        Overrides of the default parameters, by name.
    tol : float
        A root counts as unstable when ``Re lam > tol * max(|lam|, 1/tau_max)``.
        Roots on the imaginary axis to within this tolerance (exactly at a
        Hopf or fold point the polished root has ``|Re| ~ 1e-16 |lam|``) are
        **not** counted: the count is that of the open right half-plane, and
        jumps only once the parameter is past the critical value.
    **kw
        Passed to :func:`rightmost_roots` (``N``, ``polish``); ``k`` defaults
        to 6 and is doubled until the rightmost root not counted has
        ``Re <= 0`` (so every unstable root is counted).  Without ``N`` (and
        ``tol <= 1e-7``) the count is first tried by the argument principle
        on the imaginary axis (:mod:`codegen.analysis.count_arg`: certified
        or refused, then this method decides; ``method="pseudospectral"``
        skips it); ``info={}`` is filled with how (``method``, ``reason``,
        ``samples``).

    Returns
    -------
    int
        Unstable roots, each conjugate member counted (a pair counts 2); a
        multiple root counts once (see :func:`rightmost_roots`).

    Raises
    ------
    ValueError
        As :func:`rightmost_roots`, and for ``tol`` not finite or negative;
        for delays so long that ``tau_max Omega eps > 1/4`` (``Omega`` bounds
        the unstable roots' modulus: ``exp(-lam tau)`` is not resolved in
        double precision; e.g. ``T = 1e308``), naming the delays.
    CountNotCertified
        (a ``RuntimeError``) when the count is not certified: the argument principle refused (or
        was not tried) and the rightmost roots did not settle up to ``N_MAX``
        or outnumber the largest discretisation (e.g. ``T = 1e30`` for
        ``y' = -y(t - T)``, about ``T / pi`` unstable roots).  The message
        names the delays; no number is returned as if it were the count.
    """
    try:
        tol = float(tol)
    except (TypeError, ValueError):
        raise ValueError(f"tol must be a number, got {tol!r}") from None
    if not math.isfinite(tol) or tol < 0:
        raise ValueError(f"tol must be finite and >= 0, got {tol!r}")
    if "return_info" in kw:
        raise ValueError("return_info is not an argument of count_unstable")
    check_options(kw, ("k", "N", "polish", "info", "method"), "count_unstable")
    k = check_int(kw.pop("k", 6), "k", 1)
    m = as_model(model)
    debug, method = kw.pop("info", None), kw.pop("method", "auto")
    if debug is not None and not isinstance(debug, dict):
        raise ValueError(f"info must be a dict to fill, got {type(debug).__name__}")
    if method not in ("auto", "pseudospectral"):
        raise ValueError(f"method must be 'auto' or 'pseudospectral', got {method!r}")
    if debug is not None:
        debug.update(method="pseudospectral", reason="not tried (method, N or tol, or no delayed term)")
    refused = ""
    if method == "auto" and "N" not in kw and tol <= ARG_MARGIN:   # argument principle first, certified
        _, A0, A, taus = linearization(m, params)
        if np.any(A != 0.0):
            cnt, why = count_by_argument(A0, A, taus)
            if debug is not None:
                debug.update(why, method="argument" if cnt is not None else "pseudospectral")
            if cnt is not None:
                return cnt
            if why.get("unresolvable"):     # and the discretisation cannot resolve it either
                vals = m.resolve(params, scope="equilibrium")
                delays = ", ".join(f"{d}={vals[d]:.6g}" for d in m.delays)
                raise ValueError(f"count_unstable: {delays} out of range for a count of {m.name}: "
                                 f"{why['reason']} (the count is not certified)")
            refused = f"the argument principle refused ({why['reason']}) and "
    while True:
        try:
            with warnings.catch_warnings(), np.errstate(over="ignore", invalid="ignore"):
                warnings.simplefilter("ignore", RuntimeWarning)   # not settled: refused below
                roots, info = rightmost_roots(m, params, k, return_info=True, **kw)
        except ValueError as e:
            if not str(e).startswith(f"k={k} exceeds"):
                raise
            _not_certified(m, params, refused + f"more than {k // 2} roots are unstable ({e})")
        if not info.converged:
            _not_certified(m, params, refused + f"the {k} rightmost roots did not settle up to N={info.N}")
        live = [t for Ak, t in zip(info.A, info.taus) if np.any(Ak != 0.0)]
        scale = 1.0 / max(live) if live else 1.0
        unstable = roots.real > tol * np.maximum(np.abs(roots), scale)
        cnt = int(np.count_nonzero(unstable))
        if cnt < len(roots) or len(roots) < k or k >= 4096:
            return cnt
        k *= 2


class CountNotCertified(RuntimeError):
    """A count of unstable roots that could not be certified (:func:`count_unstable` refuses it).

    Raised for valid input where neither the argument principle nor the
    pseudospectral discretisation gives a count that checks itself; the
    message names the delays and why.  Callers that label regions or points
    turn it into "unresolved" / "not computable", never into a number.
    """


def _not_certified(m: DDEModel, params: Mapping[str, float] | None, why: str) -> None:
    """Raise the refusal of a count, naming the delays (their size sets what can be resolved)."""
    vals = m.resolve(params, scope="equilibrium")
    delays = ", ".join(f"{d}={vals[d]:.6g}" for d in m.delays)
    raise CountNotCertified(f"count_unstable: the count of unstable roots of {m.name} at {delays} is not "
                       f"certified: {why}")


def _root_near(m: DDEModel, params: Mapping[str, float], lam0: complex) -> complex:
    """The characteristic root Newton finds from ``lam0`` (within ``_NEAR`` of it)."""
    _, A0, A, taus = linearization(m, params)
    live = [i for i in range(len(taus)) if np.any(A[i] != 0.0)]
    B0, Bd = balance(A0, A[live])
    td = taus[live]
    scale = 1.0 / float(np.max(td)) if len(td) else 1.0
    rad = _NEAR * max(abs(lam0), scale)
    r, ok = _newton(lam0, B0, Bd, td, scale, radius=2.0 * rad)
    if not ok or abs(r - lam0) > rad:
        raise ValueError(f"no characteristic root of {m.name} found near {lam0:.6g}")
    return r


def crossing_direction(model: str | DDEModel, params: Mapping[str, float] | None, vary: str,
                       omega: float, *, rel_step: float = 1e-6) -> float:
    """Speed ``d Re(lam) / d p`` of the root near ``i omega`` as parameter ``vary`` increases.

    At a Hopf point (``lam = i omega``, ``omega > 0``) or a fold (``omega = 0``)
    the sign is the crossing direction: positive when the root moves into the
    right half-plane as ``vary`` increases (the transversality condition holds
    when it is nonzero).

    Parameters
    ----------
    model : str or DDEModel
    params : mapping or None
        Parameter values at (or near) the crossing, by name.
    vary : str
        The parameter varied (a delay is allowed).
    omega : float
        ``Im`` of the crossing root, ``>= 0``; Newton starts from ``i omega`` and
        must converge within ``1e-2 max(omega, 1/tau_max)`` of it.
    rel_step : float
        Central difference step ``h = rel_step max(1, |p|)``: the root is
        continued by Newton to ``p +- h`` (truncation ``O(h^2)``, rounding
        ``O(eps / h)``, so ~1e-10 absolute with the default).

    Returns
    -------
    float
        ``d Re(lam) / d vary``.

    Raises
    ------
    ValueError
        Naming the argument: ``vary`` not a parameter, ``omega`` negative or
        not finite, ``rel_step`` not in ``(0, 0.1]``, invalid parameters (also
        at ``p +- h``), or no root near ``i omega``.
    """
    m = as_model(model)
    vals = m.resolve(params, scope="equilibrium")
    if not isinstance(vary, str) or vary not in m.param_names:
        raise ValueError(f"vary must be a parameter of {m.name} ({', '.join(m.param_names)}), "
                         f"got {vary!r}")
    try:
        omega = float(omega)
        rel_step = float(rel_step)
    except (TypeError, ValueError):
        raise ValueError("omega and rel_step must be numbers") from None
    if not math.isfinite(omega) or omega < 0:
        raise ValueError(f"omega must be finite and >= 0, got {omega!r}")
    if not (0 < rel_step <= 0.1):
        raise ValueError(f"rel_step must be in (0, 0.1], got {rel_step!r}")
    lam0 = _root_near(m, vals, complex(0.0, omega))
    p0 = vals[vary]
    h = rel_step * max(1.0, abs(p0))
    lp = _root_near(m, {**vals, vary: p0 + h}, lam0)
    lm = _root_near(m, {**vals, vary: p0 - h}, lam0)
    return float((lp.real - lm.real) / (2.0 * h))
