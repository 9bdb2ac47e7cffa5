"""Location of the special points between two accepted points of a branch.

* fold of cycles: the parameter component of the tangent changes sign; the
  root is found on the pseudo-arclength (a fold is a turning point, the
  natural parameter cannot bracket it);
* a change of the number of multipliers outside the unit circle (period
  doubling at -1, a branch point at +1, a torus pair): the test quantity
  of the crossing multiplier is followed in the natural parameter, each
  evaluation an orbit at that value on its own mesh
  (:func:`~.branch_steps.own_mesh`);
* grazing: the extreme of a switching function passes through 0.

Roots by the Illinois variant of regula falsi (:func:`~.special.illinois`).
A point is ``located`` when its test quantity is within the tolerance
(``trivial_tol`` for a multiplier, 1e-8 for a switching function) and its
orbit's trivial multiplier is within ``trivial_tol`` of 1; otherwise it is
``bracketed`` with the last bracket.
"""

from __future__ import annotations

import numpy as np

from .branch_data import SpecialPoint
from .branch_steps import Ctx, from_z, measures, own_mesh, switch_values, tangent, zvec
from .collocation import Orbit, OrbitSolveError, correct, interpolate_orbit
from .floquet import multipliers, split_multipliers
from .special import classify_crossing, illinois

__all__ = ["locate_change", "locate_crossing", "locate_fold", "locate_grazing"]

GRAZE_TOL = 1e-8


def _between(ctx: Ctx, a: Orbit, b: Orbit):
    """``v -> (orbit, multipliers)`` at a fixed value between orbits ``a`` and ``b``, on its own mesh."""
    va, vb = float(a.params[ctx.vary]), float(b.params[ctx.vary])
    yb = interpolate_orbit(b, a.mesh)
    cache: dict[float, tuple] = {}

    def at(v: float):
        if v not in cache:
            f = (v - va) / (vb - va)
            g = Orbit(dict(a.params, **{ctx.vary: v}), a.mesh, a.degree, (1 - f) * a.profile + f * yb,
                      (1 - f) * a.period + f * b.period)
            o, _ = correct(ctx.ext, ctx.m, g, maxiter=20)
            cache[v] = own_mesh(ctx, o)
        return cache[v]
    return at


def _test(kind: str, rest: np.ndarray) -> float:
    """Signed test quantity of ``kind`` (0 at the bifurcation) from the nontrivial multipliers."""
    rest = np.asarray(rest, complex)
    real = np.abs(rest.imag) < 1e-9 * np.maximum(1.0, np.abs(rest))
    if kind == "period_doubling":
        cand = rest[real & (rest.real < 0)]
        return float(-cand.real.min() - 1.0) if len(cand) else -1.0     # the most negative crosses
    if kind == "branch_point":
        cand = rest[real & (rest.real > 0)]
        return float(cand.real[np.argmin(np.abs(cand.real - 1))] - 1.0) if len(cand) else -1.0
    cand = rest[~real]
    return float(np.abs(cand).max() - 1.0) if len(cand) else -1.0


def _special(ctx: Ctx, kind: str, o: Orbit, mu: np.ndarray, test: float, tol: float,
             bracket: tuple[float, float], info: dict) -> SpecialPoint:
    triv, rest = split_multipliers(mu)
    err = float(abs(triv - 1.0))
    ok = abs(test) <= tol and err <= ctx.trivial_tol
    info = dict(info, trivial_multiplier_error=err, test_error=float(abs(test)))
    if kind in ("period_doubling", "torus", "branch_point") and len(rest):
        c = rest[np.argmin(np.abs(np.abs(rest) - 1))]
        info["multiplier_re"], info["multiplier_im"] = float(c.real), float(c.imag)
    ptp, _, _ = measures(ctx.m, o)
    lo, hi = sorted(bracket)
    return SpecialPoint(kind, float(o.params[ctx.vary]), float(o.period), ptp, info, o,
                        "located" if ok else "bracketed", None if ok else (lo, hi))


def _bracketed_root(f, va: float, fa: float, vb: float, fb: float,
                    ftol: float) -> tuple[float, tuple[float, float]]:
    """Root of ``f`` between ``va`` and ``vb`` (values ``fa``, ``fb`` of opposite signs) by Illinois,
    with the last bracket it kept (for a point reported as bracketed)."""
    br = [va, vb]

    def fun(v: float) -> float:
        if v in (va, vb):
            return fa if v == va else fb
        fv = f(v)
        if fv * fa > 0:
            br[0] = v
        else:
            br[1] = v
        return fv
    v = illinois(fun, va, fa, vb, fb, xtol=1e-13 * max(1.0, abs(va)), ftol=ftol, maxiter=30)
    return v, (br[0], br[1])


