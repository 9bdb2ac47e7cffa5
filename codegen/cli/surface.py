"""``python -m codegen surface``: the stability surface in (v_b, Kc, T), coloured by criticality."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from ..analysis.charts import stability_surface
from ..outputs import atomic_path
from ..paper.surface import compute_surface, subcritical_fraction, write_surface
from .common import add_model_options, check_figure_file, has_mms, kept, model_from_args

__all__ = ["main"]


def main(argv: list[str] | None = None) -> int:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt


    ap = argparse.ArgumentParser(prog="python -m codegen surface",
                                 description="stability surface in (v_b, Kc, T)")
    add_model_options(ap)
    ap.add_argument("--v-b", nargs=2, type=float, default=(0.05, 1.5))
    ap.add_argument("--kc", nargs=2, type=float, default=(0.0, 3.0))
    ap.add_argument("--t", nargs=2, type=float, default=(0.0, 10.0))
    ap.add_argument("--branches", type=int, default=4)
    ap.add_argument("--n-vb", type=int, default=60, help="v_b samples (default 60)")
    ap.add_argument("--n-omega", type=int, default=400, help="frequency samples per v_b (default 400)")
    ap.add_argument("--out", default="surface.png")
    args = ap.parse_args(argv)
    for flag, n in (("--n-vb", args.n_vb), ("--n-omega", args.n_omega)):
        if n < 2:
            raise ValueError(f"{flag} must be >= 2, got {n}")
    check_figure_file(args.out, "--out")
    if not 1 <= args.branches <= 100:
        raise ValueError(f"--branches must be an integer in [1, 100], got {args.branches}")
    model, params = model_from_args(args)
    t0 = time.perf_counter()
    if has_mms(model) and model.control_gain == "Kc":
        # the surface coloured by the sign of Re beta, with the criticality curve
        files: list[str] = []
        out = Path(args.out)
        surf = compute_surface(model, args.n_vb, args.n_omega,
                               bounds=(tuple(args.v_b), tuple(args.kc), tuple(args.t)), params=params)
        write_surface(surf, out.parent, files, name=out.stem)
        for f in files:
            kept(f)
        frac = subcritical_fraction(surf)
        print(f"wrote {', '.join(files)} ({time.perf_counter() - t0:.2f} s); "
              f"{100 * frac:.1f}% of the surface is subcritical")
        return 0
    s = stability_surface(model, params, tuple(args.v_b), tuple(args.kc), tuple(args.t),
                          n_vb=args.n_vb, n_omega=args.n_omega, branches=args.branches)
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
    with atomic_path(args.out) as tmp:
        fig.savefig(tmp, dpi=130)
    plt.close(fig)
    kept(args.out)
    print(f"wrote {args.out} ({wall:.2f} s)")
    return 0
