"""What the continuation loop does differently on a switched branch (see :mod:`.switch`).

The first tangent, the direction carried to a new mesh, each point on its own mesh without falling
back onto the old branch, the steps refused for falling back, and the end of a period-doubled
branch at the other end of its window.
"""

from __future__ import annotations

import math

import numpy as np

from .branch_data import SpecialPoint
from .branch_steps import Ctx, evaluate, tangent, weights
from .collocation import Orbit, OrbitSolveError, interpolate_orbit
from .switch import antiperiodic_part, max_antiperiodic

__all__ = ["COLLAPSE_TOL", "FOLD_COLLAPSE_TOL", "FallBack", "carry_direction", "collapse_end", "collapsed",
           "evaluate_switched", "switch_tangent"]

#: a switched branch ends at the window's other end when its antiperiodic part is below this
#: fraction of the largest along the branch (at a turning point of the branch: FOLD_COLLAPSE_TOL)
COLLAPSE_TOL = 1e-4
FOLD_COLLAPSE_TOL = 1e-2


def switch_tangent(ctx: Ctx, orb: Orbit, t2: np.ndarray) -> np.ndarray:
    """The first tangent of a switched branch at its first orbit ``orb``, oriented along ``t2``.

    The branch's own tangent where it is well conditioned (within 25 degrees of the switching
    direction ``t2``); else, next to the special point where the tangent system is nearly singular (two
    branches cross there) and its solution mixes in the old branch, ``t2`` with no parameter
    component (the branch leaves a pitchfork at a right angle to the parameter axis)."""
    try:
        t = tangent(ctx, orb, t2)
        if float(np.sum(weights(orb, ctx.m.n) * t * t2)) >= 0.9:
            return t
    except OrbitSolveError:
        pass
    t = t2.copy()
    t[-1] = 0.0
    return t / math.sqrt(float(np.sum(weights(orb, ctx.m.n) * t * t)))


def carry_direction(ctx: Ctx, t: np.ndarray, old: Orbit, new: Orbit) -> np.ndarray:
    """The switching direction ``t`` on ``old``'s mesh interpolated onto ``new``'s, unit weighted norm.

    Not a tangent solve: next to the special point the bordered tangent system is nearly singular (two
    branches cross there) and its solution mixes in the old branch."""
    n = ctx.m.n
    N = old.profile.size
    tp = Orbit(old.params, old.mesh, old.degree, t[:N].reshape(-1, n), 1.0)
    out = np.concatenate([interpolate_orbit(tp, new.mesh).ravel(), t[N:]])
    return out / math.sqrt(float(np.sum(weights(new, n) * out * out)))


def collapse_end(ctx: Ctx, sp: SpecialPoint, start_info: dict,
                 amax: float) -> tuple[str, SpecialPoint] | None:
    """``(reason, period-doubling point)`` when the fold ``sp`` of a period-doubled branch is the end of
    the window (its antiperiodic part below ``FOLD_COLLAPSE_TOL`` of the largest, ``amax``), else None.

    The parameter is even in the antiperiodic part at the window's end, so the branch turns there; a
    turn while the two halves still differ by a percent of their largest difference is a fold of the
    period-doubled branch, not its end."""
    if start_info.get("kind") != "period_doubling" or sp.orbit is None:
        return None
    a = float(np.max(np.abs(antiperiodic_part(sp.orbit)[1])))
    if not a <= FOLD_COLLAPSE_TOL * amax:
        return None
    info = dict(sp.info, antiperiodic_part=a, end_of="the period-doubled branch")
    info.pop("test_error", None)
    pd = SpecialPoint("period_doubling", sp.value, 0.5 * sp.period, sp.peak_to_peak, info, sp.orbit,
                      sp.status, sp.bracket)
    return (f"reached the period doubling {ctx.vary} = {sp.value:.10g} of the cycle of half the period "
            "(the two halves of the orbit became equal)", pd)


def evaluate_switched(ctx: Ctx, orb: Orbit, adapt: bool, direction: np.ndarray):
    """:func:`~.branch_steps.evaluate` for a point of a period-doubled branch: on its own mesh at the fixed
    parameter, unless the two halves of the orbit become equal there (Newton fell onto the doubled cycle
    of half the period); then in the plane orthogonal to the branch's ``direction`` (parameter free).

    A fixed parameter first: where the branch is nearly vertical in the parameter (next to the period
    doubling) a correction in the plane moves the parameter by the discretisation error and the
    parameter of consecutive points zigzags (turning points that are not folds)."""
    out = evaluate(ctx, orb, adapt)
    if adapt and ctx.vary in orb.params and max_antiperiodic(out[0].orbit) < 0.5 * max_antiperiodic(orb):
        try:
            return evaluate(ctx, orb, adapt, direction)
        except OrbitSolveError:
            pass
    return out


class FallBack:
    """Whether a step of a period-doubled branch fell back onto the doubled cycle of half the period.

    That cycle crosses the branch at both ends of a window.  A step is refused when the antiperiodic
    part (:func:`max_antiperiodic`) drops below a tenth of the last point's in one step: the end of
    the window is approached by steps that each shrink it less.
    """

    def __init__(self, start_info: dict):
        self.on = start_info.get("kind") == "period_doubling"

    def falls_back(self, new: Orbit, last: Orbit) -> bool:
        return self.on and max_antiperiodic(new) < 0.1 * max_antiperiodic(last)


def collapsed(ctx: Ctx, start_info: dict, points: list) -> tuple[str, SpecialPoint] | None:
    """The end of a period-doubled branch reached between its last two points (the antiperiodic part of
    the last below ``COLLAPSE_TOL`` of the largest): the period doubling, bracketed by the two values."""
    if start_info.get("kind") != "period_doubling" or len(points) < 3:
        return None
    amax = max(max_antiperiodic(q.orbit) for q in points)
    q, q0 = points[-1], points[-2]
    a = max_antiperiodic(q.orbit)
    if not a <= COLLAPSE_TOL * amax:
        return None
    sp = SpecialPoint("period_doubling", q.value, 0.5 * q.period, q.peak_to_peak,
                      {"antiperiodic_part": a, "end_of": "the period-doubled branch",
                       "trivial_multiplier_error": q.trivial_error}, q.orbit, "bracketed",
                      (min(q0.value, q.value), max(q0.value, q.value)))
    return (f"reached the period doubling {ctx.vary} ~ {q.value:.10g} of the cycle of half the period "
            "(the two halves of the orbit became equal)", sp)
