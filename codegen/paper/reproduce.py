"""``reproduce``: the paper's analyses for P0 as named steps, figures and a report.

Every number in ``report.md`` is computed in the run that writes it; each of
the four findings of SPEC section 2.5 is stated as *holds* or *does not hold*
from those numbers.  Each step has a module of its own in this room (compute,
draw, report); this function runs them in order.
"""

from __future__ import annotations

import time
from pathlib import Path

from ..model import Param
from ..models import get_model
from ..outputs import check_output_dir, dumps_json, write_text_atomic
from ..sweep.progress import progress_bar
from .basin import basin_step
from .charts import compute_charts, draw_charts, report_charts
from .diagrams import compute_diagram, draw_diagram, hysteresis, report_diagram
from .doublings import compute_doublings, draw_doublings, report_doublings
from .findings import report_findings
from .friction_loops import compute_friction_loops, draw_friction_loops, loop_widths, report_friction_loops
from .histories import compute_histories, draw_histories, late_ptp, report_histories
from .hopf_tables import compute_hopf_case, report_hopf_cases
from .lyapunov import compute_lyapunov_scan, draw_lyapunov_scan, report_lyapunov_scan
from .orbits import (
    SUBCRITICAL_CONTROLLED,
    compute_branches,
    compute_danger,
    draw_danger,
    report_bistable,
    report_danger,
)
from .reentrant import find_reentrant, report_reentrant
from .report import Report
from .surface import compute_surface, report_surface, subcritical_fraction, write_surface

__all__ = ["MODEL", "check_out_dir", "reproduce"]

MODEL = "friction_lugre"


def check_out_dir(out) -> Path:
    """Create ``out`` if needed and check it is writable (ValueError naming ``--out`` otherwise)."""
    return Path(check_output_dir(out, "--out"))


def _model(params: dict | None):
    m = get_model(MODEL)
    if params:
        # a user's variant of P0: the model's defaults become the given values
        vals = m.resolve(params, scope="equilibrium")
        m.params = tuple(Param(p.name, vals[p.name], p.positive, p.doc) for p in m.params)
    return m


class _Timer:
    """Times a step into the report and advances the progress bar when it ends."""

    def __init__(self, rep: Report, name: str, bar=None, steps: int = 1):
        self.rep, self.name, self.bar, self.steps = rep, name, bar, steps

    def __enter__(self):
        self.t0 = time.perf_counter()
        if self.bar is not None:
            self.bar.set_postfix_str(self.name)

    def __exit__(self, *exc):
        self.rep.timings[self.name] = time.perf_counter() - self.t0
        if self.bar is not None and exc[0] is None:
            self.bar.update(self.steps)


#: the steps of the reproduction before the diagrams, for the progress bar; then come the
#: orbit branches, one step per bifurcation diagram, the subcritical controlled branch, the danger zone
#: and the Lyapunov exponents
_STEPS = ("friction loops", "Hopf points and MMS", "stability charts", "stability surface",
          "re-entrant search", "time histories")


def reproduce(out: Path, quick: bool = False, params: dict | None = None, progress: bool = True) -> Path:
    """Run every analysis for P0 (overridden by ``params``) and write figures and ``report.md``.

    Parameters
    ----------
    out : path
        Output folder (created if needed).
    quick : bool
        Coarser grids and shorter sweeps.
    params : dict, optional
        Parameter values replacing those of P0.
    progress : bool
        Show a progress bar over the steps (tqdm, on stderr, only when it is a
        terminal), with the bifurcation sweeps' own bars below it.

    Returns
    -------
    Path
        ``report.md`` (``report.json`` beside it holds the numbers).
    """
    import matplotlib
    matplotlib.use("Agg")

    out = check_out_dir(out)
    m = _model(params)
    rep = Report()
    files: list[str] = []
    t_all = time.perf_counter()
    bar = progress_bar(len(_STEPS) + 7, progress, "reproduce", unit="step")
    try:
        _run_steps(m, out, quick, rep, files, bar, progress)
    finally:
        bar.close()
    rep.h("Run times")
    for k, v in rep.timings.items():
        rep.p(f"- {k}: {v:.2f} s")
    rep.p(f"- total: {time.perf_counter() - t_all:.2f} s")
    rep.h("Figures")
    rep.p(", ".join(sorted(files)))
    write_text_atomic(out / "report.md", "\n".join(rep.lines) + "\n")
    write_text_atomic(out / "report.json", dumps_json(rep.numbers, indent=1) + "\n")
    return out / "report.md"


