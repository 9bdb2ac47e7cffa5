"""Step: basin stability of the equilibrium, uncontrolled (bistable) and controlled, and a map in (v_b, Kc).

Tests the paper's claims by sampling (Menck et al., Nature Physics 9 (2013) 89):
(a) without control, inside the bistable interval, a perturbation larger than
the unstable cycle throws the system onto the stick-slip cycle (fractions of
both attractors, the margin against the size of the continued unstable
cycle); (b) with control (``Kc = 0.5, T = 1``) in its linearly stable range,
the equilibrium's fraction for perturbations up to a stated amplitude; (c) a
basin map in ``(v_b, Kc)`` at ``T = 1`` beside the danger-zone chart.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..analysis.orbits import orbit_at
from ..analysis.spectrum import CountNotCertified, count_unstable
from ..simulate.equilibrium import equilibrium
from ..sweep.basin import basin_map, basin_stability
from .figures import DANGER_COLOURS, DANGER_NAMES, danger_raster
from .report import Report, save_figure

__all__ = ["AMPLITUDE", "CONTROLLED", "basin_step", "compute_basin", "draw_basin", "draw_basin_map",
           "map_agreement", "report_basin", "unstable_cycle_radii"]

#: half-width of the perturbation box in x and v (z starts at z*)
AMPLITUDE = 1.0
CONTROLLED = {"Kc": 0.5, "T": 1.0}
#: settings per mode: samples at (a), (b), per map point; map grid (v_b, Kc)
SETTINGS = {True: dict(a=200, b=100, b_vb=(0.6, 1.0), map=30, grid=(3, 2)),
            False: dict(a=1000, b=400, b_vb=(0.6, 0.8, 1.0, 1.2), map=100, grid=(10, 6))}
MAP_BOX = (("v_b", 0.3, 1.2), ("Kc", 0.0, 0.5))


def unstable_cycle_radii(m, branches, params: dict) -> dict | None:
    """The unstable cycle at ``params`` from the continued branches: its radius in ``(x - x*, v)``.

    The unstable orbit of the branch nearest in ``v_b`` is corrected onto ``v_b`` itself
    (:func:`~codegen.analysis.orbits.orbit_at`); returns ``rmin``, ``rmax`` (the
    distance of the orbit from the equilibrium, smallest and largest over a
    period), ``period``, ``ptp_x`` and the branch point it came from.
    """
    vb = float(params["v_b"])
    cands = [(abs(p.value - vb), p) for b in branches for p in b.points if p.stable is False]
    if not cands:
        return None
    _, bp = min(cands, key=lambda c: c[0])
    try:
        orb = orbit_at(m, bp.orbit, "v_b", vb)
    except Exception as e:  # a failed correction is reported, not raised
        return {"error": f"{type(e).__name__}: {e}", "from_v_b": bp.value}
    u_eq = equilibrium(m, params)
    _, u = orb.samples(16)
    r = np.hypot(u[:, 0] - u_eq[0], u[:, 1] - u_eq[1])
    return {"rmin": float(r.min()), "rmax": float(r.max()), "period": float(orb.period),
            "ptp_x": float(np.ptp(u[:, 0])), "from_v_b": float(bp.value),
            "curve": (u[:, 0] - u_eq[0], u[:, 1])}


def compute_basin(m, quick: bool, branches: list, bistable: tuple | None, *,
                  workers: int | None = None) -> dict:
    """(a) the uncontrolled bistable point, (b) controlled points, (c) the map (see the module docstring)."""
    s = SETTINGS[bool(quick)]
    amp = {"x": AMPLITUDE, "v": AMPLITUDE}
    out: dict = {"amplitude": AMPLITUDE, "quick": bool(quick)}
    vb = 0.76 if bistable is None or bistable[0] < 0.76 < bistable[1] else 0.5 * (bistable[0] + bistable[1])
    pa = {"Kc": 0.0, "v_b": vb}
    out["uncontrolled"] = basin_stability(m, pa, samples=s["a"], amplitude=amp, orbits=branches,
                                          workers=workers)
    out["bistable"] = bistable
    out["unstable_cycle"] = unstable_cycle_radii(m, branches, m.resolve(pa))
    out["controlled"] = []
    for v in s["b_vb"]:
        pb = {**CONTROLLED, "v_b": v}
        try:
            stable = count_unstable(m, pb) == 0     # only in the linearly stable range
        except CountNotCertified as e:
            out.setdefault("skipped", []).append(f"v_b = {v}: {e}")
            continue
        if stable:
            out["controlled"].append(basin_stability(m, pb, samples=s["b"], amplitude=amp, workers=workers))
    (xn, xlo, xhi), (yn, ylo, yhi) = MAP_BOX
    out["map_samples"] = s["map"]
    out["map"] = basin_map(m, {"T": CONTROLLED["T"]}, x=(xn, xlo, xhi, s["grid"][0]),
                           y=(yn, ylo, yhi, s["grid"][1]), samples=s["map"], amplitude=amp, workers=workers,
                           margin_rays=1)
    return out


def map_agreement(ds, codes: np.ndarray, xs: np.ndarray, ys: np.ndarray) -> dict:
    """Each map point against the danger-zone label at the nearest raster pixel.

    ``equilibrium`` (no cycle) agrees with a fraction of 1, ``unstable`` with a
    linearly unstable equilibrium, ``bistable`` with a fraction below 1; a
    bistable point where every sample returned is ``undecided`` (the box lies
    inside the basin there), anything else ``disagree``.
    """
    names = {0: "equilibrium", 1: "bistable", 2: "unstable"}
    xn, yn = ds.fraction.dims
    rows = []
    for i, xv in enumerate(ds[xn].values):
        for j, yv in enumerate(ds[yn].values):
            code = int(codes[int(np.argmin(np.abs(ys - yv))), int(np.argmin(np.abs(xs - xv)))])
            f = float(ds.fraction.values[i, j])
            unst = bool(ds.unstable.values[i, j])
            lab = names[code]
            if lab == "unstable":
                verdict = "agree" if unst else "disagree"
            elif lab == "equilibrium":
                verdict = "agree" if (f == 1.0 and not unst) else "disagree"
            else:
                verdict = "agree" if (f < 1.0 and not unst) else ("undecided" if f == 1.0 else "disagree")
            rows.append({"x": float(xv), "y": float(yv), "label": lab, "fraction": f, "unstable": unst,
                         "verdict": verdict})
    return {"points": rows, "counts": {k: sum(r["verdict"] == k for r in rows)
                                       for k in ("agree", "undecided", "disagree")}}


def draw_basin_map(ax, ds, danger=None, title: str | None = None):
    """The equilibrium's basin fraction over the map, with the Hopf and fold-of-cycles curves over it."""
    xn, yn = ds.fraction.dims
    xs, ys = ds[xn].values, ds[yn].values
    frac = np.where(ds.unstable.values, np.nan, ds.fraction.values).T
    im = ax.pcolormesh(xs, ys, frac, shading="nearest", cmap="viridis", vmin=0.0, vmax=1.0, zorder=0)
    if danger is not None:
        for k, c in enumerate(danger.hopf_curves):
            ax.plot(c.x, c.y, "k-", lw=1.4, label="Hopf curve" if k == 0 else None)
        for k, f in enumerate(danger.fold_curves):
            ax.plot(f.x, f.y, "--", color="#d00000", lw=1.4, label="fold of cycles" if k == 0 else None)
        if len(xs) > 1 and len(ys) > 1:             # the box of the grid, as the danger chart's
            ax.set_xlim(xs[0], xs[-1])
            ax.set_ylim(ys[0], ys[-1])
        if danger.hopf_curves or danger.fold_curves:
            ax.legend(loc="upper right", fontsize=7)
    ax.set_xlabel(xn)
    ax.set_ylabel(yn)
    ax.set_title(title or "basin fraction of the equilibrium (grey: linearly unstable)", fontsize=9)
    ax.set_facecolor("#c8c8c8")
    return im


