"""Periodic orbits by collocation: the profile, the C assembly, Newton, mesh adaptation.

The residual and its exact Jacobian come from ``csrc/dde_orbit.c`` (see its
header for the discretisation).  This module adds the integral phase
condition, builds the sparse system and solves it with SuperLU
(``scipy.sparse.linalg.splu``; ordering and chord steps in :mod:`.linsolve`).

Why sparse LU: the collocation equations of one mesh interval couple its own
``(d + 1) n`` unknowns and, through each delay, the ``(d + 1) n`` unknowns of
the interval that holds ``s - tau/P`` -- a distant block that moves with the
period, so the matrix is neither banded nor almost block diagonal and per
interval condensation does not decouple.  A sparse LU with fill-reducing
ordering keeps the cost close to linear in the number of intervals for the
meshes used here (a few hundred to a few thousand unknowns) and pivots
for stability; a dense solve would cost ``(L d n)^3``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
import scipy.sparse as sps

from .linsolve import chord_next, coo_to_csc, factorize, finite, settings

__all__ = ["Orbit", "OrbitSolveError", "adapt_mesh", "assemble", "correct", "eval_profile", "gauss",
           "interpolate_orbit", "phase_row", "uniform_mesh", "MIN_INTERVALS", "MAX_INTERVALS"]

MIN_INTERVALS = 4
MAX_INTERVALS = 2000
MAX_DEGREE = 12


class OrbitSolveError(RuntimeError):
    """Newton did not converge (the reason is the message)."""


@dataclass
class Orbit:
    """A periodic orbit on a collocation mesh.

    Attributes
    ----------
    params : dict
        All parameter values (the varied one included).
    mesh : ndarray, shape (L + 1,)
        Mesh on the rescaled time ``s = t / period`` in ``[0, 1]``.
    degree : int
        Polynomial degree per interval.
    profile : ndarray, shape (L * degree, n)
        Values at the representation points ``t_i + k h_i / degree``.
    period : float
    """

    params: dict
    mesh: np.ndarray
    degree: int
    profile: np.ndarray
    period: float
    info: dict = field(default_factory=dict)

    @property
    def intervals(self) -> int:
        return len(self.mesh) - 1

    def __call__(self, s) -> np.ndarray:
        """The orbit at rescaled times ``s`` (wrapped modulo one period): shape ``(len(s), n)``."""
        return eval_profile(self.mesh, self.degree, self.profile, np.atleast_1d(np.asarray(s, float)))

    def samples(self, per_interval: int = 8) -> tuple[np.ndarray, np.ndarray]:
        """``(s, u)`` on a fine grid of ``per_interval`` points per mesh interval."""
        th = np.arange(per_interval) / per_interval
        h = np.diff(self.mesh)
        s = (self.mesh[:-1, None] + th[None, :] * h[:, None]).ravel()
        return s, self(s)


def uniform_mesh(intervals: int) -> np.ndarray:
    """``intervals + 1`` equidistant points on ``[0, 1]``."""
    return np.linspace(0.0, 1.0, int(intervals) + 1)


def check_mesh_size(intervals, degree) -> tuple[int, int]:
    """Validate the discretisation size; ValueError names the argument."""
    if isinstance(intervals, bool) or not isinstance(intervals, (int, np.integer)):
        raise ValueError(f"intervals must be an integer, got {intervals!r}")
    if isinstance(degree, bool) or not isinstance(degree, (int, np.integer)):
        raise ValueError(f"degree must be an integer, got {degree!r}")
    if not MIN_INTERVALS <= intervals <= MAX_INTERVALS:
        raise ValueError(f"intervals must be in {MIN_INTERVALS}..{MAX_INTERVALS} (a mesh too coarse "
                         f"cannot resolve an orbit, one too fine only costs), got {intervals}")
    if not 2 <= degree <= MAX_DEGREE:
        raise ValueError(f"degree must be in 2..{MAX_DEGREE}, got {degree}")
    return int(intervals), int(degree)


@lru_cache(maxsize=None)
def gauss(d: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on ``[0, 1]``."""
    x, w = np.polynomial.legendre.leggauss(d)
    return (1 - x[::-1]) / 2, w[::-1] / 2