def _run_steps(m, out: Path, quick: bool, rep: Report, files: list[str], bar, progress: bool) -> None:
    """The steps of :func:`reproduce`, in order, each timed and counted on ``bar``."""
    rep.p("# Reproduction report: delayed normal control of friction-induced vibrations (P0)")
    rep.p("")
    rep.p(f"Model `{m.name}`; parameters P0: " + ", ".join(f"{k}={v:g}" for k, v in m.defaults.items())
          + ". Every number below was computed by this run (`python -m codegen reproduce"
          + (" --quick" if quick else "") + "`).")

    with _Timer(rep, "friction loops", bar):
        loops = compute_friction_loops(m.defaults)
        draw_friction_loops(m.defaults, loops, out, files)
    report_friction_loops(rep, loop_widths(loops))

    with _Timer(rep, "Hopf points and MMS", bar):
        unc = compute_hopf_case(m, "Uncontrolled (Kc = 0)", {"Kc": 0.0})
        ctl = compute_hopf_case(m, "Controlled (Kc = 0.5, T = 1.0)", {"Kc": 0.5, "T": 1.0})
    report_hopf_cases(rep, unc, ctl)

    with _Timer(rep, "stability charts", bar):
        charts = compute_charts(m, quick)
        ghs = draw_charts(m, charts, out, files)
    report_charts(rep, charts, ghs)

    with _Timer(rep, "stability surface", bar):
        surf = compute_surface(m, *((25, 150) if quick else (60, 400)))
        write_surface(surf, out, files)
    sub_frac = subcritical_fraction(surf)
    report_surface(rep, sub_frac)

    with _Timer(rep, "re-entrant search", bar):
        reentrant = find_reentrant(m, quick)
    report_reentrant(rep, reentrant)

    with _Timer(rep, "time histories", bar):
        runs = compute_histories(m, unc, ctl)
        draw_histories(runs, out, files)
    report_histories(rep, late_ptp(runs))

    rep.h("Bifurcation diagrams in v_b (simulation, up and down sweeps, against MMS)")
    diagrams = [("bifurcation_uncontrolled", "uncontrolled (Kc = 0)", unc, (0.55, 0.95)),
                ("bifurcation_controlled", f"controlled (Kc = {ctl.params['Kc']}, T = {ctl.params['T']})",
                 ctl, (0.2, 0.6))]
    if reentrant is not None:
        pts = reentrant.points
        diagrams.append(("bifurcation_reentrant", reentrant.title, reentrant,
                         (max(0.05, pts[0].value - 0.1), pts[1].value + 0.1)))
    hyst = {}
    branches = {}
    bar.total = len(_STEPS) + len(diagrams) + 4  # + branches, subcritical branch, danger, Lyapunov
    bar.refresh()
    with _Timer(rep, "periodic-orbit branches (diagrams)", bar):
        for name, _, case, rng in diagrams:
            # --quick: only the uncontrolled diagram gets its continued branches
            branches[name] = compute_branches(m, case, rng, quick) if (
                not quick or name == "bifurcation_uncontrolled") else []
    with _Timer(rep, "bifurcation diagrams", bar, steps=0):
        for name, title, case, rng in diagrams:
            bar.set_postfix_str(name)
            ds = compute_diagram(m, case, rng, quick, progress=progress)
            draw_diagram(ds, case, title, name, rng, out, files, branches=branches[name])
            h = hysteresis(ds)
            report_diagram(rep, title, rng, h)
            h.pop("where")
            hyst[name] = h
            bar.update(1)
    rep.numbers["hysteresis"] = hyst

    rep.h("Periodic orbits by collocation: unstable cycles, folds, the exact bistable intervals")
    bistable = {"uncontrolled": report_bistable(rep, "uncontrolled (Kc = 0)",
                                                branches["bifurcation_uncontrolled"])}
    with _Timer(rep, "period doublings (uncontrolled, branch switching)", bar, steps=0):
        dbl = compute_doublings(m, branches["bifurcation_uncontrolled"], quick)
        draw_doublings(dbl, out, files)
    report_doublings(rep, dbl)
    with _Timer(rep, "periodic-orbit branches (subcritical controlled)", bar):
        sub = compute_hopf_case(m, "Controlled, subcritical (Kc = 0.1, T = 1)", SUBCRITICAL_CONTROLLED)
        sub_br = compute_branches(m, sub, (0.5, 0.95), quick)
    bistable["controlled_subcritical"] = report_bistable(
        rep, "controlled, subcritical (Kc = {Kc}, T = {T})".format(**SUBCRITICAL_CONTROLLED), sub_br)
    rep.numbers["bistable_intervals"] = bistable
    with _Timer(rep, "danger zone", bar):
        ch = compute_danger(m, quick)
        draw_danger(ch, out, files, model=m)
    report_danger(rep, ch)

    with _Timer(rep, "basin stability"):
        basin_step(m, quick, branches["bifurcation_uncontrolled"], bistable.get("uncontrolled"), ch, out,
                   files, rep)

    with _Timer(rep, "Lyapunov exponents (stick-slip branch)", bar):
        iv = bistable.get("uncontrolled")
        scan = compute_lyapunov_scan(m, (0.55, iv[1] - 0.002 if iv else 0.8), quick,
                                     branches["bifurcation_uncontrolled"])
        draw_lyapunov_scan(scan, out, files)
    report_lyapunov_scan(rep, scan)

    report_findings(rep, unc, ctl, sub_frac, reentrant, hyst, bistable.get("uncontrolled"))
