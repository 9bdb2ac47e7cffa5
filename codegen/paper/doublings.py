"""Step: the period-doubling sequence of the uncontrolled stick-slip cycle, by branch switching.

From the first located period doubling of a continued branch the period-2 branch is switched onto
(``orbit_branch(start=<period doubling>)``, twice the intervals), from its first located period
doubling the period-4 branch (four times those, at least 480: eight kinks, two per short stick
phase), and so on (full run; ``--quick`` stops after the period-2 branch's first steps).  Reported:
every ``d_n`` with its status (``located``: multiplier -1 to ``trivial_tol`` on an orbit whose
trivial multiplier meets it; else ``bracketed`` with the bracket), the Feigenbaum ratios where three
are known, each branch's size, uncertain points and end, and a figure of the window.
"""

from __future__ import annotations

from pathlib import Path

from ..analysis.orbits import orbit_branch
from .report import Report, save_figure

__all__ = ["compute_doublings", "draw_doublings", "report_doublings"]

#: period-2 branch points in --quick (its start, fold and first stable orbits; about 8 s)
QUICK_POINTS = 30


def compute_doublings(m, branches: list, quick: bool, max_order: int = 4) -> dict | None:
    """The doubling sequence from the first branch of ``branches`` with a located period doubling.

    Returns None when there is none; else ``{"parent", "branches", "sequence"}`` where
    ``sequence`` lists ``(order, SpecialPoint)``: the period doubling of the cycle of period
    ``order`` times the first (1 for the parent's).  A switch that fails is noted in ``"notes"``
    (the sequence stops there).
    """
    parent = next((b for b in branches if any(s.located for s in b.specials("period_doubling"))), None)
    if parent is None:
        return None
    pds = [s for s in parent.specials("period_doubling") if s.located]
    lo, hi = pds[0].value, (pds[1].value if len(pds) > 1 else parent.values.max())
    pad = 0.1 * (hi - lo)
    out = {"parent": parent, "branches": [], "sequence": [(1, pds[0])], "notes": []}
    sp, order, L = pds[0], 1, parent.settings.get("intervals", 60)
    while order < 2 ** max_order:
        order *= 2
        L = 2 * L if order == 2 else max(480, 2 * L)
        if L > 2000:
            out["notes"].append(f"period {order}: not attempted ({L} intervals needed)")
            break
        br = None
        for LL in (L, 2 * L) if not quick and 2 * L <= 2000 else (L,):
            # a branch that fails within its first steps is tried once more on twice the mesh (the
            # short stick phases of a period-4 stick-slip orbit need 480 intervals at least)
            try:
                br = orbit_branch(m, parent.params, parent.vary, (lo - pad, hi + pad), start=sp, intervals=LL,
                                  max_points=QUICK_POINTS if quick else (200 if order == 2 else 80))
            except ValueError as e:
                out["notes"].append(f"period {order} at {LL} intervals: no branch switched onto ({e})")
                continue
            if br.status == "ok" or len(br.points) >= 10:
                break
            out["notes"].append(f"period {order} at {LL} intervals: {br.reason} after {len(br.points)} "
                                "orbits")
        if br is None:
            break
        out["branches"].append((order, br))
        nxt = [s for s in br.specials("period_doubling") if s.located and "end_of" not in s.info]
        if quick or not nxt:
            break
        sp = nxt[0]
        out["sequence"].append((order, sp))
    return out


def _where(s) -> str:
    if s.located:
        return (f"at {s.value:.10f} (located: |mu + 1| = {s.info.get('test_error', float('nan')):.0e}, "
                f"|mu_trivial - 1| = {s.info.get('trivial_multiplier_error', float('nan')):.0e})")
    return f"bracketed in [{s.bracket[0]:.10f}, {s.bracket[1]:.10f}]"


def report_doublings(rep: Report, dbl: dict | None, vary: str = "v_b") -> None:
    """Report lines and ``rep.numbers["period_doublings"]``."""
    if dbl is None:
        rep.p("- period doublings: no located period doubling on the continued branches.")
        rep.numbers["period_doublings"] = None
        return
    seq = dbl["sequence"]
    for order, br in dbl["branches"]:
        unc = sum(p.stable is None for p in br.points)
        sps = "; ".join(f"{s.kind} {_where(s)}" for s in br.special_points) or "none"
        rep.p(f"- period-{order} branch switched onto at {vary} = {br.start['value']:.10f} "
              f"({br.settings['intervals']} intervals): {len(br.points)} orbits ({unc} uncertain: trivial "
              f"multiplier not within {br.settings['trivial_tol']:g} of 1); special points: {sps}; end: "
              f"{br.reason}.")
    ratios = [(seq[k][1].value - seq[k - 1][1].value) / (seq[k + 1][1].value - seq[k][1].value)
              for k in range(1, len(seq) - 1)]
    rep.p("- **period-doubling sequence at Kc = 0**: "
          + "; ".join(f"d_{k} (period {o} -> {2 * o}) {_where(s)}" for k, (o, s) in enumerate(seq, 1))
          + (". Feigenbaum ratios (d_n - d_(n-1)) / (d_(n+1) - d_n): "
             + ", ".join(f"{r:.4f}" for r in ratios) if ratios else
             ". (Fewer than three doublings: no Feigenbaum ratio.)")
          + "".join(f" {n}." for n in dbl["notes"]))
    rep.numbers["period_doublings"] = {
        "values": [s.value for _, s in seq], "status": [s.status for _, s in seq],
        "orders": [o for o, _ in seq],
        "test_errors": [s.info.get("test_error") for _, s in seq],
        "trivial_errors": [s.info.get("trivial_multiplier_error") for _, s in seq],
        "brackets": [list(s.bracket) if s.bracket else None for _, s in seq], "ratios": ratios,
        "branches": [{"order": o, "points": len(b.points),
                      "uncertain": sum(p.stable is None for p in b.points),
                      "intervals": b.settings["intervals"], "reason": b.reason} for o, b in dbl["branches"]],
        "notes": dbl["notes"]}


def draw_doublings(dbl: dict | None, out: Path, files: list[str]) -> None:
    """The window of period doubling: the period-1 branch and every switched branch (peak-to-peak of x;
    solid stable, dashed unstable, dotted uncertain), the located period doublings marked."""
    if dbl is None:
        return
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7.0, 4.6))
    dbl["parent"].plot(ax, state="x", color="C0", label="period 1")
    vals = [s.value for _, s in dbl["sequence"]]
    for k, (order, br) in enumerate(dbl["branches"], 1):
        br.plot(ax, state="x", color=f"C{k}", label=f"period {order}")
        vals += list(br.values)
    span = max(vals) - min(vals)
    x0, x1 = min(vals) - 0.1 * span, max(vals) + 0.1 * span
    ax.set_xlim(x0, x1)
    ys = [p.peak_to_peak["x"] for b in [dbl["parent"]] + [b for _, b in dbl["branches"]] for p in b.points
          if x0 <= p.value <= x1]
    if ys:
        ax.set_ylim(min(ys) - 0.2 * (max(ys) - min(ys)) - 1e-4, max(ys) + 0.2 * (max(ys) - min(ys)) + 1e-4)
    ax.set_title("period doublings at Kc = 0 (branch switching)", fontsize=9)
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    save_figure(fig, out, "period_doubling_window", files)
    plt.close(fig)
