"""``python -m codegen danger``: the danger-zone chart (Hopf curves, fold-of-cycles curves, regions)."""

from __future__ import annotations

import argparse
import json
import time

from .common import parse_assignments
from .orbits import check_out, load_model

__all__ = ["main"]


def _axis(vals, flag):
    name, lo, hi = vals
    try:
        lo, hi = float(lo), float(hi)
    except ValueError:
        raise ValueError(f"{flag} expects NAME LO HI with numbers, got {vals}") from None
    if not lo < hi:
        raise ValueError(f"{flag}: need LO < HI, got {lo} {hi}")
    return (name, lo, hi)


def main(argv: list[str] | None = None) -> int:
    from ..analysis.orbits.danger import danger_zone

    ap = argparse.ArgumentParser(prog="python -m codegen danger",
                                 description="danger-zone chart: where a stable cycle coexists with the "
                                             "stable equilibrium")
    ap.add_argument("--model", default="friction_lugre",
                    help="model name or FILE.py (default friction_lugre)")
    ap.add_argument("--set", action="append", metavar="NAME=VALUE", help="parameter override")
    ap.add_argument("--x", nargs=3, required=True, metavar=("NAME", "LO", "HI"))
    ap.add_argument("--y", nargs=3, required=True, metavar=("NAME", "LO", "HI"))
    ap.add_argument("--labels", type=int, default=40, help="grid points per axis for the regions")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--out", default=None, help="figure (PNG/PDF)")
    args = ap.parse_args(argv)
    model = load_model(args.model)
    params = parse_assignments(args.set, "--set")
    x, y = _axis(args.x, "--x"), _axis(args.y, "--y")
    for ax, flag in ((x, "--x"), (y, "--y")):
        if ax[0] not in model.param_names:
            raise ValueError(f"{flag}: model {model.name} has no parameter {ax[0]!r}")
    check_out(args.out)
    t0 = time.perf_counter()
    ch = danger_zone(model, params, x, y, labels=args.labels)
    out = {"model": model.name, **ch.to_json(), "wall_time_s": time.perf_counter() - t0}
    if args.out:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from ..paper.figures import draw_danger_chart

        fig, ax = plt.subplots(figsize=(8.8, 4.8))
        fixed = ", ".join(f"{k}={v:g}" for k, v in params.items())
        draw_danger_chart(ax, ch, model,
                          title=f"{model.name}: danger zone" + (f" ({fixed})" if fixed else ""))
        fig.tight_layout()
        fig.savefig(args.out, dpi=130)
        plt.close(fig)
    if args.json:
        print(json.dumps(out, indent=1))
    else:
        print(f"{len(ch.hopf_curves)} Hopf curve(s), {len(ch.fold_curves)} fold-of-cycles curve(s), "
              f"{len(ch.generalised_hopf)} generalised Hopf point(s)")
        for g in ch.generalised_hopf:
            print(f"  generalised Hopf: {x[0]} = {g.x:.8g}, {y[0]} = {g.y:.8g}")
        for k, v in out["region_fractions"].items():
            print(f"  {k}: {100 * v:.1f} % of the box")
    return 0
