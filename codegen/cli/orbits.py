"""``python -m codegen orbits``: branches of periodic orbits from every Hopf point in a range."""

from __future__ import annotations

import argparse
import time

import numpy as np

from ..outputs import atomic_path, dumps_json
from .common import add_model_options, check_figure_file, model_from_args

__all__ = ["main", "orbits_at"]


def orbits_at(model, branches, value: float, tol: float = 1e-4) -> list:
    """Every distinct orbit of ``branches`` at exactly ``vary = value``, each once.

    Newton at that value from each bracket of consecutive branch points, then
    corrected on a mesh adapted to the orbit itself (switching times snapped)
    until the trivial multiplier is within the branch's ``trivial_tol`` of 1;
    a point that cannot reach it has ``stability == "uncertain"``.  Two orbits
    are the same when period and every peak-to-peak agree to ``tol``
    (relative): the same orbit reached from two brackets ends on two adapted
    meshes and differs by the discretisation error (1e-5 at 20 intervals on
    the P0 stick-slip cycle, measured).
    """
    from ..analysis.orbits.branch import orbit_at
    from ..analysis.orbits.branch_steps import TRIVIAL_TOL, Ctx, evaluate
    from ..analysis.orbits.collocation import Orbit, OrbitSolveError, interpolate_orbit
    found = []
    for br in branches:
        ctx = Ctx(model, br.vary, br.settings.get("intervals"), br.settings.get("trivial_tol", TRIVIAL_TOL))
        pts = br.points
        for a, b in zip(pts[:-1], pts[1:]):
            if (a.value - value) * (b.value - value) > 0 or a.value == b.value:
                continue
            f = (value - a.value) / (b.value - a.value)
            yb = interpolate_orbit(b.orbit, a.orbit.mesh)
            guess = Orbit(dict(a.orbit.params), a.orbit.mesh, a.orbit.degree,
                          (1 - f) * a.orbit.profile + f * yb, (1 - f) * a.period + f * b.period)
            try:
                o = orbit_at(model, guess, br.vary, value, own=False)
                bp = evaluate(ctx, o)[0]
            except OrbitSolveError:
                continue
            if any(abs(bp.period - q.period) < tol * q.period and
                   all(abs(bp.peak_to_peak[s] - q.peak_to_peak[s]) < tol * max(1.0, q.peak_to_peak[s])
                       for s in bp.peak_to_peak) for q in found):
                continue
            found.append(bp)
    return found


def _largest_exponent(model, vals: dict, vary: str, value: float, point, t_avg: float) -> dict:
    """Largest Lyapunov exponent from the orbit as the initial past (an unstable orbit is left: the
    exponent is then that of the attractor the motion settles on)."""
    from ..simulate.lyapunov import lyapunov_exponents
    orb = point.orbit

    def past(t):
        return orb(np.asarray([t / orb.period]))[0]
    tr = 0.1 * t_avg
    r = lyapunov_exponents(model, dict(vals, **{vary: value}), past, (0.0, tr + t_avg), n=1, transient=tr)
    return {"largest_lyapunov": float(r.exponents[0]), "largest_lyapunov_stderr": float(r.stderr[0]),
            "lyapunov_status": r.status}


