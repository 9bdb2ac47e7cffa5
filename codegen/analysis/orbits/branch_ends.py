"""Natural ends of a branch of periodic orbits: back at a Hopf point, unbounded period, closed on itself."""

from __future__ import annotations

import math

from .branch_data import BranchPoint, SpecialPoint

__all__ = ["branch_end", "hopf_between"]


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
    if start_info["kind"] == "orbit" and len(points) > 4:
        # closed on itself: back at the first orbit (value, period and amplitude to 1e-6)
        p0 = points[0]
        if abs(bpn.value - p0.value) <= 1e-6 * max(1.0, abs(p0.value)) and \
                abs(bpn.period - p0.period) <= 1e-6 * p0.period and \
                all(abs(bpn.peak_to_peak[s] - p0.peak_to_peak[s]) <= 1e-6 * max(1.0, p0.peak_to_peak[s])
                    for s in p0.peak_to_peak):
            return "the branch closed on itself", None
    return None
