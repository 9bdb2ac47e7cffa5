"""``python -m codegen lyapunov``: leading Lyapunov exponents from the equilibrium plus a perturbation."""

from __future__ import annotations

import argparse
import inspect
import math
import time

from ..outputs import dumps_json
from ..simulate.equilibrium import equilibrium
from ..simulate.lyapunov import lyapunov_exponents
from .common import add_model_options, model_from_args, perturbation

__all__ = ["main"]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m codegen lyapunov",
                                 description="Lyapunov exponents of the motion from the equilibrium "
                                             "plus a perturbation (tangent equations, Gram-Schmidt)")
    add_model_options(ap)
    ap.add_argument("--perturb", action="append", metavar="STATE=DELTA",
                    help="added to the equilibrium for the constant initial past")
    ap.add_argument("--t-end", type=float, default=2000.0)
    ap.add_argument("--n", type=int, default=2, help="number of exponents")
    ap.add_argument("--transient", type=float, default=None,
                    help="time discarded at the start (default: a tenth of --t-end)")
    ap.add_argument("--interval", type=float, default=None,
                    help="time between renormalisations (default: the largest delay)")
    ap.add_argument("--blocks", type=int, default=10, help="blocks of the error estimate")
    ap.add_argument("--method", default="rodas4", choices=("rodas4", "dopri5"))
    defaults = inspect.signature(lyapunov_exponents).parameters
    ap.add_argument("--rtol", type=float, default=defaults["rtol"].default)
    ap.add_argument("--atol", type=float, default=defaults["atol"].default)
    ap.add_argument("--check-accuracy", action="store_true",
                    help="run again at rtol/10, atol/10 and report the change beside the error "
                         "(exit status 1 when it exceeds 3 standard errors)")
    ap.add_argument("--json", action="store_true", help="print a JSON summary")
    args = ap.parse_args(argv)
    if not (math.isfinite(args.t_end) and args.t_end > 0):
        raise ValueError(f"--t-end must be > 0, got {args.t_end}")
    if args.n < 1:
        raise ValueError(f"--n must be >= 1, got {args.n}")
    model, params = model_from_args(args)
    offsets = perturbation(model, args.perturb)
    vals = model.resolve(params)
    u0 = equilibrium(model, vals) + offsets
    t0 = time.perf_counter()
    r = lyapunov_exponents(model, vals, u0, (0.0, args.t_end), n=args.n, transient=args.transient,
                           interval=args.interval, blocks=args.blocks, method=args.method,
                           rtol=args.rtol, atol=args.atol, check_accuracy=args.check_accuracy)
    wall = time.perf_counter() - t0
    summary = {"model": model.name, "params": vals, **r.to_dict(), "wall_time_s": wall}
    if args.json:
        print(dumps_json(summary, indent=1))
    else:
        print(f"{model.name}: {r.message}; {r.nsteps} steps in {wall:.2f} s, averaged over "
              f"{r.t_averaged:g} in {r.blocks} blocks")
        for i, (e, s) in enumerate(zip(r.exponents, r.stderr), 1):
            extra = ("" if r.tolerance_change is None
                     else f"   (change under rtol/10: {r.tolerance_change[i - 1]:+.2e})")
            print(f"  lambda_{i} = {e:+.6f} +- {s:.6f}{extra}")
        if args.check_accuracy:
            print(f"  accuracy at rtol={r.rtol:.1e}: {r.accuracy_message}")
    return 0 if r.status == 0 else 1