@lru_cache(maxsize=None)
def _lagrange_coef(d: int, deriv: int) -> np.ndarray:
    # (d+1, d+1): column k holds the monomial coefficients (ascending) of basis function k's derivative
    nodes = np.arange(d + 1) / d
    C = np.zeros((d + 1, d + 1))
    for k in range(d + 1):
        others = np.delete(nodes, k)
        c = np.poly(others) / np.prod(nodes[k] - others)      # highest first
        for _ in range(deriv):
            c = np.polyder(c)
        C[:len(c), k] = c[::-1]
    return C


def lagrange(d: int, theta: np.ndarray, deriv: int = 0) -> np.ndarray:
    """Lagrange basis on the nodes ``k/d`` (or its ``deriv``-th derivative) at ``theta``: ``(M, d+1)``."""
    V = np.vander(np.asarray(theta, float), d + 1, increasing=True)
    return V @ _lagrange_coef(d, deriv)


def _locate(mesh: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    r = s - np.floor(s)
    r[r >= 1.0] = 0.0
    L = len(mesh) - 1
    i = np.clip(np.searchsorted(mesh, r, side="right") - 1, 0, L - 1)
    return i, (r - mesh[i]) / (mesh[i + 1] - mesh[i])


def eval_profile(mesh: np.ndarray, d: int, y: np.ndarray, s: np.ndarray, deriv: int = 0) -> np.ndarray:
    """Piecewise polynomial (or its ``deriv``-th derivative in ``s``) at ``s`` wrapped modulo 1."""
    # inlined _locate / lagrange: called for one or two points at a time by the root finders
    L = len(mesh) - 1
    Ld = L * d
    s = np.asarray(s, float)
    r = s - np.floor(s)
    r[r >= 1.0] = 0.0
    i = np.searchsorted(mesh, r, side="right") - 1
    np.minimum(np.maximum(i, 0, out=i), L - 1, out=i)
    lo, hi = mesh[i], mesh[i + 1]
    B = (((r - lo) / (hi - lo))[:, None] ** np.arange(d + 1)) @ _lagrange_coef(d, deriv)
    idx = i[:, None] * d + np.arange(d + 1)
    idx[:, -1] %= Ld
    out = np.einsum("mk,mkc->mc", B, y[idx])
    if deriv:
        out /= (hi - lo)[:, None] ** deriv
    return out


def interpolate_orbit(orb: Orbit, mesh: np.ndarray) -> np.ndarray:
    """The profile of ``orb`` at the representation points of another ``mesh``."""
    d = orb.degree
    h = np.diff(mesh)
    s = (mesh[:-1, None] + (np.arange(d) / d)[None, :] * h[:, None]).ravel()
    return orb(s)


def phase_row(mesh: np.ndarray, d: int, y_ref: np.ndarray) -> np.ndarray:
    """Coefficients ``c`` of the integral phase condition ``int_0^1 <u, u_ref'> ds = c . y``.

    Gauss quadrature with ``d`` nodes per interval is exact for the integrand
    (degree ``2d - 1``).
    """
    L = len(mesh) - 1
    n = y_ref.shape[1]
    x, w = gauss(d)
    h = np.diff(mesh)
    s = (mesh[:-1, None] + x[None, :] * h[:, None]).ravel()
    du = eval_profile(mesh, d, y_ref, s, deriv=1).reshape(L, d, n)
    B = lagrange(d, x)                                      # (d, d+1)
    coef = np.einsum("i,g,gk,igc->ikc", h, w, B, du)       # (L, d+1, n)
    out = np.zeros((L * d + 1, n))
    idx = (np.arange(L)[:, None] * d + np.arange(d + 1)[None, :]).ravel()
    np.add.at(out, idx, coef.reshape(L * (d + 1), n))
    out[0] += out[L * d]
    return out[:L * d].ravel()


@dataclass
class Assembly:
    """Residual and derivatives of the collocation equations at one orbit."""

    res: np.ndarray
    dP: np.ndarray
    dpar: np.ndarray | None
    rows: np.ndarray
    pos: np.ndarray       # unwrapped positions
    comp: np.ndarray
    vals: np.ndarray

    def periodic_matrix(self, Ld: int, n: int) -> sps.csc_matrix:
        cols = (self.pos % Ld) * n + self.comp
        return coo_to_csc(self.rows, cols, self.vals, (Ld * n, Ld * n))


def assemble(ext, model, p: np.ndarray, mesh: np.ndarray, d: int, y: np.ndarray, P: float,
             ivary: int = -1, jacobian: bool = True) -> Assembly:
    """Call the C assembly; raise :class:`OrbitSolveError` when a kernel fails."""
    n = model.n
    st, res, dP, dpar, rows, cols, vals = ext.orbit_assemble(
        model.name, np.ascontiguousarray(p, float), np.ascontiguousarray(mesh, float), int(d),
        np.ascontiguousarray(y, float).ravel(), float(P), int(ivary), bool(jacobian))
    if st != 0:
        raise OrbitSolveError(f"the model kernels failed on this orbit (status {st})")
    cols = np.frombuffer(cols, dtype=np.int64)
    return Assembly(np.frombuffer(res, float), np.frombuffer(dP, float),
                    None if dpar is None else np.frombuffer(dpar, float),
                    np.frombuffer(rows, dtype=np.int32), cols // n, cols % n, np.frombuffer(vals, float))


def sparse_newton_step(A, rhs: np.ndarray, system: str, step: str) -> np.ndarray:
    """``A^-1 rhs`` by SuperLU; OrbitSolveError naming ``system`` (singular) or ``step`` (not finite)."""
    return finite(factorize(A, system).solve(rhs), step)


def bordered(a: Assembly, Ld: int, n: int, cols: list[np.ndarray], rows: list[np.ndarray]) -> sps.csc_matrix:
    """``[[J, cols], [rows]]`` in one CSC build (``J`` periodic; ``cols`` of length ``Ld n``, ``rows``
    of length ``Ld n + len(cols)``, dense): no ``hstack``/``vstack`` of sparse blocks."""
    N = Ld * n
    k = len(cols)
    r = [a.rows.astype(np.int64)] + [np.arange(N)] * k
    c = [(a.pos % Ld) * n + a.comp] + [np.full(N, N + j) for j in range(k)]
    v = [a.vals] + list(cols)
    for i, row in enumerate(rows):
        nz = np.flatnonzero(row)
        r.append(np.full(len(nz), N + i))
        c.append(nz)
        v.append(row[nz])
    M = N + len(rows)
    return coo_to_csc(np.concatenate(r), np.concatenate(c), np.concatenate(v), (M, N + k))


def unit_tangent(A, w: np.ndarray, prev: np.ndarray, system: str, solve=None) -> np.ndarray:
    """The tangent of a continuation: ``A t = e_last`` (the last row of ``A`` is ``(w * prev)^T``),
    scaled to unit weighted norm ``sum(w t^2) = 1`` and oriented along ``prev``.

    ``solve``: ``b -> A^-1 b`` when an LU is at hand (e.g. :func:`.linsolve.refined_solve`), else a
    new factorisation.  OrbitSolveError naming ``system`` when ``A`` is singular or ``t`` not finite
    or zero."""
    rhs = np.zeros(A.shape[0])
    rhs[-1] = 1.0
    t = sparse_newton_step(A, rhs, f"{system} system", system) if solve is None else \
        finite(solve(rhs), system)
    nrm = math.sqrt(float(np.sum(w * t * t)))
    if not nrm > 0:
        raise OrbitSolveError(f"{system} is zero")
    t /= nrm
    return -t if float(np.sum(w * t * prev)) < 0 else t


def profile_weights(mesh: np.ndarray, d: int, n: int) -> np.ndarray:
    """Quadrature-like weights of the profile unknowns (sum 1 per component): the norm of a branch."""
    h = np.diff(mesh)
    w = np.repeat(h / d, d)
    return np.repeat(w, n)


def correct(ext, model, orb: Orbit, *, ref: Orbit | None = None, ivary: int = -1,
            plane: tuple[np.ndarray, np.ndarray] | None = None, tol: float = 1e-10,
            maxiter: int = 12, eager_chord: bool = False, out: dict | None = None) -> tuple[Orbit, int]:
    """Newton on collocation + phase (+ a pseudo-arclength plane when ``plane`` is given).

    Without ``plane`` the parameters are fixed (unknowns: profile and
    period).  With ``plane = (z_pred, tangent)`` the parameter ``ivary`` is
    free and ``<W (z - z_pred), tangent> = 0`` closes the system, ``z = (y,
    P, p[ivary])`` with the weights of :func:`profile_weights`.

    Returns the converged orbit and the number of iterations.

    ``eager_chord``: keep an LU as soon as a Newton step is below
    ``chord_start`` (a correction whose iteration count nobody reads, e.g. on
    a new mesh at the same parameter: from an interpolated guess the second
    step is then a chord step and the solve costs one factorisation).
    ``out``: a dict that receives the last LU (``"lu"``, of the matrix at the
    last or, after chord steps, an earlier iterate) and its phase row
    (``"prow"``), for solves with the Jacobian at the solution
    (:func:`.linsolve.refined_solve`).

    Raises
    ------
    OrbitSolveError
        When Newton does not converge in ``maxiter`` iterations or diverges.
    """
    m = model
    n, d, mesh = m.n, orb.degree, orb.mesh
    L = len(mesh) - 1
    Ld = L * d
    N = Ld * n
    names = m.param_names
    p = np.array([orb.params[k] for k in names], float)
    y = orb.profile.ravel().copy()
    P = float(orb.period)
    prow = phase_row(mesh, d, (ref or orb).profile)
    yref = (ref or orb).profile.ravel()
    free = plane is not None
    if free and ivary < 0:
        raise ValueError("ivary is needed for a continuation step")
    W = profile_weights(mesh, d, n)
    scale = max(1.0, float(np.sqrt(np.sum(W * y * y) / n)))
    yc = orb.profile - np.sum(W.reshape(Ld, n) * orb.profile, axis=0)     # minus the mean
    amp = float(np.sqrt(np.sum(W * yc.ravel() ** 2) / n))
    last = math.inf
    opt = settings()
    lu, reuse = None, False
    for it in range(1, maxiter + 1):
        a = assemble(ext, m, p, mesh, d, y.reshape(Ld, n), P, ivary if free else -1, jacobian=not reuse)
        ph = float(prow @ (y - yref))
        if free:
            zp, tv = plane
            z = np.concatenate([y, [P, p[ivary]]])
            wt = np.concatenate([W, [1.0, 1.0]]) * tv
            arc = float(wt @ (z - zp))
            rhs = -np.concatenate([a.res, [ph, arc]])
            if not reuse:
                lu = factorize(bordered(a, Ld, n, [a.dP, a.dpar], [np.concatenate([prow, [0.0, 0.0]]), wt]),
                               "collocation system")
        else:
            rhs = -np.concatenate([a.res, [ph]])
            if not reuse:
                lu = factorize(bordered(a, Ld, n, [a.dP], [np.concatenate([prow, [0.0]])]),
                               "collocation system")
        dz = finite(lu.solve(rhs), "Newton step")
        dy = math.sqrt(float(np.sum(W * dz[:N] ** 2)) / n)
        step = dy / scale + abs(dz[N]) / max(P + dz[N], 1.0)
        if free:
            step += abs(dz[N + 1]) / max(1.0, abs(p[ivary] + dz[N + 1]))
        if reuse and not step < opt.chord_rate * last:
            reuse = False                           # a chord step that does not contract: refactor here
            continue
        y += dz[:N]
        P += dz[N]
        if free:
            p[ivary] += dz[N + 1]
        if not (P > 0 and math.isfinite(P)):
            raise OrbitSolveError(f"the period left the positive numbers (P = {P:g})")
        if step < tol:
            if out is not None:
                out.update(lu=lu, prow=prow, plane=free, last_row=wt if free else None)
            vals = dict(orb.params)
            vals.update({k: float(v) for k, v in zip(names, p)})
            return Orbit(vals, mesh, d, y.reshape(Ld, n), P), it
        if it > 3 and step > 2 * last:
            raise OrbitSolveError(f"Newton diverges (step {step:.3g} after {it} iterations)")
        # chord: keep this LU when the next step is predicted to be the last (linsolve.chord_next), and
        # the step is small against the orbit's amplitude (near a Hopf point the Jacobian changes on it)
        was = reuse
        if eager_chord and opt.chord:
            reuse = step < opt.chord_start and dy < opt.chord_start * amp
        else:
            reuse = chord_next(step, last, was, tol) and dy < opt.chord_start * amp
        if not was or eager_chord:                  # eager: each chord step must contract on the last
            last = step                             # the rate is that of the Newton steps
    raise OrbitSolveError(f"Newton did not converge in {maxiter} iterations (last step {last:.3g})")


def derivative_jumps(orb: Orbit) -> np.ndarray:
    """Per-interval estimate of ``|u^(d+1)|`` (shape (L, n)) from jumps of the d-th derivative."""
    d, mesh = orb.degree, orb.mesh
    L = len(mesh) - 1
    h = np.diff(mesh)
    Dd = lagrange(d, np.zeros(1), deriv=d)[0]              # constant d-th derivative of each basis fn
    idx = (np.arange(L)[:, None] * d + np.arange(d + 1)[None, :]) % (L * d)
    ud = np.einsum("k,ikc->ic", Dd, orb.profile[idx]) / h[:, None] ** d    # (L, n)
    # jump across mesh point i+1 (between intervals i and i+1), periodic
    jump = np.abs(np.roll(ud, -1, axis=0) - ud) / ((h + np.roll(h, -1)) / 2)[:, None]
    return 0.5 * (jump + np.roll(jump, 1, axis=0))


def snap_mesh(mesh: np.ndarray, times) -> np.ndarray:
    """Move the nearest interior mesh point onto each time (a kink of the right-hand side).

    A polynomial piece that spans a kink (``|v_r|`` at a stick-slip transition)
    loses the order of the collocation; with a mesh point on it each piece is
    smooth.  A move that would bring a point within a fifth of an interval of
    its neighbours is skipped.
    """
    new = np.array(mesh, float)
    L = len(new) - 1
    for t in np.sort(np.asarray(times, float)):
        j = int(np.argmin(np.abs(new - t)))
        if not 0 < j < L:
            continue
        lo, hi = new[j - 1], new[j + 1]
        gap = 0.2 * min(new[j] - lo, hi - new[j])
        if lo + gap < t < hi - gap:
            new[j] = t
    return new


def adapt_mesh(orb: Orbit, intervals: int | None = None, floor: float = 0.02,
               snap=()) -> np.ndarray:
    """A new mesh equidistributing ``h |u^(d+1)|^(1/(d+1))`` (states scaled by their ranges).

    ``floor`` (a fraction of the mean monitor) keeps smooth stretches from
    being starved of intervals.  The same idea as AUTO's and DDE-BIFTOOL's
    ``psol`` mesh adaptation.  ``snap``: times that get a mesh point each,
    e.g. the switching times of the orbit (kinks of the right-hand side):
    the arcs between them get intervals in proportion to their share of the
    monitor (at least one each) and are equidistributed separately, so two
    kinks closer than an interval (a short stick phase just after grazing)
    are both mesh points.
    """
    d, mesh = orb.degree, orb.mesh
    L = intervals or (len(mesh) - 1)
    rng = np.ptp(orb.profile, axis=0)
    rng = np.where(rng > 1e-12 * max(1.0, rng.max()), rng, max(1.0, rng.max()))
    est = derivative_jumps(orb) / rng[None, :]
    mon = np.linalg.norm(est, axis=1) ** (1.0 / (d + 1))
    mon = mon + floor * max(float(np.mean(mon)), 1e-300)
    h = np.diff(mesh)
    cum = np.concatenate([[0.0], np.cumsum(mon * h)])
    br = np.unique(np.concatenate([[0.0], np.asarray(snap, float) % 1.0, [1.0]]))
    br = br[np.concatenate([[True], np.diff(br) > 1e-12])]
    br[-1] = 1.0
    if len(br) - 1 > L // 2:
        br = np.array([0.0, 1.0])                  # more kinks than the mesh can hold: plain equidistribution
    cb = np.interp(br, mesh, cum)
    share = np.diff(cb) / cb[-1]
    k = len(share)
    n = np.maximum(1, np.floor(share * L).astype(int))
    while n.sum() < L:
        n[int(np.argmax(share * L - n))] += 1
    while n.sum() > L:
        n[int(np.argmax(np.where(n > 1, n - share * L, -np.inf)))] -= 1
    parts = [np.interp(np.linspace(cb[j], cb[j + 1], n[j] + 1)[:-1], cum, mesh) for j in range(k)]
    new = np.concatenate(parts + [[1.0]])
    new[0] = 0.0
    for j in range(1, k):                          # exactly on the kinks
        new[int(n[:j].sum())] = br[j]
    if np.any(np.diff(new) <= 1e-14):
        new = mesh.copy() if L == len(mesh) - 1 else uniform_mesh(L)
        return snap_mesh(new, snap) if len(snap) else new
    return new


def error_estimate(orb: Orbit) -> float:
    """Estimated max error of the profile relative to each state's range: ``max h^(d+1)|u^(d+1)|``."""
    d = orb.degree
    h = np.diff(orb.mesh)
    rng = np.ptp(orb.profile, axis=0)
    rng = np.where(rng > 0, rng, 1.0)
    est = derivative_jumps(orb) / rng[None, :]
    return float(np.max(h[:, None] ** (d + 1) * est) / math.factorial(d + 1))
