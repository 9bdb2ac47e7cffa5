"""``python -m codegen reproduce``: the paper's analyses for P0, figures and a report.

Every number in ``report.md`` is computed in the run that writes it; each of
the four findings of SPEC section 2.5 is stated as *holds* or *does not hold*
from those numbers.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["main", "reproduce"]

MODEL = "friction_lugre"


@dataclass
class Report:
    lines: list[str] = field(default_factory=list)
    numbers: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)

    def h(self, text: str) -> None:
        self.lines += ["", f"## {text}", ""]

    def p(self, text: str) -> None:
        self.lines.append(text)


def _save(fig, out: Path, name: str, files: list[str]) -> None:
    for ext in ("png", "pdf"):
        path = out / f"{name}.{ext}"
        fig.savefig(path, dpi=130)
        files.append(path.name)


def _hopf_table(rep: Report, title: str, pts, crit) -> None:
    rep.p(f"**{title}**")
    rep.p("")
    rep.p("| v_b | omega | crossing | alpha (for v_b) | beta | kind | amplitude coefficient |")
    rep.p("|---|---|---|---|---|---|---|")
    for h, c in zip(pts, crit):
        rep.p(f"| {h.value:.8f} | {h.omega:.6f} | {h.crossing} | {c.alpha.real:.6g} {c.alpha.imag:+.6g}i "
              f"| {c.beta.real:.6g} {c.beta.imag:+.6g}i | {c.kind} | {c.amplitude_coefficient:.4g} |")
    rep.p("")


def friction_loops(out: Path, files: list[str]) -> dict:
    """LuGre friction against v_r for prescribed oscillating sliding, beside the static curve."""
    import matplotlib.pyplot as plt
    from scipy.integrate import solve_ivp

    from ..models import get_model
    P = get_model(MODEL).defaults

    def g(v):
        return P["mu_k"] + (P["mu_s"] - P["mu_k"]) * np.exp(-(v / P["v_s"]) ** 2)

    fig, ax = plt.subplots(figsize=(6, 4.2))
    vv = np.linspace(-1.2, 1.2, 600)
    ax.plot(vv, np.sign(vv) * g(vv), "k--", lw=1, label="static Stribeck sign(v) g(v)")
    widths = {}
    for Om in (0.5, 2.0, 8.0):
        def vr(t, Om=Om):
            return 0.5 + 0.45 * np.sin(Om * t)

        def rhs(t, z, vr=vr):
            v = vr(t)
            return [v - P["sigma0"] * abs(v) * z[0] / g(v)]
        t_end = 6 * 2 * math.pi / Om
        te = np.linspace(4 * 2 * math.pi / Om, t_end, 2000)
        s = solve_ivp(rhs, (0, t_end), [g(0.5) / P["sigma0"]], method="Radau", t_eval=te,
                      rtol=1e-9, atol=1e-13)
        v = vr(s.t)
        z = s.y[0]
        dz = v - P["sigma0"] * np.abs(v) * z / g(v)
        f = P["sigma0"] * z + P["sigma1"] * dz + P["sigma2"] * v
        ax.plot(v, f, lw=1.1, label=f"LuGre, forcing frequency {Om:g}")
        # loop width at v_r = 0.5: difference between the two branches
        near = np.abs(v - 0.5) < 0.01
        widths[Om] = float(f[near].max() - f[near].min())
    ax.set_xlabel("relative velocity v_r (non-dimensional)")
    ax.set_ylabel("friction per unit normal load f")
    ax.set_title("LuGre friction hysteresis (v_r = 0.5 + 0.45 sin(W t))")
    ax.legend(fontsize=7)
    fig.tight_layout()
    _save(fig, out, "friction_hysteresis", files)
    plt.close(fig)
    return widths


def reproduce(out: Path, quick: bool = False, params: dict | None = None) -> Path:
    """Run every analysis for P0 (overridden by ``params``) and write figures and ``report.md``."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import codegen

    from ..models import get_model
    from .criticality import criticality_along, mms_coefficients
    from .stability import hopf_points, stability_chart

    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".write_test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise ValueError(f"--out: cannot write into {out}: {exc}") from None
    m = get_model(MODEL)
    if params:
        # a user's variant of P0: the model's defaults become the given values
        from ..model import Param
        vals = m.resolve(params, scope="equilibrium")
        m.params = tuple(Param(p.name, vals[p.name], p.positive, p.doc) for p in m.params)
    rep = Report()
    files: list[str] = []
    t_all = time.perf_counter()
    rep.p("# Reproduction report: delayed normal control of friction-induced vibrations (P0)")
    rep.p("")
    rep.p(f"Model `{m.name}`; parameters P0: " + ", ".join(f"{k}={v:g}" for k, v in m.defaults.items())
          + ". Every number below was computed by this run (`python -m codegen reproduce"
          + (" --quick" if quick else "") + "`).")

    # 1. friction loops
    t0 = time.perf_counter()
    widths = friction_loops(out, files)
    rep.timings["friction loops"] = time.perf_counter() - t0
    rep.h("LuGre friction hysteresis")
    rep.p("Width of the friction loop at v_r = 0.5 for forcing frequencies "
          + ", ".join(f"{k:g}: {v:.4g}" for k, v in widths.items())
          + " (the loop widens with frequency: dynamic friction, absent from the static law).")

    # 2. Hopf points in v_b, uncontrolled and controlled
    t0 = time.perf_counter()
    unc = hopf_points(m, {"Kc": 0.0}, "v_b", (0.05, 3.0))
    unc_c = [mms_coefficients(m, h.params, "v_b", h.omega) for h in unc]
    ctl_params = {"Kc": 0.5, "T": 1.0}
    ctl = hopf_points(m, ctl_params, "v_b", (0.05, 3.0))
    ctl_c = [mms_coefficients(m, h.params, "v_b", h.omega) for h in ctl]
    rep.timings["Hopf points and MMS"] = time.perf_counter() - t0
    rep.h("Hopf points in v_b and their criticality (MMS)")
    _hopf_table(rep, "Uncontrolled (Kc = 0)", unc, unc_c)
    _hopf_table(rep, f"Controlled (Kc = {ctl_params['Kc']}, T = {ctl_params['T']})", ctl, ctl_c)
    rep.numbers["uncontrolled_hopf"] = [(h.value, h.omega, c.kind) for h, c in zip(unc, unc_c)]
    rep.numbers["controlled_hopf"] = [(h.value, h.omega, c.kind) for h, c in zip(ctl, ctl_c)]

    # 3. stability charts
    t0 = time.perf_counter()
    vbs = (0.3, 0.5) if quick else (0.3, 0.4, 0.6)
    labels = 12 if quick else 30
    fig, axes = plt.subplots(1, len(vbs), figsize=(5 * len(vbs), 4.2))
    for ax, vb in zip(np.atleast_1d(axes), vbs):
        ch = stability_chart(m, {"v_b": vb}, ("Kc", 0.0, 3.0), ("T", 0.05, 10.0), labels=labels)
        ch.plot(ax, title=f"(Kc, T) at v_b = {vb}")
        _colour_criticality(ax, m, {"v_b": vb}, ch.curves, criticality_along)
    fig.tight_layout()
    _save(fig, out, "chart_Kc_T", files)
    plt.close(fig)
    ch = stability_chart(m, {"T": 1.0}, ("v_b", 0.05, 1.5), ("Kc", 0.0, 3.0), labels=labels)
    fig, ax = plt.subplots(figsize=(6.5, 5))
    ch.plot(ax, title="(v_b, Kc) at T = 1; red: subcritical, blue: supercritical")
    ghs = _colour_criticality(ax, m, {"T": 1.0}, ch.curves, criticality_along)
    for g in ghs:
        ax.plot(g.x, g.y, "k*", ms=10)
    fig.tight_layout()
    _save(fig, out, "chart_vb_Kc", files)
    plt.close(fig)
    rep.timings["stability charts"] = time.perf_counter() - t0
    rep.h("Stability charts and generalised Hopf points")
    rep.p(f"(Kc, T) charts at v_b = {', '.join(map(str, vbs))}; (v_b, Kc) chart at T = 1 "
          f"({len(ch.curves)} Hopf curve(s)). Region labels are the numbers of unstable roots.")
    rep.p("Generalised Hopf points (Re beta = 0) on the (v_b, Kc) chart at T = 1: "
          + ("; ".join(f"v_b = {g.x:.8f}, Kc = {g.y:.8f}, omega = {g.omega:.6f}" for g in ghs)
             if ghs else "none found") + ".")
    rep.numbers["generalised_hopf_T1"] = [(g.x, g.y, g.omega) for g in ghs]

    # 4. stability surface with the criticality curve
    t0 = time.perf_counter()
    sub_frac = _surface(out, files, m, *((25, 150) if quick else (60, 400)))
    rep.timings["stability surface"] = time.perf_counter() - t0
    rep.h("Stability surface")
    rep.p(f"Surface (v_b, Kc(omega), T_0(omega)) of the first delay branch, coloured by the sign of "
          f"Re beta: {100 * sub_frac:.1f}% of its sampled points are subcritical, "
          f"{100 * (1 - sub_frac):.1f}% supercritical; the criticality curve (Re beta = 0) separates them.")

    # 5. the re-entrant case, found by search
    t0 = time.perf_counter()
    reentrant = _find_reentrant(m, quick)
    rep.timings["re-entrant search"] = time.perf_counter() - t0
    rep.h("Re-entrant case (found by search)")
    if reentrant is None:
        rep.p("No control parameters with a bounded unstable window in v_b, supercritical at both ends, "
              "were found on the search grid.")
    else:
        (Kc_r, T_r), pts_r, crit_r = reentrant
        rep.p(f"Kc = {Kc_r:.4g}, T = {T_r:.4g}: stable for v_b < {pts_r[0].value:.6f} and v_b > "
              f"{pts_r[1].value:.6f}, unstable in between; Re beta = {crit_r[0].beta.real:.4g} and "
              f"{crit_r[1].beta.real:.4g} (both supercritical).")
    rep.numbers["reentrant"] = None if reentrant is None else {
        "Kc": reentrant[0][0], "T": reentrant[0][1],
        "hopf": [(h.value, c.kind) for h, c in zip(reentrant[1], reentrant[2])]}

    # 6. time histories
    t0 = time.perf_counter()
    th = _time_histories(out, files, m, unc, ctl_params, ctl, codegen)
    rep.timings["time histories"] = time.perf_counter() - t0
    rep.h("Time histories")
    for k, v in th.items():
        rep.p(f"- {k}: late peak-to-peak of x = {v:.4g}")
    rep.numbers["time_histories"] = th

    # 7. bifurcation diagrams by simulation (up and down sweeps) against MMS
    t0 = time.perf_counter()
    rep.h("Bifurcation diagrams in v_b (simulation, up and down sweeps, against MMS)")
    diagrams = [("bifurcation_uncontrolled", "uncontrolled (Kc = 0)", {"Kc": 0.0}, unc, unc_c,
                 (0.55, 0.95)),
                ("bifurcation_controlled", f"controlled (Kc = {ctl_params['Kc']}, T = {ctl_params['T']})",
                 ctl_params, ctl, ctl_c, (0.2, 0.6))]
    if reentrant is not None:
        (Kc_r, T_r), pts_r, crit_r = reentrant
        lo = max(0.05, pts_r[0].value - 0.1)
        diagrams.append(("bifurcation_reentrant", f"re-entrant case (Kc = {Kc_r:.3g}, T = {T_r:.3g})",
                         {"Kc": Kc_r, "T": T_r}, pts_r, crit_r, (lo, pts_r[1].value + 0.1)))
    hyst = {}
    for name, title, prm, pts, crit, rng in diagrams:
        hyst[name] = _bifurcation_diagram(out, files, m, name, title, prm, pts, crit, rng, quick, rep)
    rep.timings["bifurcation diagrams"] = time.perf_counter() - t0
    rep.numbers["hysteresis"] = hyst

    # findings
    rep.h("Findings of the paper (SPEC 2.5), as computed")
    f1 = bool(unc) and unc_c[-1].kind == "subcritical" and unc[-1].crossing == "-" and \
        hyst.get("bifurcation_uncontrolled", {}).get("hysteresis", False)
    rep.p(f"1. The uncontrolled system loses stability (decreasing v_b through v_b = "
          f"{unc[-1].value:.6f}) through a subcritical Hopf bifurcation (Re beta > 0, and the "
          f"simulated up and down sweeps differ): "
          f"**{'holds' if f1 else 'does not hold'}**."
          if unc else "1. No Hopf point of the uncontrolled system found: **does not hold**.")
    f2 = bool(ctl) and all(c.kind == "supercritical" for c in ctl_c) and (
        not unc or ctl[-1].value < unc[-1].value) and not hyst.get(
        "bifurcation_controlled", {}).get("hysteresis", True)
    rep.p(f"2. The delayed normal control (Kc = {ctl_params['Kc']}, T = {ctl_params['T']}) shrinks the "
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
    rep.numbers["findings"] = {"1": f1, "2": f2, "3": f3, "4": f4}

    rep.h("Run times")
    for k, v in rep.timings.items():
        rep.p(f"- {k}: {v:.2f} s")
    rep.p(f"- total: {time.perf_counter() - t_all:.2f} s")
    rep.h("Figures")
    rep.p(", ".join(sorted(files)))
    (out / "report.md").write_text("\n".join(rep.lines) + "\n")
    (out / "report.json").write_text(json.dumps(rep.numbers, indent=1, default=str) + "\n")
    return out / "report.md"


def _bifurcation_diagram(out: Path, files: list[str], m, name: str, title: str, prm: dict, pts, crit,
                         rng: tuple, quick: bool, rep: Report) -> dict:
    """Up/down simulation sweep in v_b with the MMS branches and the linear boundary."""
    import matplotlib.pyplot as plt

    from .sweep import bifurcation_sweep
    n = 13 if quick else 41
    values = np.linspace(rng[0], rng[1], n)
    t_max = 2000.0 if quick else 5000.0
    ds = bifurcation_sweep(m, prm, "v_b", values, direction="both", t_settle=40.0, t_max=t_max,
                           window=20.0, tol=1e-2, perturb={"x": 0.05})
    up = np.asarray(ds["ptp_x"].sel(direction="up"))
    down = np.asarray(ds["ptp_x"].sel(direction="down"))
    capped = np.asarray(ds["capped"]).astype(bool)
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    ax.plot(values, up, "o-", ms=4, color="tab:orange", label="simulation, v_b increasing")
    ax.plot(values, down, "s--", ms=4, mfc="none", color="tab:green", label="simulation, v_b decreasing")
    for h, c in zip(pts, crit):
        if not rng[0] <= h.value <= rng[1]:
            continue
        ax.axvline(h.value, color="grey", lw=0.8, ls=":")
        d = np.linspace(0, 0.03, 200)   # MMS is a local (small-amplitude) result
        v = h.value + c.side * d
        inside = (v >= rng[0]) & (v <= rng[1])
        amp = 2 * c.amplitude_coefficient * np.sqrt(d)   # peak-to-peak = 2 x amplitude
        keep = inside & (amp < 2.5)
        ax.plot(v[keep], amp[keep], "k-" if c.kind == "supercritical" else "k--", lw=1.2,
                label=f"MMS branch at v_b = {h.value:.4f} ({c.kind})")
    ax.set_xlabel("belt velocity v_b (non-dimensional)")
    ax.set_ylabel("peak-to-peak of x (non-dimensional)")
    ax.set_title(f"bifurcation diagram, {title}", fontsize=10)
    ax.legend(fontsize=7)
    fig.tight_layout()
    _save(fig, out, name, files)
    plt.close(fig)
    scale = max(1e-12, float(np.nanmax(np.concatenate([up, down]))))
    settled = ~capped.any(axis=0)          # both directions converged at this v_b
    # coexisting attractors, not the lag of a slow transient near a boundary: one sweep on a
    # large cycle (half the largest amplitude or more), the other at most a tenth of it
    hi_, lo_ = np.maximum(up, down), np.minimum(up, down)
    differ = (hi_ >= 0.5 * scale) & (lo_ <= 0.1 * hi_) & settled
    hyst = bool(differ.any())
    where = values[differ]
    rep.p(f"- {title}: {n} points in [{rng[0]:.3g}, {rng[1]:.3g}], up/down sweeps "
          + (f"differ (hysteresis) for v_b in [{where.min():.3f}, {where.max():.3f}]" if hyst
             else "agree (no hysteresis)")
          + f"; largest peak-to-peak {scale:.3g}; {int(capped.sum())} point(s) hit the time cap.")
    return {"hysteresis": hyst, "max_ptp": scale, "capped": int(capped.sum()),
            "values": values.tolist(), "up": up.tolist(), "down": down.tolist()}


def _colour_criticality(ax, m, params, curves, criticality_along):
    ghs = []
    for c in curves:
        rb, g = criticality_along(m, params, c)
        ghs += g
        for k in range(len(c.x) - 1):
            if np.isfinite(rb[k]):
                ax.plot(c.x[k:k + 2], c.y[k:k + 2], "-", lw=2.2,
                        color="tab:red" if rb[k] > 0 else "tab:blue")
    return ghs


def _surface(out: Path, files: list[str], m, n_vb: int, n_w: int, name: str = "stability_surface",
             bounds: tuple = ((0.05, 1.5), (0.0, 3.0), (0.0, 10.0))) -> float:
    """The first delay branch of the stability surface, coloured by the sign of Re beta."""
    import matplotlib.pyplot as plt

    from ..extension import extension_for_model
    from .stability import stability_surface
    ext = extension_for_model(m.name)
    w = np.linspace(0.3, 4.0, n_w)
    surf = stability_surface(m, None, *bounds, n_vb=n_vb, branches=1, omega=w)
    vbs, K, T = surf["v_b"], surf["Kc"][0], surf["T"][0]
    RB = np.full((n_vb, n_w), np.nan)
    base = m.resolve()
    ik, it = m.param_names.index("Kc"), m.param_names.index("T")
    for i, vb in enumerate(vbs):
        p = np.array(m.param_vector(dict(base, v_b=vb)))
        for j in np.nonzero(np.isfinite(K[i]))[0]:
            p[ik], p[it] = K[i, j], T[i, j]
            RB[i, j] = ext.mms(m.name, p, w[j])[-2]
    fig = plt.figure(figsize=(7, 5.5))
    ax = fig.add_subplot(projection="3d")
    V = np.repeat(vbs[:, None], n_w, axis=1)
    colours = np.where(RB > 0, 0.85, 0.25)
    from matplotlib import cm
    ax.plot_surface(V, K, T, facecolors=cm.coolwarm(np.nan_to_num(colours, nan=0.5)), linewidth=0,
                    antialiased=False, alpha=0.8, shade=False)
    # criticality curve: sign changes of Re beta along omega
    cx, cy, cz = [], [], []
    for i in range(n_vb):
        for j in range(n_w - 1):
            a, b = RB[i, j], RB[i, j + 1]
            if np.isfinite(a) and np.isfinite(b) and a * b < 0:
                s = a / (a - b)
                cx.append(vbs[i])
                cy.append(K[i, j] + s * (K[i, j + 1] - K[i, j]))
                cz.append(T[i, j] + s * (T[i, j + 1] - T[i, j]))
    ax.scatter(cx, cy, cz, color="k", s=6, label="criticality curve (Re beta = 0)")
    ax.set_xlabel("v_b")
    ax.set_ylabel("Kc")
    ax.set_zlabel("T")
    ax.set_title("stability surface: red subcritical, blue supercritical")
    ax.legend(fontsize=7)
    fig.tight_layout()
    _save(fig, out, name, files)
    plt.close(fig)
    fin = np.isfinite(RB)
    return float(np.mean(RB[fin] > 0)) if fin.any() else 0.0


def _find_reentrant(m, quick: bool):
    """Search (Kc, T) for exactly two Hopf points in v_b (+ then -), both supercritical.

    Among the candidates with an unstable window of width >= 0.1 in v_b, the one whose
    smaller -Re beta is largest is returned (the most robustly supercritical)."""
    from .criticality import mms_coefficients
    from .stability import hopf_points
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
                    best = (margin, (float(Kc), float(T)), pts, crit)
    return None if best is None else best[1:]


def _time_histories(out: Path, files: list[str], m, unc, ctl_params, ctl, codegen) -> dict:
    import matplotlib.pyplot as plt

    from .equilibrium import equilibrium
    cases = []
    if unc:
        v = unc[-1].value + 0.02
        unc_p = {"Kc": 0.0, "v_b": v}
        cases.append((f"uncontrolled, v_b = {v:.3f}, large perturbation (stick-slip)", unc_p, 1.0))
        cases.append((f"uncontrolled, v_b = {v:.3f}, small perturbation (decays)", unc_p, 1e-3))
    if len(ctl) == 2:
        v = 0.5 * (ctl[0].value + ctl[1].value)
        cases.append((f"controlled, v_b = {v:.3f} (small cycle)", dict(ctl_params, v_b=v), 1.0))
    res = {}
    if not cases:
        return res
    fig, axes = plt.subplots(len(cases), 2, figsize=(10, 3 * len(cases)), squeeze=False)
    for (label, prm, dx), (a1, a2) in zip(cases, axes):
        vals = m.resolve(prm)
        u0 = equilibrium(m, vals) + np.array([dx, 0.0, 0.0])
        r = codegen.integrate(m, vals, (0, 400), u0, rtol=1e-8, atol=1e-11,
                              t_eval=np.linspace(0, 400, 40001))
        a1.plot(r.t, r.y[0], lw=0.6)
        a1.set_xlabel("t (non-dimensional)")
        a1.set_ylabel("x")
        a1.set_title(label, fontsize=9)
        late = r.t > 300
        a2.plot(r.y[0][late], r.y[1][late], lw=0.8)
        a2.set_xlabel("x")
        a2.set_ylabel("v = x'")
        a2.set_title("phase portrait, t > 300", fontsize=9)
        res[label] = float(r.y[0][late].max() - r.y[0][late].min())
    fig.tight_layout()
    _save(fig, out, "time_histories", files)
    plt.close(fig)
    return res


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m codegen reproduce",
                                 description="the paper's analyses for P0: figures and report.md")
    ap.add_argument("--quick", action="store_true", help="coarser grids (under 2 minutes)")
    ap.add_argument("--out", default="results", help="output folder (default results/)")
    ap.add_argument("--set", action="append", metavar="NAME=VALUE", help="change a parameter of P0")
    args = ap.parse_args(argv)
    from .simulate_cli import parse_assignments
    t0 = time.perf_counter()
    path = reproduce(Path(args.out), quick=args.quick, params=parse_assignments(args.set, "--set"))
    print(f"wrote {path} and figures in {os.path.dirname(os.path.abspath(path))} "
          f"({time.perf_counter() - t0:.1f} s)")
    return 0
