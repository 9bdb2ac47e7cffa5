"""``python -m codegen simulate``: integrate from the equilibrium plus a perturbation."""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numpy as np

__all__ = ["main", "parse_assignments", "late_peak_to_peak"]


def parse_assignments(items: list[str] | None, what: str) -> dict[str, float]:
    """``["a=1", "b=2.5"]`` -> ``{"a": 1.0, "b": 2.5}``, ValueError naming the bad item."""
    out: dict[str, float] = {}
    for it in items or []:
        if "=" not in it:
            raise ValueError(f"{what} expects NAME=VALUE, got {it!r}")
        k, v = it.split("=", 1)
        try:
            out[k.strip()] = float(v)
        except ValueError:
            raise ValueError(f"{what} {k.strip()} must be a number, got {v!r}") from None
    return out


def late_peak_to_peak(sol, t_end: float, window: float, states: tuple[str, ...]) -> dict[str, float]:
    """Peak-to-peak of each state over ``[t_end - window, t_end]`` from the dense output."""
    t0 = max(sol.t_min, t_end - window)
    npts = int(min(200_000, max(2_000, 50 * (t_end - t0))))
    y = sol(np.linspace(t0, t_end, npts))
    return {s: float(y[i].max() - y[i].min()) for i, s in enumerate(states)}


def main(argv: list[str] | None = None) -> int:
    from ..models import get_model
    from .equilibrium import equilibrium
    from .integrate import METHODS, integrate

    ap = argparse.ArgumentParser(prog="python -m codegen simulate",
                                 description="integrate a model from its equilibrium plus a perturbation")
    ap.add_argument("--model", default="friction_lugre", help="model name (default friction_lugre)")
    ap.add_argument("--set", action="append", metavar="NAME=VALUE", help="parameter override")
    ap.add_argument("--perturb", action="append", metavar="STATE=DELTA",
                    help="added to the equilibrium for the constant initial past")
    ap.add_argument("--t-end", type=float, default=1000.0)
    ap.add_argument("--rtol", type=float, default=1e-6)
    ap.add_argument("--atol", type=float, default=1e-9)
    ap.add_argument("--method", default="auto", choices=METHODS)
    ap.add_argument("--window", type=float, default=100.0, help="time window for late_peak_to_peak")
    ap.add_argument("--json", action="store_true", help="print a JSON summary")
    ap.add_argument("--out", help="write the trajectory (accepted steps) as CSV")
    ap.add_argument("--plot", help="write a time history and phase portrait (PNG/PDF)")
    args = ap.parse_args(argv)
    if not (math.isfinite(args.t_end) and args.t_end > 0):
        raise ValueError(f"--t-end must be > 0, got {args.t_end}")
    if not (math.isfinite(args.window) and args.window > 0):
        raise ValueError(f"--window must be > 0, got {args.window}")
    model = get_model(args.model)
    params = parse_assignments(args.set, "--set")
    perturb = parse_assignments(args.perturb, "--perturb")
    for k in perturb:
        if k not in model.states:
            raise ValueError(f"--perturb: unknown state {k!r}; states: {', '.join(model.states)}")
    vals = model.resolve(params)
    ue = equilibrium(model, vals)
    u0 = ue + np.array([perturb.get(s, 0.0) for s in model.states])
    t0 = time.perf_counter()
    r = integrate(model, vals, (0.0, args.t_end), u0, method=args.method, rtol=args.rtol,
                  atol=args.atol, dense_output=True)
    wall = time.perf_counter() - t0
    ptp = late_peak_to_peak(r.sol, r.t_final, args.window, model.states) if r.sol is not None \
        and len(r.sol.t) else {}
    if args.out:
        header = ",".join(["t", *model.states])
        np.savetxt(args.out, np.column_stack([r.t, r.y.T]), delimiter=",", header=header, comments="")
    if args.plot:
        _plot(args.plot, r, model, ptp)
    summary = {"model": model.name, "params": vals, "method": r.method, "status": r.status,
               "status_name": r.status_name, "message": r.message, "success": r.success,
               "nsteps": r.nsteps, "nreject": r.nreject, "nfev": r.nfev, "njev": r.njev, "nlu": r.nlu,
               "t_final": r.t_final, "equilibrium": dict(zip(model.states, ue.tolist())),
               "final_state": dict(zip(model.states, r.y_final.tolist())),
               "late_peak_to_peak": ptp, "window": args.window, "wall_time_s": wall}
    if args.json:
        print(json.dumps(summary, indent=1))
    else:
        print(f"{model.name}: {r.message}; method {r.method}, {r.nsteps} steps "
              f"({r.nreject} rejected) in {wall * 1e3:.1f} ms")
        print("final state: " + ", ".join(f"{s}={v:.6g}" for s, v in summary["final_state"].items()))
        print(f"peak-to-peak over the last {args.window:g}: "
              + ", ".join(f"{s}={v:.6g}" for s, v in ptp.items()))
    return 0 if r.success else 1


def _plot(path: str, r, model, ptp) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    a1.plot(r.t, r.y[0], lw=0.8)
    a1.set_xlabel("time t (non-dimensional)")
    a1.set_ylabel(f"{model.states[0]} (non-dimensional)")
    if model.n > 1:
        a2.plot(r.y[0], r.y[1], lw=0.6)
        a2.set_xlabel(model.states[0])
        a2.set_ylabel(model.states[1])
    a2.set_title("phase portrait")
    fig.suptitle(f"{model.name}: {r.message}")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
