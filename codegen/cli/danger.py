"""``python -m codegen danger``: the danger-zone chart (Hopf curves, fold-of-cycles curves, regions)."""

from __future__ import annotations

import argparse
import time

from ..outputs import atomic_path, dumps_json
from .common import add_model_options, check_figure_file, kept, model_from_args, parse_axis

__all__ = ["main"]


def main(argv: list[str] | None = None) -> int:
    from ..analysis.orbits.danger import danger_zone

    ap = argparse.ArgumentParser(prog="python -m codegen danger",
                                 description="danger-zone chart: where a stable cycle coexists with the "
                                             "stable equilibrium")
    add_model_options(ap)
    ap.add_argument("--x", nargs=3, required=True, metavar=("NAME", "LO", "HI"))
    ap.add_argument("--y", nargs=3, required=True, metavar=("NAME", "LO", "HI"))
    ap.add_argument("--labels", type=int, default=40, help="grid points per axis for the regions")
    ap.add_argument("--verify", type=int, default=0, metavar="N",
                    help="check the labels by simulation at N points per region and N points just "
                         "beyond the equilibrium region's boundary (0: no check)")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--out", default=None, help="figure (PNG/PDF)")
    args = ap.parse_args(argv)
    if args.out is not None:
        check_figure_file(args.out, "--out")
    model, params = model_from_args(args)
    x, y = parse_axis(args.x, "--x", ordered=True), parse_axis(args.y, "--y", ordered=True)
    for ax, flag in ((x, "--x"), (y, "--y")):
        if ax[0] not in model.param_names:
            raise ValueError(f"{flag}: model {model.name} has no parameter {ax[0]!r}")
    if args.verify < 0:
        raise ValueError(f"--verify must be an integer >= 0, got {args.verify}")
    t0 = time.perf_counter()
    ch = danger_zone(model, params, x, y, labels=args.labels, verify=args.verify)
    ver = ch.verification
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
        with atomic_path(args.out) as tmp:
            fig.savefig(tmp, dpi=130)
        plt.close(fig)
        kept(args.out)
    if args.json:
        print(dumps_json(out, indent=1))
    else:
        print(f"{len(ch.hopf_curves)} Hopf curve(s), {len(ch.fold_curves)} fold-of-cycles curve(s), "
              f"{len(ch.generalised_hopf)} generalised Hopf point(s)")
        for g in ch.generalised_hopf:
            print(f"  generalised Hopf: {x[0]} = {g.x:.8g}, {y[0]} = {g.y:.8g}")
        for k, v in out["region_fractions"].items():
            print(f"  {k}: {100 * v:.1f} % of the box")
        print("  stability chart: " + ("certified (every label a direct count, every change explained)"
                                       if ch.chart_certified else "NOT certified (see notes)"))
        if ch.notes:
            print(f"incomplete ({len(ch.notes)} note(s)):")
            for n in ch.notes:
                print(f"  - {n}")
        if ver is not None:
            s = ver.settings
            print(f"verification by simulation ({s['n']} point(s) per region, {s['edge']} at the edge of the "
                  f"equilibrium region; t_max = {s['t_max']:.4g}, rtol = {s['rtol']:g}; "
                  f"{ver.wall_time_s:.2f} s):")
            print("\n".join(ver.lines()))
            n_inc = sum(p.verdict == "inconclusive" for p in ver.points)
            print(f"  no checked label disagrees with the simulations ({n_inc} inconclusive)" if ver.ok else
                  f"  {len(ver.disagreements)} disagreement(s), {len(ver.false_safe)} false safe")
    return 0