def draw_basin(bs: dict, out: Path, files: list[str], danger=None, raster=None) -> None:
    """``basin_uncontrolled`` (samples by label, the margin) and ``basin_map`` (beside the danger zone).

    ``raster``: ``(ChartRaster, codes)`` of the danger zone (:func:`~codegen.paper.figures.danger_raster`).
    """
    import matplotlib.pyplot as plt
    r = bs["uncontrolled"]
    fig, ax = plt.subplots(figsize=(5.6, 4.8))
    colours = {"equilibrium": "#2a7f2a", "unsettled": "#999999", "failed": "k"}
    for lab in r.fractions:
        k = r.labels == lab
        ax.plot(r.offsets[k, 0], r.offsets[k, 1], ".", ms=4, color=colours.get(lab, "#d05000"),
                label=f"{lab} ({int(k.sum())})")
    uc = bs.get("unstable_cycle") or {}
    if "curve" in uc:
        ax.plot(*uc["curve"], "k--", lw=1, label="unstable cycle (continued)")
    if r.margin:
        t = np.linspace(0, 2 * np.pi, 200)
        ax.plot(r.margin * np.cos(t), r.margin * np.sin(t), "b-", lw=1, label=f"margin {r.margin:.4f}")
    ax.set_xlabel("x(0) - x*")
    ax.set_ylabel("v(0)")
    ax.set_aspect("equal")
    ax.set_title(f"uncontrolled, v_b = {r.params['v_b']:g}: where each perturbation goes", fontsize=9)
    ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    save_figure(fig, out, "basin_uncontrolled", files)
    plt.close(fig)

    fig, axes = plt.subplots(1, 2 if raster is not None else 1, figsize=(11, 4.6), squeeze=False)
    im = draw_basin_map(axes[0, 0], bs["map"], danger)
    fig.colorbar(im, ax=axes[0, 0], label="basin fraction")
    if raster is not None:
        r, codes = raster
        rgb = np.array([[int(DANGER_COLOURS[k][i:i + 2], 16) / 255 for i in (1, 3, 5)] for k in (0, 1, 2)])
        ax = axes[0, 1]
        ax.imshow(rgb[codes], origin="lower", extent=r.extent, aspect="auto", interpolation="nearest")
        for c in danger.hopf_curves:
            ax.plot(c.x, c.y, "k-", lw=1.4)
        for f in danger.fold_curves:
            ax.plot(f.x, f.y, "--", color="#d00000", lw=1.4)
        ax.set_xlim(*r.extent[:2])
        ax.set_ylim(*r.extent[2:])
        ax.set_xlabel(danger.x_name)
        ax.set_ylabel(danger.y_name)
        from matplotlib.patches import Patch
        ax.legend(handles=[Patch(color=DANGER_COLOURS[k], label=DANGER_NAMES[k]) for k in (0, 1, 2)],
                  loc="upper right", fontsize=7)
        ax.set_title("danger zone (periodic orbits; Hopf solid, fold of cycles dashed)", fontsize=9)
    fig.tight_layout()
    save_figure(fig, out, "basin_map", files)
    plt.close(fig)


