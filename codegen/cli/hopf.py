"""``python -m codegen hopf``: all Hopf points along one parameter, with their criticality."""

from __future__ import annotations

import argparse
import time

from ..analysis.criticality import lyapunov_coefficient, mms_coefficients
from ..analysis.hopf import hopf_points
from ..outputs import dumps_json
from .common import add_model_options, model_from_args

__all__ = ["main"]

#: Fields kept under an old name for one release, with what replaces them.
DEPRECATED = {"lyapunov": "renamed first_lyapunov_coefficient (Re c1 of the numerical normal form, "
                          "not a Lyapunov exponent); the old name goes in the next release"}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m codegen hopf",
                                 description="all Hopf points of the equilibrium along one parameter")
    add_model_options(ap)
    ap.add_argument("--vary", required=True, help="parameter to vary")
    ap.add_argument("--range", nargs=2, type=float, required=True, metavar=("LO", "HI"))
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    model, params = model_from_args(args)
    t0 = time.perf_counter()
    pts = hopf_points(model, params, args.vary, tuple(args.range))
    out = {"model": model.name, "params": model.resolve(params), "vary": args.vary,
           "range": list(args.range), "wall_time_s": time.perf_counter() - t0,
           "deprecated": DEPRECATED, "hopf_points": []}
    for h in pts:
        entry = {"param": h.param, "value": h.value, "omega": h.omega, "crossing": h.crossing,
                 "re_dlam_dparam": h.re_dlam}
        try:
            c = mms_coefficients(model, h.params, args.vary, h.omega)
            l1 = lyapunov_coefficient(model, h.params, h.omega).real
            entry.update(re_alpha=c.alpha.real, im_alpha=c.alpha.imag, re_beta=c.beta.real,
                         im_beta=c.beta.imag, first_lyapunov_coefficient=l1,
                         kind=c.kind, amplitude_coefficient=c.amplitude_coefficient,
                         cycle_side="above" if c.side > 0 else "below")
            entry["lyapunov"] = l1      # deprecated alias (see DEPRECATED)
        except ValueError as exc:  # degenerate point: report, do not invent numbers
            entry.update(kind="degenerate", note=str(exc))
        out["hopf_points"].append(entry)
    if args.json:
        print(dumps_json(out, indent=1))
    else:
        for e in out["hopf_points"]:
            print(f"{e['param']} = {e['value']:.12g}  omega = {e['omega']:.12g}  crossing {e['crossing']}"
                  f"  {e['kind']}" + (f"  Re beta = {e['re_beta']:.6g}" if "re_beta" in e else ""))
        if not pts:
            print(f"no Hopf point for {args.vary} in [{args.range[0]}, {args.range[1]}]")
    return 0
