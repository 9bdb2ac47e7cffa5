"""Step: Hopf points in v_b, uncontrolled and controlled, with their MMS criticality."""

from __future__ import annotations

from dataclasses import dataclass

from ..analysis.criticality import mms_coefficients
from ..analysis.hopf import hopf_points
from .report import Report, hopf_table

__all__ = ["HopfCase", "compute_hopf_case", "report_hopf_cases"]


@dataclass
class HopfCase:
    """Hopf points along v_b at fixed control parameters, with their MMS coefficients."""

    title: str
    params: dict
    points: list
    crit: list


def compute_hopf_case(m, title: str, params: dict, bounds=(0.05, 3.0)) -> HopfCase:
    pts = hopf_points(m, params, "v_b", bounds)
    return HopfCase(title, dict(params), pts, [mms_coefficients(m, h.params, "v_b", h.omega) for h in pts])


def report_hopf_cases(rep: Report, unc: HopfCase, ctl: HopfCase) -> None:
    rep.h("Hopf points in v_b and their criticality (MMS)")
    hopf_table(rep, unc.title, unc.points, unc.crit)
    hopf_table(rep, ctl.title, ctl.points, ctl.crit)
    rep.numbers["uncontrolled_hopf"] = [(h.value, h.omega, c.kind) for h, c in zip(unc.points, unc.crit)]
    rep.numbers["controlled_hopf"] = [(h.value, h.omega, c.kind) for h, c in zip(ctl.points, ctl.crit)]
