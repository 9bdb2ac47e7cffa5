"""Natural ends of a branch of periodic orbits: back at a Hopf point, unbounded period, closed on itself."""

from __future__ import annotations

import math

import numpy as np

from .branch_data import BranchPoint, SpecialPoint
from .switch import max_antiperiodic

__all__ = ["branch_end", "hopf_between", "passes_first"]


def hopf_between(m, vals: dict, vary: str, a: float, b: float):
    """The Hopf point of the equilibrium nearest to the step ``[a, b]`` (padded), or None."""
    from ..hopf import hopf_points
    lo, hi = min(a, b), max(a, b)
    pad = max(hi - lo, 1e-6 * max(1.0, abs(lo)))
    try:
        pts = hopf_points(m, vals, vary, (lo - pad, hi + pad))
    except ValueError:
        return None
    return min(pts, key=lambda q: abs(q.value - 0.5 * (a + b))) if pts else None


def branch_end(m, vals: dict, vary: str, start_info: dict, points: list[BranchPoint], max_period: float):
    """``(reason, special point or None)`` when the branch has reached a natural end, else None."""
    bpn = points[-1]
    amp = max(bpn.peak_to_peak.values())
    if start_info["kind"] == "hopf" and len(points) > 3 and \
            amp < 1e-3 * max(max(q.peak_to_peak.values()) for q in points):
        hp = hopf_between(m, vals, vary, points[-2].value, bpn.value)
        if hp is not None:
            return (f"reached the Hopf point {vary} = {hp.value:.10g} (the amplitude vanished)",
                    SpecialPoint("hopf", float(hp.value), 2 * math.pi / hp.omega, {s: 0.0 for s in m.states},
                                 {"omega": float(hp.omega)}))
        return ("returned to a Hopf point (the amplitude vanished)",
                SpecialPoint("hopf", bpn.value, bpn.period, bpn.peak_to_peak, status="bracketed",
                             bracket=(min(points[-2].value, bpn.value), max(points[-2].value, bpn.value))))
    if bpn.period > max_period:
        return (f"the period grows without bound (P = {bpn.period:.4g} > {max_period:.4g}): "
                "homoclinic or sticking limit", None)
    if start_info["kind"] != "hopf" and len(points) > 4 and passes_first(points):
        return "the branch closed on itself (its last step passed the first orbit)", None
    return None


def _features(p: BranchPoint) -> np.ndarray:
    """Value, period, minimum and maximum of every state, and the largest antiperiodic part (what
    tells a period-doubled orbit from the doubled cycle it leaves): an orbit up to its phase."""
    return np.array([p.value, p.period, *p.minimum.values(), *p.maximum.values(),
                     max_antiperiodic(p.orbit)], float)


def passes_first(points: list[BranchPoint], rel: float = 0.05) -> bool:
    """Whether the last step (``points[-2]`` to ``points[-1]``) passed the first orbit.

    In the features of :func:`_features`, each scaled by ``max(1, |first|)``: the first point lies
    within ``rel`` of the step's length of the segment between the step's ends (and within 1e-6 when
    the step is shorter), after the branch has been farther from it than five such steps, and in
    the direction of the branch's first step (not a branch retracing itself).  A continuation step
    lands on the first orbit only by chance, so the test is on the segment.
    """
    f0 = _features(points[0])
    sc = np.maximum(1.0, np.abs(f0))
    a, b = _features(points[-2]) / sc, _features(points[-1]) / sc
    f0 = f0 / sc
    d = b - a
    ln = float(np.linalg.norm(d))
    s = float(np.clip(np.dot(f0 - a, d) / ln ** 2, 0.0, 1.0)) if ln > 0 else 0.0
    if not float(np.linalg.norm(a + s * d - f0)) <= max(1e-6, rel * ln):
        return False
    # only a branch that has been away: next to a branch switch the first points differ mostly in the
    # profile, and a step that wanders there passes the first point's features without a loop
    away = max(float(np.linalg.norm(_features(q) / sc - f0)) for q in points[1:-1])
    # and passing the first orbit the way the branch left it: a branch that turned back and retraced
    # itself passes it the other way, and goes on to the branch's other side
    return away > 5 * ln and float(np.dot(d, _features(points[1]) / sc - f0)) > 0
