"""Step: continued branches of periodic orbits, the exact bistable intervals and the danger-zone chart."""

from __future__ import annotations

import inspect
from pathlib import Path

from ..analysis.orbits import danger_zone, orbit_branch, verify_danger
from .figures import draw_danger_chart
from .report import Report, save_figure

__all__ = ["DANGER_VERIFY", "SUBCRITICAL_CONTROLLED", "compute_branches", "compute_danger", "draw_danger",
           "report_bistable", "report_danger", "report_verification"]

# a controlled case below the generalised Hopf point of (v_b, Kc) at T = 1: still subcritical
SUBCRITICAL_CONTROLLED = {"Kc": 0.1, "T": 1.0}


def compute_branches(m, case, rng: tuple, quick: bool) -> list:
    """One branch from every Hopf point of ``case`` inside ``rng`` (not already reached by another branch).

    The steps are bounded by the change of the multipliers (no step over grazing or a period-doubling
    window), so the P0 branch at Kc = 0 needs about 90 points over (0.55, 0.95).
    """
    out = []
    for h in case.points:
        if not rng[0] <= h.value <= rng[1]:
            continue
        if any(s.kind == "hopf" and abs(s.value - h.value) < 1e-6 for b in out for s in b.special_points):
            continue
        out.append(orbit_branch(m, case.params, "v_b", rng, start=h, intervals=60,
                                max_points=150 if quick else 300, min_step=1e-4))
    return out


def bistable_interval(branches) -> tuple[float, float] | None:
    """``(v_b at the subcritical Hopf point, v_b at the fold)`` of the first branch with a fold."""
    for b in branches:
        folds = b.folds()
        if folds and b.start.get("criticality") == "subcritical":
            return (b.start["value"], folds[0].value)
    return None


def report_bistable(rep: Report, title: str, branches) -> tuple[float, float] | None:
    iv = bistable_interval(branches)
    for b in branches:
        kinds = ", ".join(f"{s.kind} at v_b = {s.value:.8f}" if s.located else
                          f"{s.kind} bracketed in v_b [{s.bracket[0]:.8f}, {s.bracket[1]:.8f}]"
                          for s in b.special_points)
        unstable = sum(p.stable is False for p in b.points)
        uncertain = sum(p.stable is None for p in b.points)
        tol = b.settings.get("trivial_tol", 1e-6)
        rep.p(f"- {title}: branch from the Hopf point v_b = {b.start['value']:.8f} "
              f"({b.start.get('criticality', '?')}): {len(b.points)} orbits ({unstable} unstable"
              + (f", {uncertain} uncertain: trivial multiplier not within {tol:g} of 1" if uncertain else "")
              + "; each on its own adapted mesh); "
              f"special points: {kinds}; end: {b.reason}.")
    if iv:
        rep.p(f"- {title}: **bistable interval v_b in [{iv[0]:.7f}, {iv[1]:.7f}]** (Hopf point to fold of "
              "cycles): the stable equilibrium coexists with the stable stick-slip cycle, separated by the "
              "unstable cycle born at the Hopf point.")
    return iv


#: points per region (and at the edge of the equilibrium region) checked by simulation
DANGER_VERIFY = {True: 2, False: 4}


def compute_danger(m, quick: bool):
    """The P0 danger zone in ``(v_b, Kc)`` at ``T = 1``, checked by simulation (``ch.verification``)."""
    n = DANGER_VERIFY[bool(quick)]
    kw = dict(labels=16 if quick else 40, intervals=20)
    if "verify" in inspect.signature(danger_zone).parameters:
        kw["verify"] = n
    ch = danger_zone(m, {"T": 1.0}, ("v_b", 0.3, 1.2), ("Kc", 0.0, 0.5), **kw)
    if getattr(ch, "verification", None) is None:
        ch.verification = verify_danger(m, ch, n)
    return ch


