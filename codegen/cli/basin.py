"""``python -m codegen basin``: basin stability of the equilibrium at one point, or a map over a grid."""

from __future__ import annotations

import argparse
import math
import os
import time

import numpy as np

from ..outputs import atomic_path, dumps_json
from .common import add_model_options, check_output_file, model_from_args, parse_assignments

try:  # the record of finished outputs, reported when a command is interrupted
    from .common import kept
except ImportError:  # pragma: no cover - older command room
    def kept(path: str) -> None:
        """No record kept."""

__all__ = ["main"]


def _grid_axis(vals: list[str], flag: str, model) -> tuple[str, float, float, int]:
    try:
        name, lo, hi, n = vals[0], float(vals[1]), float(vals[2]), int(vals[3])
    except ValueError:
        raise ValueError(f"{flag} expects NAME LO HI N (numbers, N an integer), "
                         f"got {' '.join(vals)}") from None
    if name not in model.param_names:
        raise ValueError(f"{flag}: model {model.name} has no parameter {name!r}")
    if not lo < hi or n < 2:
        raise ValueError(f"{flag}: need LO < HI and N >= 2, got {lo} {hi} {n}")
    return name, lo, hi, n


def _check_figure(path: str) -> None:
    """``--out`` must be writable and a format Matplotlib writes (checked before any work)."""
    from matplotlib.backend_bases import FigureCanvasBase

    formats = sorted(FigureCanvasBase.get_supported_filetypes())
    ext = os.path.splitext(path)[1].lower().lstrip(".")
    if os.path.abspath(path) != os.path.abspath(os.devnull) and ext not in formats:
        raise ValueError(f"--out {path!r}: the extension must be a figure format ({', '.join(formats)})")
    check_output_file(path, "--out")


def _save(fig, path: str) -> None:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=130)
    kept(path)


def main(argv: list[str] | None = None) -> int:
    from ..sweep.basin import basin_map, basin_stability

    ap = argparse.ArgumentParser(prog="python -m codegen basin",
                                 description="basin stability: the fraction of random perturbations of "
                                             "the equilibrium that return to it (one point, or a map with "
                                             "--x --y)")
    add_model_options(ap)
    ap.add_argument("--samples", type=int, default=1000, help="perturbations per point (default 1000)")
    ap.add_argument("--amplitude", action="append", metavar="STATE=A",
                    help="half-width of the box per state (repeat; default x=1 and v=1 for the friction "
                         "oscillator, else 1 for every state); unnamed states start at the equilibrium")
    ap.add_argument("--history", choices=("constant", "smooth"), default="constant")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--t-max", type=float, default=3000.0, help="time limit per sample")
    ap.add_argument("--margin-rays", type=int, default=3, help="rays bisected for the margin")
    ap.add_argument("--x", nargs=4, metavar=("NAME", "LO", "HI", "N"), help="map: first axis")
    ap.add_argument("--y", nargs=4, metavar=("NAME", "LO", "HI", "N"), help="map: second axis")
    ap.add_argument("--workers", type=int, default=None, help="local threads (default: all cores)")
    ap.add_argument("--scheduler", default=None, metavar="ADDRESS", help="a Dask scheduler tcp://HOST:PORT")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--out", default=None, help="figure (PNG/PDF)")
    args = ap.parse_args(argv)
    if args.out is not None:
        _check_figure(args.out)
    if (args.x is None) != (args.y is None):
        raise ValueError("--x and --y go together (a map); give both or neither")
    if args.workers is not None and args.scheduler is not None:
        raise ValueError("--workers applies to local runs; with --scheduler the cluster's workers are used")
    model, params = model_from_args(args)
    amp = parse_assignments(args.amplitude, "--amplitude") or (
        {"x": 1.0, "v": 1.0} if {"x", "v"} <= set(model.states) else 1.0)
    kw = dict(samples=args.samples, amplitude=amp, history=args.history, seed=args.seed, t_max=args.t_max,
              margin_rays=args.margin_rays, workers=args.workers, scheduler=args.scheduler)
    t0 = time.perf_counter()
    if args.x is not None:
        x, y = _grid_axis(args.x, "--x", model), _grid_axis(args.y, "--y", model)
        ds = basin_map(model, params, x=x, y=y, progress=not args.json, **kw)
        if args.out:
            import matplotlib
            matplotlib.use("Agg")
            import matplotlib.pyplot as plt

            from ..paper.basin import draw_basin_map
            fig, ax = plt.subplots(figsize=(6.4, 4.8))
            fig.colorbar(draw_basin_map(ax, ds), ax=ax, label="basin fraction")
            fig.tight_layout()
            _save(fig, args.out)
            plt.close(fig)
        xn, yn = x[0], y[0]
        out = {"model": model.name, "x": xn, "y": yn, "x_values": ds[xn].values.tolist(),
               "y_values": ds[yn].values.tolist(),
               **{k: [[(None if isinstance(v, float) and math.isnan(v) else v) for v in row]
                      for row in ds[k].values.tolist()] for k in ds.data_vars},
               "wall_time_s": time.perf_counter() - t0}
        if args.json:
            print(dumps_json(out, indent=1))
        else:
            print(f"basin fraction of the equilibrium over {xn} x {yn} ({args.samples} samples per point):")
            for i, xv in enumerate(out["x_values"]):
                cells = ["unstable" if out["unstable"][i][j] else f"{out['fraction'][i][j]:.3f}"
                         for j in range(len(out["y_values"]))]
                print(f"  {xn} = {xv:.4g}: " + "  ".join(cells))
        return 0
    r = basin_stability(model, params, **kw)
    if args.out:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        moved = [k for k in range(model.n) if np.any(r.offsets[:, k])]
        i, j = (moved + [k for k in range(model.n) if k not in moved] + [0, 0])[:2]
        fig, ax = plt.subplots(figsize=(5.6, 4.8))
        for lab in r.fractions:
            k = r.labels == lab
            ax.plot(r.offsets[k, i], r.offsets[k, j], ".", ms=4, label=f"{lab} ({int(k.sum())})")
        ax.set_xlabel(f"{model.states[i]}(0) - {model.states[i]}*")
        ax.set_ylabel(f"{model.states[j]}(0) - {model.states[j]}*")
        ax.legend(fontsize=7)
        fig.tight_layout()
        _save(fig, args.out)
        plt.close(fig)
    out = {"model": model.name, **r.summary(), "wall_time_s": time.perf_counter() - t0}
    if args.json:
        print(dumps_json(out, indent=1))
    else:
        for lab, f in r.fractions.items():
            lo, hi = r.intervals[lab]
            print(f"{lab}: {r.count(lab)}/{r.samples} = {f:.4f} (95 % Wilson [{lo:.4f}, {hi:.4f}])")
        for a in r.attractors[1:]:
            print(f"  {a.label}: period {a.period:.6g}, peak-to-peak " +
                  ", ".join(f"{k} {v:.4g}" for k, v in a.ptp.items()))
        print(f"margin (Euclidean norm): {r.margin:.6g}" if r.margin is not None else
              f"margin: none found ({r.message})")
        if r.status != "ok":
            print(f"status {r.status}: {r.message}")
    return 1 if r.count("failed") else 0
