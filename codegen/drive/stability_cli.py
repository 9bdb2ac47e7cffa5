"""``python -m codegen hopf | chart | surface``: linear stability from the command line."""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from .simulate_cli import parse_assignments

__all__ = ["hopf_main", "chart_main", "surface_main"]


def _common(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("--model", default="friction_lugre", help="model name (default friction_lugre)")
    ap.add_argument("--set", action="append", metavar="NAME=VALUE", help="parameter override")


def hopf_main(argv: list[str] | None = None) -> int:
    from ..models import get_model
    from .criticality import lyapunov_coefficient, mms_coefficients
    from .stability import hopf_points

    ap = argparse.ArgumentParser(prog="python -m codegen hopf",
                                 description="all Hopf points of the equilibrium along one parameter")
    _common(ap)
    ap.add_argument("--vary", required=True, help="parameter to vary")
    ap.add_argument("--range", nargs=2, type=float, required=True, metavar=("LO", "HI"))
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    model = get_model(args.model)
    params = parse_assignments(args.set, "--set")
    t0 = time.perf_counter()
    pts = hopf_points(model, params, args.vary, tuple(args.range))
    out = {"model": model.name, "params": model.resolve(params), "vary": args.vary,
           "range": list(args.range), "wall_time_s": time.perf_counter() - t0,
           "hopf_points": []}
    for h in pts:
        entry = {"param": h.param, "value": h.value, "omega": h.omega, "crossing": h.crossing,
                 "re_dlam_dparam": h.re_dlam}
        try:
            c = mms_coefficients(model, h.params, args.vary, h.omega)
            entry.update(re_alpha=c.alpha.real, im_alpha=c.alpha.imag, re_beta=c.beta.real,
                         im_beta=c.beta.imag, lyapunov=lyapunov_coefficient(model, h.params, h.omega).real,
                         kind=c.kind, amplitude_coefficient=c.amplitude_coefficient,
                         cycle_side="above" if c.side > 0 else "below")
        except ValueError as exc:  # degenerate point: report, do not invent numbers
            entry.update(kind="degenerate", note=str(exc))
        out["hopf_points"].append(entry)
    if args.json:
        print(json.dumps(out, indent=1))
    else:
        for e in out["hopf_points"]:
            print(f"{e['param']} = {e['value']:.12g}  omega = {e['omega']:.12g}  crossing {e['crossing']}"
                  f"  {e['kind']}" + (f"  Re beta = {e['re_beta']:.6g}" if "re_beta" in e else ""))
        if not pts:
            print(f"no Hopf point for {args.vary} in [{args.range[0]}, {args.range[1]}]")
    return 0


def _axis(ap, flag):
    ap.add_argument(flag, nargs=3, required=True, metavar=("NAME", "LO", "HI"))


def _parse_axis(vals, flag) -> tuple:
    try:
        return (vals[0], float(vals[1]), float(vals[2]))
    except ValueError:
        raise ValueError(f"{flag} expects NAME LO HI with numbers, got {' '.join(vals)}") from None


def chart_main(argv: list[str] | None = None) -> int:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..models import get_model
    from .stability import stability_chart

    ap = argparse.ArgumentParser(prog="python -m codegen chart",
                                 description="stability chart: Hopf curves and labelled regions")
    _common(ap)
    _axis(ap, "--x")
    _axis(ap, "--y")
    ap.add_argument("--labels", type=int, default=20, help="grid of region labels per axis")
    ap.add_argument("--out", default="chart.png", help="figure (PNG/PDF); the JSON goes beside it")
    args = ap.parse_args(argv)
    model = get_model(args.model)
    params = parse_assignments(args.set, "--set")
    x, y = _parse_axis(args.x, "--x"), _parse_axis(args.y, "--y")
    t0 = time.perf_counter()
    ch = stability_chart(model, params, x, y, labels=args.labels)
    wall = time.perf_counter() - t0
    _check_writable(args.out)
    fig, ax = plt.subplots(figsize=(6.5, 5))
    fixed = ", ".join(f"{k}={v:g}" for k, v in params.items())
    ch.plot(ax, title=f"{model.name}" + (f" ({fixed})" if fixed else "")
            + "\nred: subcritical, blue: supercritical, *: generalised Hopf")
    ghs = []
    if extension_has_mms(model):
        from .criticality import criticality_along
        from .reproduce import _colour_criticality
        ghs = _colour_criticality(ax, model, params, ch.curves, criticality_along)
        for g in ghs:
            ax.plot(g.x, g.y, "k*", ms=10)
    fig.tight_layout()
    fig.savefig(args.out, dpi=130)
    plt.close(fig)
    js = ch.to_json()
    js.update(model=model.name, params=model.resolve(params), wall_time_s=wall,
              generalised_hopf=[{"x": g.x, "y": g.y, "omega": g.omega} for g in ghs])
    jpath = str(args.out).rsplit(".", 1)[0] + ".json"
    with open(jpath, "w") as f:
        json.dump(js, f)
    print(f"{len(ch.curves)} Hopf curves; wrote {args.out} and {jpath} ({wall:.2f} s)")
    return 0


def surface_main(argv: list[str] | None = None) -> int:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..models import get_model
    from .stability import stability_surface

    ap = argparse.ArgumentParser(prog="python -m codegen surface",
                                 description="stability surface in (v_b, Kc, T)")
    _common(ap)
    ap.add_argument("--v-b", nargs=2, type=float, default=(0.05, 1.5))
    ap.add_argument("--kc", nargs=2, type=float, default=(0.0, 3.0))
    ap.add_argument("--t", nargs=2, type=float, default=(0.0, 10.0))
    ap.add_argument("--branches", type=int, default=4)
    ap.add_argument("--out", default="surface.png")
    args = ap.parse_args(argv)
    model = get_model(args.model)
    params = parse_assignments(args.set, "--set")
    _check_writable(args.out)
    t0 = time.perf_counter()
    if extension_has_mms(model) and model.control_gain == "Kc":
        # the surface coloured by the sign of Re beta, with the criticality curve
        from pathlib import Path

        from .reproduce import _surface
        files: list[str] = []
        out = Path(args.out)
        frac = _surface(out.parent, files, model, 60, 400, name=out.stem,
                        bounds=(tuple(args.v_b), tuple(args.kc), tuple(args.t)))
        print(f"wrote {', '.join(files)} ({time.perf_counter() - t0:.2f} s); "
              f"{100 * frac:.1f}% of the surface is subcritical")
        return 0
    s = stability_surface(model, params, tuple(args.v_b), tuple(args.kc), tuple(args.t),
                          branches=args.branches)
    wall = time.perf_counter() - t0
    fig = plt.figure(figsize=(7, 5.5))
    ax = fig.add_subplot(projection="3d")
    V = np.repeat(s["v_b"][:, None], len(s["omega"]), axis=1)
    for k in range(args.branches):
        ax.plot_surface(V, s["Kc"][k], s["T"][k], alpha=0.6, linewidth=0, antialiased=True)
    ax.set_xlabel("v_b")
    ax.set_ylabel("Kc")
    ax.set_zlabel("T")
    ax.set_title(f"{model.name}: stability surface (Hopf)")
    fig.tight_layout()
    fig.savefig(args.out, dpi=130)
    plt.close(fig)
    print(f"wrote {args.out} ({wall:.2f} s)")
    return 0


def extension_has_mms(model) -> bool:
    """Whether the compiled model carries the MMS kernel (needs a closed-form equilibrium)."""
    from ..extension import extension_for_model
    return bool(extension_for_model(model.name).info(model.name)["has_mms"])


def _check_writable(path: str) -> None:
    import os
    d = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(d) or not os.access(d, os.W_OK):
        raise ValueError(f"--out: cannot write into {d}")