def draw_danger(ch, out: Path, files: list[str], model=None) -> None:
    """The danger-zone figure: exact region boundaries when ``model`` is given, else the chart's grid.

    The points checked by simulation (``ch.verification``) are marked by verdict.
    """
    import matplotlib.pyplot as plt
    handles = None
    if model is None:
        fig, ax = plt.subplots(figsize=(6.5, 4.8))
        ch.plot(ax, title="danger zone in (v_b, Kc) at T = 1: Hopf curve, fold of cycles, "
                          "generalised Hopf point")
    else:
        fig, ax = plt.subplots(figsize=(8.8, 4.8))
        handles = draw_danger_chart(ax, ch, model, title="danger zone in (v_b, Kc) at T = 1",
                                    legend=False)["handles"]
    for g in ch.generalised_hopf:
        ax.annotate(f"GH ({g.x:.5f}, {g.y:.5f})", (g.x, g.y), textcoords="offset points", xytext=(8, 4),
                    fontsize=7)
    ver = getattr(ch, "verification", None)
    for verdict, style in (("agree", dict(marker="o", mfc="none", mec="k")),
                           ("inconclusive", dict(marker="s", mfc="none", mec="#a06000")),
                           ("disagree", dict(marker="X", mfc="#d00000", mec="#d00000"))):
        pts = [(p.x, p.y) for p in (ver.points if ver is not None else []) if p.verdict == verdict]
        if pts:
            line, = ax.plot(*zip(*pts), ls="none", ms=6, clip_on=False,
                            label=f"checked by simulation: {verdict}", **style)
            if handles is not None:
                handles.append(line)
    if handles is not None:
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, frameon=False,
                  borderaxespad=0.0)
    fig.tight_layout()
    save_figure(fig, out, "danger_zone", files)
    plt.close(fig)


def report_danger(rep: Report, ch) -> None:
    rep.h("Danger zone in (v_b, Kc) at T = 1 (periodic orbits)")
    for g in ch.generalised_hopf:
        rep.p(f"- generalised Hopf point (Re beta = 0): v_b = {g.x:.8f}, Kc = {g.y:.8f}; the fold-of-cycles "
              "curve starts there.")
    for f in ch.fold_curves:
        rep.p(f"- fold-of-cycles curve: {len(f.x)} points from (v_b, Kc) = ({f.x[0]:.6f}, {f.y[0]:.6f}) to "
              f"({f.x[-1]:.6f}, {f.y[-1]:.6f}); ends: {'; '.join(f.ends)}.")
    fr = ch.to_json()["region_fractions"]
    rep.p(f"- regions of the box: equilibrium only {100 * fr['equilibrium']:.1f} %, bistable (danger zone) "
          f"{100 * fr['bistable']:.1f} %, equilibrium unstable {100 * fr['unstable']:.1f} %.")
    rep.numbers["danger_zone"] = {"generalised_hopf": [[g.x, g.y] for g in ch.generalised_hopf],
                                  "fold_curves": [{"x": f.x.tolist(), "y": f.y.tolist()}
                                                  for f in ch.fold_curves],
                                  "region_fractions": fr}
    ver = getattr(ch, "verification", None)
    if ver is not None:
        report_verification(rep, ver)


def report_verification(rep: Report, ver) -> None:
    """The danger zone's labels against simulations: agreement per region, every disagreement."""
    s = ver.settings
    n_inc = sum(p.verdict == "inconclusive" for p in ver.points)
    rep.p(f"- labels checked by simulation ({s['n']} points per region, {s['edge']} just beyond the boundary "
          f"of the equilibrium region; from the equilibrium plus a small and several large offsets of "
          f"{s['perturbed_state']} as constant past, t_max = {s['t_max']:.0f}, rtol = {s['rtol']:g}): "
          + "; ".join(f"{k} {v['agree']}/{v['checked']} agree" for k, v in ver.summary.items())
          + (" -- no checked label disagrees" + (f" ({n_inc} inconclusive)." if n_inc else ".") if ver.ok else
             f" -- **{len(ver.disagreements)} disagreement(s), {len(ver.false_safe)} false safe**."))
    for line in ver.lines():             # the points that do not agree, each with its runs
        if not line.lstrip().startswith(tuple(ver.summary)):
            rep.p(("    - " if line.startswith("      ") else "  - ") + line.strip())
    rep.numbers["danger_zone"]["verification"] = {
        "summary": ver.summary, "ok": ver.ok, "false_safe": len(ver.false_safe),
        "not_agreeing": [{"x": p.x, "y": p.y, "label": p.label, "verdict": p.verdict, "reason": p.reason}
                         for p in ver.points if p.verdict != "agree"],
        "settings": ver.to_json()["settings"]}
