"""Step: search (Kc, T) for a re-entrant case: stable at low and high v_b, supercritical at both ends."""

from __future__ import annotations

import numpy as np

from ..analysis.criticality import mms_coefficients
from ..analysis.hopf import hopf_points
from .hopf_tables import HopfCase
from .report import Report

__all__ = ["find_reentrant", "report_reentrant"]


def find_reentrant(m, quick: bool) -> HopfCase | None:
    """Search (Kc, T) for exactly two Hopf points in v_b (+ then -), both supercritical.

    Among the candidates with an unstable window of width >= 0.1 in v_b, the one whose
    smaller -Re beta is largest is returned (the most robustly supercritical)."""
    Ks = np.linspace(0.2, 1.5, 6 if quick else 14)
    Ts = np.linspace(0.4, 2.0, 5 if quick else 12)
    best = None
    for Kc in Ks:
        for T in Ts:
            pts = hopf_points(m, {"Kc": float(Kc), "T": float(T)}, "v_b", (0.05, 1.5), grid=150)
            if len(pts) != 2 or [h.crossing for h in pts] != ["+", "-"]:
                continue
            crit = [mms_coefficients(m, h.params, "v_b", h.omega) for h in pts]
            if all(c.kind == "supercritical" for c in crit) and pts[1].value - pts[0].value >= 0.1:
                # the most robustly supercritical: far from any generalised Hopf point
                margin = min(-c.beta.real for c in crit)
                if best is None or margin > best[0]:
                    best = (margin, float(Kc), float(T), pts, crit)
    if best is None:
        return None
    _, Kc, T, pts, crit = best
    return HopfCase(f"re-entrant case (Kc = {Kc:.3g}, T = {T:.3g})", {"Kc": Kc, "T": T}, pts, crit)


def report_reentrant(rep: Report, case: HopfCase | None) -> None:
    rep.h("Re-entrant case (found by search)")
    if case is None:
        rep.p("No control parameters with a bounded unstable window in v_b, supercritical at both ends, "
              "were found on the search grid.")
        rep.numbers["reentrant"] = None
        return
    pts, crit = case.points, case.crit
    rep.p(f"Kc = {case.params['Kc']:.4g}, T = {case.params['T']:.4g}: stable for v_b < {pts[0].value:.6f} "
          f"and v_b > {pts[1].value:.6f}, unstable in between; Re beta = {crit[0].beta.real:.4g} and "
          f"{crit[1].beta.real:.4g} (both supercritical).")
    rep.numbers["reentrant"] = {"Kc": case.params["Kc"], "T": case.params["T"],
                                "hopf": [(h.value, c.kind) for h, c in zip(pts, crit)]}
