"""``python -m codegen simulate``: integrate from the equilibrium plus a perturbation."""

from __future__ import annotations

import argparse
import math
import os
import sys
import time

import numpy as np

from ..outputs import atomic_path, dumps_json
from ..simulate.equilibrium import equilibrium
from ..simulate.integrate import METHODS, integrate
from ..simulate.measures import late_peak_to_peak
from .common import (
    add_model_options,
    check_figure_file,
    check_table_file,
    kept,
    model_from_args,
    perturbation,
)

__all__ = ["main"]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m codegen simulate",
                                 description="integrate a model from its equilibrium plus a perturbation")
    add_model_options(ap)
    ap.add_argument("--perturb", action="append", metavar="STATE=DELTA",
                    help="added to the equilibrium for the constant initial past")
    ap.add_argument("--t-end", type=float, default=1000.0)
    ap.add_argument("--rtol", type=float, default=1e-6)
    ap.add_argument("--atol", type=float, default=None,
                    help="absolute tolerance (default: 1e-3 rtol times each state's scale)")
    ap.add_argument("--check-accuracy", action=argparse.BooleanOptionalAction, default=None,
                    help="integrate again at rtol/10 and report (status 1) when the accuracy is not met "
                         "(default: only for very stiff runs)")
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
    if args.out and args.plot and os.path.abspath(args.out) == os.path.abspath(args.plot):
        raise ValueError("--out and --plot name the same file")
    if args.out:
        check_table_file(args.out, "--out")
    if args.plot:
        check_figure_file(args.plot, "--plot")
    model, params = model_from_args(args)
    offsets = perturbation(model, args.perturb)
    vals = model.resolve(params)
    ue = equilibrium(model, vals)
    u0 = ue + offsets
    t0 = time.perf_counter()
    check = "auto" if args.check_accuracy is None else args.check_accuracy
    r = integrate(model, vals, (0.0, args.t_end), u0, method=args.method, rtol=args.rtol,
                  atol=args.atol, dense_output=True, check_accuracy=check)
    wall = time.perf_counter() - t0
    ptp = late_peak_to_peak(r.sol, r.t_final, args.window, model.states) if r.sol is not None \
        and len(r.sol.t) else {}
    try:  # checked up front; a disk that fills meanwhile is still reported, not a traceback
        if args.out:
            # what a reader needs to know what the columns are: four '#' lines, then the column
            # names (pandas.read_csv(path, comment="#"); numpy.loadtxt(path, delimiter=",", skiprows=5))
            meta = [f"# codegen simulate: model {model.name}, states {', '.join(model.states)}",
                    "# params: " + ", ".join(f"{k}={float(v)!r}" for k, v in vals.items()),
                    "# constant past: " + ", ".join(f"{k}={float(v)!r}" for k, v in zip(model.states, u0)),
                    f"# method {r.method}, rtol {args.rtol:g}, status {r.status} ({r.status_name})"]
            header = "\n".join(meta + [",".join(["t", *model.states])])
            with atomic_path(args.out) as tmp:  # a kill leaves the old file or the new complete one
                np.savetxt(tmp, np.column_stack([r.t, r.y.T]), delimiter=",", header=header, comments="")
            kept(args.out)
        if args.plot:
            _plot(args.plot, r, model, ptp)
            kept(args.plot)
    except OSError as e:
        raise ValueError(f"cannot write the output: {e}") from None
    summary = {"model": model.name, "params": vals, "method": r.method, "status": r.status,
               "status_name": r.status_name, "message": r.message, "success": r.success,
               "nsteps": r.nsteps, "nreject": r.nreject, "nfev": r.nfev, "njev": r.njev, "nlu": r.nlu,
               "t_final": r.t_final, "equilibrium": dict(zip(model.states, ue.tolist())),
               "final_state": dict(zip(model.states, r.y_final.tolist())),
               "late_peak_to_peak": ptp, "window": args.window, "wall_time_s": wall}
    if args.json:
        print(dumps_json(summary, indent=1))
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
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120)
    plt.close(fig)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
