"""Hopf points of the equilibrium along one parameter: bracketing on the crossing frequencies, Newton in C.

The exact characteristic function is evaluated through the emitted coefficient
kernels (``char_coef``, ``char_eval``) and the C root finder
(``csrc/dde_hopf.c``); no SymPy on these paths.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from ..build.extension import extension_for_model
from ..model import DDEModel
from ..models import as_model
from ..simulate.equilibrium import equilibrium
from .charfun import (
    HopfPoint,
    check_name,
    crossing_omegas,
    default_bounds,
    default_vary,
    phase,
    polish_candidates,
    pq_coefficients,
    resolve_ranges,
)
from .hopf_multi import hopf_points_multi

__all__ = ["hopf_points"]



# -- Hopf points along one parameter -----------------------------------------

#: Largest initial grid of :func:`hopf_points` (a bound on its work).
MAX_GRID = 10**6


def check_engine(engine) -> str:
    """``"compiled"`` (one C call) or ``"python"`` (the reference implementation, same method)."""
    if engine not in ("compiled", "python"):
        raise ValueError(f"engine must be 'compiled' or 'python', got {engine!r}")
    return engine


def hopf_points(model: str | DDEModel, params: Mapping[str, float] | None = None,
                vary: str | None = None, bounds: Sequence[float] | None = None, *,
                grid: int = 400, tol: float = 1e-13, engine: str = "compiled") -> list[HopfPoint]:
    """All Hopf points of the equilibrium as ``vary`` runs over ``bounds``.

    Several delays: :func:`codegen.analysis.hopf_multi.hopf_points_multi`
    (exact reduction along a delay, unstable-root counts otherwise).

    Method (single delay, ``D = P + Q e^{-lam T}``): on a grid of the
    parameter, the crossing frequencies ``w_i`` are the positive roots of the
    crossing polynomial ``|P(iw)|^2 - |Q(iw)|^2``; along each branch ``w_i(q)``
    the phase ``psi_i(q) = angle(-P/Q e^{i w T})`` vanishes exactly at the Hopf
    points.  Where ``Q = 0`` (no delayed feedback, e.g. ``Kc = 0``) the branches
    are the roots of ``P`` in the upper half-plane and ``psi_i`` their real
    parts.  Sign changes of ``psi_i`` that are not ``±pi`` wraps bracket them,
    and Newton on ``D(i w; q) = 0`` (in C) locates each to ``tol``.

    Guarantee: a grid interval is bisected (up to 12 times) until along every
    branch ``|psi|`` changes by less than ``pi/4`` and the number of branches is
    the same at both ends; every transversal zero of ``psi_i`` is then
    bracketed.  Where two branches are born (or die) at a tangency of the
    crossing polynomial, inside an interval bisected to the limit, a Hopf point
    just after the birth has no sign change to bracket (a stability lobe near
    its lowest point, swept along the gain): every branch there is handed to
    Newton, and candidates that do not converge are dropped.

    Parameters
    ----------
    model : str or DDEModel
    params : mapping, optional
        The other parameters (defaults otherwise).
    vary : str, optional
        The parameter to vary; default the model's ``default_vary`` (``v_b`` for the
        friction oscillator), required otherwise.
    bounds : (lo, hi), optional
        Default the declared ``Param.bounds`` of ``vary``, required otherwise.
    grid : int
        Initial number of grid points, in ``[8, MAX_GRID]`` (``MAX_GRID = 10**6``: each
        point costs a characteristic-function evaluation, and the bisection up to 12
        levels deep multiplies that; larger grids would run for hours).
    tol : float
        Newton tolerance (relative steps in ``omega`` and the parameter).
    engine : {"compiled", "python"}
        ``"compiled"``: the whole search in one C call (``dde_hopf_line`` in
        ``csrc/dde_chart.c``); ``"python"``: the reference implementation of
        the same steps (NumPy sampling, one Newton call per bracket).  Both
        give the same points.

    Returns
    -------
    list of HopfPoint
        Sorted by ``value``.
    """
    m = as_model(model)
    vary = default_vary(m, vary)
    iv = check_name(m, vary, "vary")
    lo, hi = default_bounds(m, vary, bounds)
    if isinstance(grid, bool) or not isinstance(grid, (int, np.integer)) or not 8 <= grid <= MAX_GRID:
        raise ValueError(f"grid must be an integer in [8, {MAX_GRID}], got {grid!r}")
    grid = int(grid)
    if not m.delays:
        raise ValueError(f"hopf_points needs a model with delays; {m.name} has none")
    check_engine(engine)
    if not (isinstance(tol, float | int) and math.isfinite(tol) and tol > 0):
        raise ValueError(f"tol must be a positive number, got {tol!r}")
    vals = resolve_ranges(m, params, {vary: (lo, hi)})
    ext = extension_for_model(m)
    pts = _hopf_points(m, ext, vals, iv, vary, lo, hi, grid, tol, engine)
    if not pts:
        _require_an_equilibrium(m, vals, vary, lo, hi)
    return pts


def _require_an_equilibrium(m: DDEModel, vals: dict, vary: str, lo: float, hi: float) -> None:
    """No Hopf point is an answer only where there is an equilibrium to have none (a model
    without a closed form whose Newton finds no equilibrium on the line has nothing to count)."""
    for q in (lo, 0.5 * (lo + hi), hi):
        try:
            equilibrium(m, dict(vals, **{vary: q}))
            return
        except ValueError:
            continue
    raise ValueError(f"no equilibrium of model {m.name} found for {vary} in [{lo:g}, {hi:g}] (Newton "
                     "failed at both ends and the middle), so no Hopf point can be stated: declare "
                     "equilibrium_guess on the model or use codegen.equilibrium_near(model, guess)")


def _hopf_points(m: DDEModel, ext, vals: dict, iv: int, vary: str, lo: float, hi: float, grid: int,
                 tol: float, engine: str) -> list[HopfPoint]:
    if len(m.delays) > 1:
        return hopf_points_multi(m, ext, vals, vary, lo, hi, grid=grid, tol=tol)
    if engine == "compiled":
        p = np.ascontiguousarray(m.param_vector(vals), dtype=float)
        r = ext.hopf_line(m.name, p, iv, lo, hi, grid, float(tol))
        if r["status"] != 0:
            raise RuntimeError(f"Hopf points along {vary}: {r['message']}")
        qs, ws, ds = (np.frombuffer(r[k]) for k in ("value", "omega", "re_dlam"))
        return [HopfPoint(vary, float(q), float(w), "+" if d > 0 else "-", float(d),
                          dict(vals, **{vary: float(q)})) for q, w, d in zip(qs, ws, ds)]
    p0 = np.ascontiguousarray(m.param_vector(vals), dtype=float)
    iT = m.param_names.index(m.delays[0])

    def sample(q: float):
        p = p0.copy()
        p[iv] = q
        P, Q = pq_coefficients(ext, m.name, p)
        if not (np.all(np.isfinite(P)) and np.all(np.isfinite(Q))):
            return "nonfinite", np.zeros(0), np.zeros(0)
        if not np.any(Q):
            # no delayed term (e.g. Kc = 0): an ODE; branches are the roots of P in
            # the upper half-plane and their real parts vanish at the Hopf points
            r = np.polynomial.polynomial.polyroots(np.trim_zeros(P, "b"))
            r = r[r.imag > 1e-12]
            r = r[np.argsort(r.imag)]
            return "ode", r.imag, r.real
        ws = crossing_omegas(P, Q)
        with np.errstate(divide="ignore", invalid="ignore"):
            ph = np.array([phase(P, Q, w, p[iT]) for w in ws])
        return "dde", ws, ph

    found: list[tuple[float, float]] = []

    def scan(qa, sa, qb, sb, depth):
        (ma, wa, pa), (mb, wb, pb) = sa, sb
        ok = ma == mb and len(wa) == len(wb) and np.all(np.isfinite(pa)) and np.all(
            np.isfinite(pb)) and (len(wa) == 0 or np.all(
            (np.abs(pa - pb) < math.pi / 4) | (np.abs(np.abs(pa - pb) - 2 * math.pi) < math.pi / 4)))
        if not ok and depth < 12:
            qm = 0.5 * (qa + qb)
            sm = sample(qm)
            scan(qa, sa, qm, sm, depth + 1)
            scan(qm, sm, qb, sb, depth + 1)
            return
        if ma == mb and len(wa) != len(wb):
            # a pair of branches born (or dying) inside the shortest interval: a Hopf point
            # between the birth and the next sample has no sign change to bracket
            q_w, w_w = (qa, wa) if len(wa) > len(wb) else (qb, wb)
            found.extend((q_w, w) for w in w_w)
        for i in range(min(len(wa), len(wb))):
            if pa[i] == 0.0:
                found.append((qa, wa[i]))
            elif pa[i] * pb[i] < 0 and abs(pa[i] - pb[i]) < math.pi:
                s = pa[i] / (pa[i] - pb[i])
                found.append((qa + s * (qb - qa), wa[i] + s * (wb[i] - wa[i])))

    qs = np.linspace(lo, hi, grid)
    samples = [sample(q) for q in qs]
    for k in range(grid - 1):
        scan(qs[k], samples[k], qs[k + 1], samples[k + 1], 0)
    _, wb, pb = samples[-1]
    for i in range(len(wb)):
        if pb[i] == 0.0:
            found.append((hi, wb[i]))

    return polish_candidates(ext, m, vals, p0, iv, vary, (lo, hi), found, tol)


# -- closed forms ---------------------------------------------------------------


# -- continuation -----------------------------------------------------------------


# -- charts -----------------------------------------------------------------------------