def locate_crossing(ctx: Ctx, a: Orbit, mu_a: np.ndarray, b: Orbit, mu_b: np.ndarray,
                    kind: str) -> SpecialPoint | None:
    """The parameter where the multiplier of ``kind`` crosses between orbits ``a`` and ``b`` (own meshes)."""
    at = _between(ctx, a, b)
    va, vb = float(a.params[ctx.vary]), float(b.params[ctx.vary])
    fa, fb = _test(kind, split_multipliers(mu_a)[1]), _test(kind, split_multipliers(mu_b)[1])
    if fa * fb > 0 or va == vb:
        return None
    try:
        v, br = _bracketed_root(lambda v: _test(kind, split_multipliers(at(v)[1])[1]), va, fa, vb, fb,
                                0.1 * ctx.trivial_tol)
        o, mu = (a, mu_a) if v == va else ((b, mu_b) if v == vb else at(v))
    except OrbitSolveError:
        return None
    return _special(ctx, kind, o, mu, _test(kind, split_multipliers(mu)[1]), ctx.trivial_tol, br, {})


def locate_change(ctx: Ctx, pa, rest_a: np.ndarray, pb, rest_b: np.ndarray) -> list[SpecialPoint]:
    """The special point where the number of multipliers outside the unit circle changes between the
    branch points ``pa`` and ``pb`` (nontrivial multipliers ``rest_a``, ``rest_b``): located by
    :func:`locate_crossing`; when that fails (a multiplier that jumps across the circle at a corner of
    the branch, or a test quantity with no sign change) reported ``bracketed`` between the two points,
    with both multipliers nearest the circle in ``info``."""
    kind, _ = classify_crossing(rest_a, rest_b)
    if kind not in ("period_doubling", "torus", "branch_point"):
        return []
    sp = locate_crossing(ctx, pa.orbit, pa.multipliers, pb.orbit, pb.multipliers, kind)
    if sp is not None:
        return [sp]
    near = [complex(r[np.argmin(np.abs(np.abs(r) - 1))]) if len(r) else complex(np.nan)
            for r in (rest_a, rest_b)]
    lo, hi = sorted((pa.value, pb.value))
    info = {"reason": "not located: the test quantity has no root between the points (the multiplier jumps "
                      "across the unit circle)",
            "multiplier_before_re": near[0].real, "multiplier_before_im": near[0].imag,
            "multiplier_after_re": near[1].real, "multiplier_after_im": near[1].imag}
    return [SpecialPoint(kind, 0.5 * (lo + hi), 0.5 * (pa.period + pb.period), pb.peak_to_peak, info, None,
                         "bracketed", (lo, hi))]


def locate_grazing(ctx: Ctx, a: Orbit, mu_a: np.ndarray, b: Orbit, mu_b: np.ndarray,
                   k: int) -> SpecialPoint | None:
    """Grazing of switching function ``k`` between orbits ``a`` and ``b``, in the natural parameter."""
    at = _between(ctx, a, b)
    va, vb = float(a.params[ctx.vary]), float(b.params[ctx.vary])
    lo0, hi0 = switch_values(ctx, a)[k]
    lo1, hi1 = switch_values(ctx, b)[k]
    pick = 0 if lo0 * lo1 <= 0 else 1
    fa, fb = (lo0, lo1) if pick == 0 else (hi0, hi1)
    if fa * fb > 0 or va == vb:
        return None
    try:
        v, br = _bracketed_root(lambda v: switch_values(ctx, at(v)[0])[k][pick], va, fa, vb, fb,
                                0.1 * GRAZE_TOL)
        o, mu = (a, mu_a) if v == va else ((b, mu_b) if v == vb else at(v))
    except OrbitSolveError:
        return None
    return _special(ctx, "grazing", o, mu, switch_values(ctx, o)[k][pick], GRAZE_TOL, br,
                    {"switching_function": ctx.switch[k][0]})


def locate_fold(ctx: Ctx, orb: Orbit, t: np.ndarray, h: float) -> SpecialPoint | None:
    """The fold between ``orb`` (arclength 0) and the next point (arclength ``h``), on the arclength."""
    z = zvec(ctx, orb)
    cache: dict[float, Orbit] = {}

    def on_branch(s: float) -> Orbit:
        if s not in cache:
            cache[s] = correct(ctx.ext, ctx.m, from_z(ctx, z + s * t, orb), ivary=ctx.iv,
                               plane=(z + s * t, t), ref=orb, maxiter=10)[0]
        return cache[s]

    def fun(s: float) -> float:
        return float(t[-1]) if s == 0.0 else float(tangent(ctx, on_branch(s), t)[-1])
    try:
        fa, fb = fun(0.0), fun(h)
        if fa * fb > 0:
            return None
        s = illinois(fun, 0.0, fa, h, fb, xtol=1e-10 * h, ftol=1e-9, maxiter=15)
        o = on_branch(s) if s != 0.0 else orb
        dv = abs(float(tangent(ctx, o, t)[-1])) if s != 0.0 else abs(fa)
    except OrbitSolveError:
        return None
    # the fold's own test is the tangent's parameter component, on the mesh of the last point (a
    # fold is smooth, and Newton at the fixed parameter is singular there: no re-adaptation)
    mu = multipliers(ctx.ext, ctx.m, o)
    return _special(ctx, "fold", o, mu, dv, 1e-6,
                    (float(orb.params[ctx.vary]), float(on_branch(h).params[ctx.vary])), {})