def main(argv: list[str] | None = None) -> int:
    from ..analysis.hopf import hopf_points
    from ..analysis.orbits import orbit_branch

    ap = argparse.ArgumentParser(prog="python -m codegen orbits",
                                 description="branches of periodic orbits from every Hopf point in a range")
    add_model_options(ap)
    ap.add_argument("--vary", required=True, help="continuation parameter")
    ap.add_argument("--range", nargs=2, type=float, required=True, metavar=("LO", "HI"))
    ap.add_argument("--at", nargs="+", type=float, default=None, metavar="V",
                    help="also every orbit at these parameter values")
    ap.add_argument("--lyapunov", type=float, default=None, metavar="T",
                    help="with --at: the largest Lyapunov exponent of the motion started on each orbit, "
                         "averaged over T after a transient of T/10")
    ap.add_argument("--intervals", type=int, default=60, help="collocation intervals (default 60)")
    ap.add_argument("--degree", type=int, default=4, help="polynomial degree (default 4)")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--out", default=None, help="figure of the branches (PNG/PDF)")
    args = ap.parse_args(argv)
    model, params = model_from_args(args)
    if args.out is not None:
        check_figure_file(args.out, "--out")
    for v in args.at or []:  # before the branches are computed
        if not np.isfinite(v):
            raise ValueError(f"--at values must be finite numbers, got {v}")
    vals = model.resolve(params)
    if args.vary not in model.param_names:
        raise ValueError(f"--vary: model {model.name} has no parameter {args.vary!r}")
    lo, hi = args.range
    if args.lyapunov is not None and not (args.lyapunov > 0 and args.at):
        raise ValueError(f"--lyapunov needs --at and a positive averaging time, got {args.lyapunov}")
    t0 = time.perf_counter()
    hps = hopf_points(model, vals, args.vary, (lo, hi))
    branches = []
    for hp in hps:
        if any(s.kind == "hopf" and abs(s.value - hp.value) < 1e-6 * max(1.0, abs(hp.value))
               for b in branches for s in b.special_points):
            continue        # already reached as the other end of a branch
        branches.append(orbit_branch(model, vals, args.vary, (lo, hi), start=hp,
                                     intervals=args.intervals, degree=args.degree))
    out = {"model": model.name, "vary": args.vary, "range": [lo, hi],
           "params": {k: v for k, v in vals.items() if k != args.vary},
           "branches": [b.to_json() for b in branches]}
    if not hps:
        out["note"] = f"no Hopf point of the equilibrium for {args.vary} in [{lo:g}, {hi:g}]"
    if args.at:
        out["at"] = []
        for v in args.at:
            orbs = orbits_at(model, branches, v)
            out["at"].append({"value": v, "orbits": [
                {"period": o.period, "peak_to_peak": o.peak_to_peak, "stable": o.stable,
                 "stability": o.stability, "trivial_multiplier_error": o.trivial_error,
                 "intervals": o.orbit.intervals,
                 "multipliers": [[float(z.real), float(z.imag)] for z in o.multipliers],
                 **(_largest_exponent(model, vals, args.vary, v, o, args.lyapunov) if args.lyapunov else {})}
                for o in orbs]})
    out["wall_time_s"] = time.perf_counter() - t0
    if args.out:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(6.5, 4.2))
        for k, b in enumerate(branches):
            b.plot(ax, state=model.states[0], color=f"C{k}", label=f"branch from Hopf {b.start['value']:.6g}")
        if branches:
            ax.legend(fontsize=7)
        ax.set_title(f"{model.name}: periodic orbits (solid stable, dashed unstable)", fontsize=9)
        fig.tight_layout()
        with atomic_path(args.out) as tmp:
            fig.savefig(tmp, dpi=130)
        plt.close(fig)
    if args.json:
        print(dumps_json(out, indent=1))
    else:
        for b in branches:
            print(f"branch from {b.start['kind']} {args.vary} = {b.start['value']:.10g}: "
                  f"{len(b.points)} points, "
                  f"{b.status} ({b.reason})")
            for s in b.special_points:
                where = (f"in [{s.bracket[0]:.10g}, {s.bracket[1]:.10g}] (bracketed)" if s.bracket else
                         f"= {s.value:.10g}")
                print(f"  {s.kind:16s} {args.vary} {where}  period = {s.period:.8g}  "
                      f"peak-to-peak {model.states[0]} = {s.peak_to_peak[model.states[0]]:.6g}")
        for a in out.get("at", []):
            print(f"at {args.vary} = {a['value']:g}: {len(a['orbits'])} orbit(s)")
            for o in a["orbits"]:
                print(f"  period {o['period']:.8g}  peak-to-peak {model.states[0]} = "
                      f"{o['peak_to_peak'][model.states[0]]:.6g}  {o['stability']}"
                      f"  |mu_trivial - 1| = {o['trivial_multiplier_error']:.1e}")
        if not hps:
            print(out["note"])
    return 0 if np.all([b.status == "ok" for b in branches]) or not branches else 1
