"""``python -m codegen chart``: a stability chart with exact region counts, coloured by criticality."""

from __future__ import annotations

import argparse
import time

from ..analysis.charts import stability_chart
from ..outputs import atomic_path, atomic_write, dumps_json
from ..paper.figures import draw_chart
from .common import add_model_options, check_figure_file, has_mms, kept, model_from_args, parse_axis

__all__ = ["main"]


def _axis(ap, flag):
    ap.add_argument(flag, nargs=3, required=True, metavar=("NAME", "LO", "HI"))


def main(argv: list[str] | None = None) -> int:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt


    ap = argparse.ArgumentParser(prog="python -m codegen chart",
                                 description="stability chart: Hopf curves and labelled regions")
    add_model_options(ap)
    _axis(ap, "--x")
    _axis(ap, "--y")
    ap.add_argument("--labels", type=int, default=20,
                    help="grid of exact counts per axis (the shading is refined from it)")
    ap.add_argument("--out", default="chart.png", help="figure (PNG/PDF); the JSON goes beside it")
    ap.add_argument("--json", action="store_true",
                    help="also print the chart's JSON (curves, unstable_roots with rows = y, unresolved, "
                         "certificate) on stdout")
    ap.add_argument("--no-certify", action="store_true",
                    help="propagated labels without the self-check (faster, only as good as the curves)")
    args = ap.parse_args(argv)
    check_figure_file(args.out, "--out")
    if not 2 <= args.labels <= 1000:
        raise ValueError(f"--labels must be an integer in [2, 1000], got {args.labels}")
    x, y = parse_axis(args.x, "--x"), parse_axis(args.y, "--y")
    model, params = model_from_args(args)
    t0 = time.perf_counter()
    ch = stability_chart(model, params, x, y, labels=args.labels, certify=not args.no_certify)
    wall = time.perf_counter() - t0
    fig, ax = plt.subplots(figsize=(8.6, 4.8))
    fixed = ", ".join(f"{k}={v:g}" for k, v in params.items())
    drawn = draw_chart(ax, ch, model, params, criticality=has_mms(model),
                       title=f"{model.name}" + (f" ({fixed})" if fixed else ""))
    ghs = drawn["generalised_hopf"]
    fig.tight_layout()
    with atomic_path(args.out) as tmp:
        fig.savefig(tmp, dpi=130)
    plt.close(fig)
    kept(args.out)
    js = ch.to_json()
    # the fixed parameters only: the axes' own values are grid_x and grid_y
    fixed_params = {k: v for k, v in model.resolve(params).items() if k not in (ch.x_name, ch.y_name)}
    js.update(model=model.name, params=fixed_params, axes={ch.x_name: list(x[1:]), ch.y_name: list(y[1:])},
              wall_time_s=wall,
              generalised_hopf=[{"x": g.x, "y": g.y, "omega": g.omega} for g in ghs])
    jpath = str(args.out).rsplit(".", 1)[0] + ".json"
    with atomic_write(jpath, "w") as f:
        f.write(dumps_json(js))
    kept(jpath)
    if args.json:
        print(dumps_json(js))
        return 0
    cert = ch.certificate
    state = ("not certified" if cert is None else
             "certified" if cert.certified else f"{cert.unresolved} unresolved label(s)")
    print(f"{len(ch.curves)} Hopf curves; {state}; wrote {args.out} and {jpath} ({wall:.2f} s)")
    return 0