def _frac(r, lab: str) -> str:
    lo, hi = r.intervals[lab]
    return f"{r.count(lab)}/{r.samples} = {r.fractions[lab]:.3f} (95 % Wilson [{lo:.3f}, {hi:.3f}])"


def report_basin(rep: Report, bs: dict, agreement: dict | None = None) -> None:
    A = bs["amplitude"]
    rep.h("Basin stability (random perturbations of the equilibrium)")
    rep.p(f"Constant pasts u* + d, d_x and d_v uniform in [-{A:g}, {A:g}] (z at z*); each sample settled "
          "and classified (decay to the equilibrium, a cycle by its stable amplitude and period, else "
          "unsettled); "
          "the margin is the smallest Euclidean norm of (d_x, d_v) found to escape, bisected along rays "
          "through the nearest escaping samples (an upper bound of the true margin).")
    r = bs["uncontrolled"]
    iv = bs.get("bistable")
    rep.p(f"- (a) uncontrolled, v_b = {r.params['v_b']:g}"
          + (f" (inside the bistable interval [{iv[0]:.5f}, {iv[1]:.5f}])" if iv else "") + ": equilibrium "
          + _frac(r, "equilibrium") + "; " + "; ".join(
              f"{a.label} (period {a.period:.4f}, ptp x {a.ptp.get('x', math.nan):.4f}"
              + (f", matches the continued {'stable' if a.orbit['stable'] else ''} cycle" if a.orbit else "")
              + ") " + _frac(r, a.label) for a in r.attractors[1:])
          + (f"; {r.message}" if r.status != "ok" else "") + ".")
    uc = bs.get("unstable_cycle")
    if r.margin is not None:
        line = (f"- (a) margin {r.margin:.5f} (nearest escaping sample {r.margin_samples:.5f}, largest "
                f"returning sample {r.returned_max:.5f})")
        if uc and "rmin" in uc:
            inside = uc["rmin"] * 0.98 <= r.margin <= uc["rmax"] * 1.02
            line += (f"; the unstable cycle continued to this v_b (corrected from the branch's orbit at "
                     f"v_b = "
                     f"{uc['from_v_b']:.5f}) lies at distance {uc['rmin']:.5f} to {uc['rmax']:.5f} from the "
                     f"equilibrium in (x, v): the margin is {'within' if inside else 'outside'} that range "
                     "(within 2 %)")
        elif uc:
            line += f"; the unstable cycle could not be corrected at this v_b ({uc['error']})"
        rep.p(line + ".")
    for c in bs["controlled"]:
        n_ret = c.count("equilibrium")
        rep.p(f"- (b) controlled (Kc = {c.params['Kc']:g}, T = {c.params['T']:g}), v_b = {c.params['v_b']:g} "
              f"(linearly stable): {n_ret} of {c.samples} samples with |x - x*|, |v| <= {A:g} returned "
              f"(fraction {_frac(c, 'equilibrium')})" + (f"; {c.message}" if c.status != "ok" else "") + ".")
    for why in bs.get("skipped", []):
        rep.p(f"- (b) skipped, the linear stability is not certified: {why}.")
    ds = bs["map"]
    xn, yn = ds.fraction.dims
    rep.p(f"- (c) basin map in ({xn}, {yn}) at T = {CONTROLLED['T']:g}: {ds.sizes[xn]} x {ds.sizes[yn]} "
          f"points, {bs['map_samples']} samples each; fraction from {float(ds.fraction.min()):.3f} "
          f"to {float(ds.fraction.max()):.3f}; linearly unstable at {int(ds.unstable.sum())} points.")
    if agreement is not None:
        c = agreement["counts"]
        rep.p(f"- (c) against the danger-zone chart: {c['agree']} agree, {c['undecided']} undecided "
              f"(bistable but every sample returned: the box is inside the basin), {c['disagree']} disagree"
              + ("" if not c["disagree"] else ": " + "; ".join(
                  f"({p['x']:.3f}, {p['y']:.3f}) {p['label']} with fraction {p['fraction']:.3f}"
                  for p in agreement["points"] if p["verdict"] == "disagree")) + ".")
    margins = [[None if not np.isfinite(v) else float(v) for v in row] for row in ds.margin.values]
    rep.numbers["basin_stability"] = {
        "uncontrolled": r.summary(),
        "unstable_cycle": None if uc is None else {k: v for k, v in uc.items() if k != "curve"},
        "controlled": [c.summary() for c in bs["controlled"]],
        "map": {"x": ds[xn].values.tolist(), "y": ds[yn].values.tolist(),
                "fraction": ds.fraction.values.tolist(), "margin": margins, "agreement": agreement}}


def basin_step(m, quick: bool, branches: list, bistable: tuple | None, danger, out: Path, files: list[str],
               rep: Report) -> dict:
    """Compute, draw and report the basin-stability step (the danger zone's raster read once for both)."""
    bs = compute_basin(m, quick, branches, bistable)
    raster = agreement = None
    if danger is not None:
        raster = danger_raster(danger, m, (240, 160) if quick else (600, 400))
        agreement = map_agreement(bs["map"], raster[1], raster[0].xs, raster[0].ys)
    draw_basin(bs, out, files, danger, raster)
    report_basin(rep, bs, agreement)
    return bs
