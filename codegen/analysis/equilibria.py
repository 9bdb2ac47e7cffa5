"""Branches of equilibria in one parameter, their folds, and naming the equilibrium analysed.

A model may have several equilibria at one parameter value (``x = a tanh(x) + b``
with ``a > 1``).  The characteristic-function and MMS kernels of a model without a
closed-form equilibrium linearise at the ``u*`` that Newton on the compiled
right-hand side reaches from a start held in the extension (the model's
``equilibrium_guess``, else zeros); :func:`equilibrium_near` sets that start for a
block of analyses (Hopf points, curves, charts, MMS, orbits: all of them then use
the equilibrium reached from it, and so do :func:`codegen.equilibrium` and the
spectrum).  A model with a closed-form equilibrium always uses the closed form.

:func:`equilibrium_branch` follows ``F(u, q) = f(u, u, ..., u; p(q)) = 0`` by
pseudo-arclength continuation (Keller's method: Euler predictor along the unit
tangent of ``[J, F_q]``, Newton corrector on ``F = 0`` and the arclength
condition), so it turns around folds where the equilibria are born and die in
pairs; a fold is where the ``q``-component of the tangent changes sign and is
located by Brent's method on it along the branch.

References
----------
H. B. Keller, "Numerical solution of bifurcation and nonlinear eigenvalue
problems", in Applications of Bifurcation Theory, Academic Press 1977;
Y. A. Kuznetsov, Elements of Applied Bifurcation Theory, 3rd ed., Springer 2004,
Sec. 10.2 (continuation of equilibria, fold detection by the tangent).
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from ..build.extension import extension_for_model
from ..model import DDEModel
from ..models import as_model
from .charfun import check_name, check_range

__all__ = ["EquilibriumBranch", "EquilibriumFold", "equilibrium_branch", "equilibrium_near"]


@contextmanager
def equilibrium_near(model: str | DDEModel, guess: Sequence[float]) -> Iterator[None]:
    """Analyse the equilibrium that Newton reaches from ``guess`` (shape (n,)) inside the block.

    Example: ``with equilibrium_near(m, [1.8]): codegen.hopf_points(m, ...)``.  The start
    is restored on leaving.  Without effect for models with a closed-form equilibrium.
    The start is held per model in the extension: blocks with different starts for
    one model must not run concurrently in threads.

    Raises
    ------
    ValueError
        When ``guess`` does not hold ``n`` finite numbers, or the extension predates
        settable starts.
    """
    m = as_model(model)
    try:
        g = np.ascontiguousarray(np.asarray(guess, dtype=float).reshape(-1))
    except (TypeError, ValueError):
        raise ValueError(f"guess must be {m.n} numbers, got {guess!r}") from None
    if g.shape != (m.n,) or not np.all(np.isfinite(g)):
        raise ValueError(f"guess must be {m.n} finite numbers (states {', '.join(m.states)}), got {guess!r}")
    ext = extension_for_model(m)
    if not hasattr(ext, "equilibrium_guess"):
        raise ValueError(f"the extension of {m.name} predates settable equilibrium starts; rebuild it")
    prev = ext.equilibrium_guess(m.name, g)
    try:
        yield
    finally:
        if prev is not None:
            ext.equilibrium_guess(m.name, np.frombuffer(prev, dtype=float).copy())


@dataclass
class EquilibriumFold:
    """A fold (saddle-node) of equilibria: two branches meet, ``det J = 0``.

    ``status`` is ``"located"`` when the tangent's parameter component is zero to
    ``1e-10`` there, else ``"bracketed"`` (``value`` is then the best estimate).
    ``bracket`` holds the parameter values of the two branch points on either side
    (the fold value, an extremum of the parameter along the branch, lies beyond
    both); ``smallest_singular_value`` that of ``J = A_0 + sum_k A_k`` at the fold.
    """

    value: float
    state: np.ndarray
    status: str
    bracket: tuple[float, float]
    smallest_singular_value: float


@dataclass
class EquilibriumBranch:
    """A branch of equilibria ``u*(q)``.

    Attributes
    ----------
    model, vary : str
    params : dict
        The other parameters.
    values : ndarray, shape (m,)
        The parameter along the branch (not monotone past a fold).
    states : ndarray, shape (m, n)
        ``u*`` at each point.
    folds : list of EquilibriumFold
    unstable : ndarray of int, shape (m,), optional
        With ``stability=True``: the number of characteristic roots with positive
        real part at each point (:func:`codegen.count_unstable` at that ``u*``).
    status : str
        ``"ok"`` (both ends reached a bound or the point limit) or ``"failed"`` (the
        corrector failed at the smallest step); ``reason`` says where.
    """

    model: str
    vary: str
    params: dict
    values: np.ndarray
    states: np.ndarray
    folds: list[EquilibriumFold] = field(default_factory=list)
    status: str = "ok"
    reason: str = ""
    unstable: np.ndarray | None = None

    def at(self, value: float) -> list[np.ndarray]:
        """Every equilibrium of the branch at ``value`` (linear interpolation between points)."""
        out = []
        q = self.values
        for k in range(len(q) - 1):
            if (q[k] - value) * (q[k + 1] - value) <= 0 and q[k] != q[k + 1]:
                s = (value - q[k]) / (q[k + 1] - q[k])
                out.append((1 - s) * self.states[k] + s * self.states[k + 1])
        return out


class _System:
    """``F(u, q)`` and its Jacobian ``[J, F_q]`` from the compiled kernels."""

    def __init__(self, m: DDEModel, ext, p0: np.ndarray, iv: int):
        self.m, self.ext, self.p0, self.iv = m, ext, p0, iv
        self.n, self.nd = m.n, len(m.delays)

    def _p(self, q: float) -> np.ndarray:
        p = self.p0.copy()
        p[self.iv] = q
        return p

    def F(self, u: np.ndarray, q: float) -> np.ndarray:
        ud = np.ascontiguousarray(np.tile(u, self.nd))
        return np.frombuffer(self.ext.kernel(self.m.name, "rhs", 0.0, np.ascontiguousarray(u), ud,
                                             self._p(q)), dtype=float).copy()

    def jac(self, u: np.ndarray, q: float) -> np.ndarray:
        n, nd = self.n, self.nd
        u = np.ascontiguousarray(u)
        ud = np.ascontiguousarray(np.tile(u, nd))
        p = self._p(q)
        J = np.frombuffer(self.ext.kernel(self.m.name, "jac_u", 0.0, u, ud, p),
                          dtype=float).reshape(n, n).copy()
        if nd:
            J += np.frombuffer(self.ext.kernel(self.m.name, "jac_ud", 0.0, u, ud, p),
                               dtype=float).reshape(nd, n, n).sum(axis=0)
        # F_q by a central difference: error O(h^2) ~ 1e-12 relative, below the corrector's needs
        h = 1e-6 * max(1.0, abs(q))
        Fq = (self.F(u, q + h) - self.F(u, q - h)) / (2 * h)
        return np.hstack([J, Fq[:, None]])


def _tangent(A: np.ndarray, prev: np.ndarray | None) -> np.ndarray:
    t = np.linalg.svd(A)[2][-1]
    if prev is not None and t @ prev < 0:
        t = -t
    return t


def _correct(sys: _System, zp: np.ndarray, t: np.ndarray, tol: float, maxit: int = 12) -> np.ndarray | None:
    """Newton on ``[F(z) = 0, t . (z - zp) = 0]`` from the predictor ``zp``."""
    z = zp.copy()
    n = sys.n
    for _ in range(maxit):
        F = sys.F(z[:n], z[n])
        if not np.all(np.isfinite(F)):
            return None
        A = np.vstack([sys.jac(z[:n], z[n]), t[None, :]])
        r = np.concatenate([F, [t @ (z - zp)]])
        try:
            dz = np.linalg.solve(A, -r)
        except np.linalg.LinAlgError:
            return None
        z = z + dz
        if not np.all(np.isfinite(z)):
            return None
        if np.max(np.abs(dz)) <= tol * max(1.0, np.max(np.abs(z))):
            return z
    return None


def equilibrium_branch(model: str | DDEModel, params: Mapping[str, float] | None = None,
                       vary: str | None = None, bounds: Sequence[float] | None = None, *,
                       guess: Sequence[float] | None = None, step: float = 0.02, max_step: float = 0.2,
                       max_points: int = 2000, tol: float = 1e-12,
                       stability: bool = False) -> EquilibriumBranch:
    """Continue the equilibrium through ``vary`` over ``bounds``, around its folds.

    Parameters
    ----------
    model : str or DDEModel
    params : mapping, optional
        The other parameters; ``params[vary]`` (if given, and inside ``bounds``) is where
        the branch starts, else at ``bounds[0]``.
    vary : str
        The parameter (required).
    bounds : (lo, hi)
        Required: the branch stops where it leaves ``[lo, hi]`` (end points are put
        on the bound).
    guess : sequence of float, optional
        Start of the first Newton solve (shape (n,)): names the branch when there are
        several; default the equilibrium :func:`codegen.equilibrium` finds.
    step, max_step : float
        First and largest arclength step (in ``(u, q)``); steps adapt to the corrector.
    max_points : int
        Points per direction.
    tol : float
        Newton tolerance (relative step).
    stability : bool
        Also count the unstable characteristic roots at every point (one spectrum
        per point; a failed count is -1).

    Returns
    -------
    EquilibriumBranch
        Points ordered along the branch, with its folds.  Never raises on a numerical
        failure: ``status="failed"`` with the points found.

    Raises
    ------
    ValueError
        For a missing or unknown ``vary``, bad ``bounds``, ``guess``, ``step`` or
        ``max_points``, or when no equilibrium is found at the start.
    """
    from ..simulate.equilibrium import equilibrium

    m = as_model(model)
    if vary is None:
        raise ValueError(f"vary is required: one of {', '.join(m.param_names)}")
    iv = check_name(m, vary, "vary")
    if bounds is None:
        raise ValueError("bounds (lo, hi) are required")
    try:
        lo, hi = bounds
    except (TypeError, ValueError):
        raise ValueError(f"bounds must be (lo, hi), got {bounds!r}") from None
    lo, hi = check_range(lo, hi, argname="bounds")
    for name, v in (("step", step), ("max_step", max_step), ("tol", tol)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
            raise ValueError(f"{name} must be a positive number, got {v!r}")
    if not isinstance(stability, bool):
        raise ValueError(f"stability must be True or False, got {stability!r}")
    if isinstance(max_points, bool) or not isinstance(max_points, (int, np.integer)) \
            or not 2 <= max_points <= 10**6:
        raise ValueError(f"max_points must be an integer in [2, 1e6], got {max_points!r}")
    vals = m.resolve(params, scope="always")
    q0 = float(vals[vary]) if params and vary in params and lo <= float(params[vary]) <= hi else lo
    vals = dict(vals, **{vary: q0})
    ext = extension_for_model(m)
    p0 = np.asarray(m.param_vector(vals), dtype=float)
    sys = _System(m, ext, p0, iv)
    if guess is not None:
        try:
            g = np.asarray(guess, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise ValueError(f"guess must be {m.n} finite numbers, got {guess!r}") from None
        if g.shape != (m.n,) or not np.all(np.isfinite(g)):
            raise ValueError(f"guess must be {m.n} finite numbers, got {guess!r}")
        u0 = equilibrium(m, vals, guess=g)
    else:
        u0 = equilibrium(m, vals)
    z0 = np.concatenate([u0, [q0]])
    t0 = _tangent(sys.jac(u0, q0), np.eye(m.n + 1)[-1])
    halves, folds, status, reason = [], [], "ok", ""
    for sign in (+1, -1):
        zs, ts, hs = [z0], [sign * t0], []
        h = float(step)
        while len(zs) < max_points:
            z, t = zs[-1], ts[-1]
            zn = _correct(sys, z + h * t, t, tol)
            if zn is None:
                h *= 0.5
                if h < 1e-8:
                    status, reason = "failed", f"corrector failed near {vary} = {z[-1]:.6g}"
                    break
                continue
            if not lo <= zn[-1] <= hi:
                # put the end on the bound: Newton on F = 0 at q = bound from the last point
                qb = hi if zn[-1] > hi else lo
                try:
                    ub = equilibrium(m, dict(vals, **{vary: qb}), guess=z[:-1] + (qb - z[-1]) / t[-1] * t[:-1]
                                     if abs(t[-1]) > 1e-12 else z[:-1])
                    zs.append(np.concatenate([ub, [qb]]))
                    ts.append(t)
                    hs.append(None)
                except ValueError:
                    pass
                break
            tn = _tangent(sys.jac(zn[:-1], zn[-1]), t)
            zs.append(zn)
            ts.append(tn)
            hs.append(h)
            h = min(1.5 * h, max_step)
        halves.append((zs, ts, hs))
        for k in range(len(hs)):
            if hs[k] is not None and ts[k][-1] * ts[k + 1][-1] < 0:
                folds.append(_locate_fold(sys, zs[k], ts[k], hs[k], zs[k + 1], tol))
    (zf, _, _), (zb, _, _) = halves
    pts = np.array(zb[::-1] + zf[1:])
    folds = sorted(folds, key=lambda f: f.value)
    out = EquilibriumBranch(m.name, vary, {k: v for k, v in vals.items() if k != vary},
                            pts[:, -1].copy(), pts[:, :-1].copy(), folds, status, reason)
    if stability:
        out.unstable = _counts(m, vals, vary, out)
    return out


def _counts(m: DDEModel, vals: dict, vary: str, br: EquilibriumBranch) -> np.ndarray:
    from .spectrum import count_unstable

    cnt = np.full(len(br.values), -1, dtype=int)
    for k, (q, u) in enumerate(zip(br.values, br.states)):
        try:
            with equilibrium_near(m, u):
                cnt[k] = count_unstable(m, dict(vals, **{vary: float(q)}))
        except (ValueError, RuntimeError, np.linalg.LinAlgError):
            pass
    return cnt


def _locate_fold(sys: _System, z: np.ndarray, t: np.ndarray, h: float, znext: np.ndarray,
                 tol: float) -> EquilibriumFold:
    """Brent's method on the tangent's parameter component along the arclength in ``[0, h]``."""
    def tq(s: float) -> float:
        zc = _correct(sys, z + s * t, t, tol) if s > 0 else z
        if zc is None:
            raise ValueError("corrector failed")
        return float(_tangent(sys.jac(zc[:-1], zc[-1]), t)[-1])

    bracket = (float(min(z[-1], znext[-1])), float(max(z[-1], znext[-1])))
    try:
        s = brentq(tq, 0.0, h, xtol=1e-14, rtol=1e-14)
        zc = _correct(sys, z + s * t, t, tol)
    except ValueError:
        zc = None
    if zc is None:
        zc, status = 0.5 * (z + znext), "bracketed"
    else:
        status = "located" if abs(_tangent(sys.jac(zc[:-1], zc[-1]), t)[-1]) < 1e-10 else "bracketed"
    sv = float(np.linalg.svd(sys.jac(zc[:-1], zc[-1])[:, :-1], compute_uv=False)[-1])
    return EquilibriumFold(float(zc[-1]), zc[:-1].copy(), status, bracket, sv)
