"""The four findings of the paper (SPEC 2.5), judged from the computed numbers."""

from __future__ import annotations

from .hopf_tables import HopfCase
from .report import Report

__all__ = ["report_findings"]


def report_findings(rep: Report, unc: HopfCase, ctl: HopfCase, sub_frac: float, reentrant: HopfCase | None,
                    hyst: dict, bistable: tuple | None = None) -> dict:
    """State each finding as holds / does not hold; returns ``{"1": bool, ...}``."""
    rep.h("Findings of the paper (SPEC 2.5), as computed")
    u, uc = unc.points, unc.crit
    f1 = bool(u) and uc[-1].kind == "subcritical" and u[-1].crossing == "-" and \
        hyst.get("bifurcation_uncontrolled", {}).get("hysteresis", False)
    rep.p(f"1. The uncontrolled system loses stability (decreasing v_b through v_b = "
          f"{u[-1].value:.6f}) through a subcritical Hopf bifurcation (Re beta > 0, and the "
          f"simulated up and down sweeps differ): "
          f"**{'holds' if f1 else 'does not hold'}**."
          + (" The unstable cycle born there grows with v_b up to the fold of cycles at "
             f"v_b = {bistable[1]:.7f}, where it meets the stable stick-slip cycle: the system is "
             f"bistable for v_b in [{bistable[0]:.7f}, {bistable[1]:.7f}]." if bistable else "")
          if u else "1. No Hopf point of the uncontrolled system found: **does not hold**.")
    c, cc = ctl.points, ctl.crit
    f2 = bool(c) and all(k.kind == "supercritical" for k in cc) and (
        not u or c[-1].value < u[-1].value) and not hyst.get(
        "bifurcation_controlled", {}).get("hysteresis", True)
    rep.p(f"2. The delayed normal control (Kc = {ctl.params['Kc']}, T = {ctl.params['T']}) shrinks the "
          "unstable range of v_b and makes the bifurcation supercritical (Re beta < 0 at both ends, "
          "no hysteresis in simulation): "
          f"**{'holds' if f2 else 'does not hold'}**.")
    f3 = 0.0 < sub_frac < 1.0
    rep.p(f"3. The criticality curve splits the stability surface into sub- and supercritical parts: "
          f"**{'holds' if f3 else 'does not hold'}**.")
    f4 = reentrant is not None and not hyst.get("bifurcation_reentrant", {}).get("hysteresis", True)
    rep.p(f"4. There are control parameters with stability at low and high v_b, vibration in between, "
          f"supercritical at both ends (and no hysteresis in simulation): "
          f"**{'holds' if f4 else 'does not hold'}**.")
    out = {"1": f1, "2": f2, "3": f3, "4": f4}
    rep.numbers["findings"] = out
    return out
