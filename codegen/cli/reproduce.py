"""``python -m codegen reproduce``: the paper's analyses for P0, figures and report.md."""

from __future__ import annotations

import argparse
import os
import time

from ..paper.reproduce import check_out_dir, reproduce
from .common import parse_assignments

__all__ = ["main"]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m codegen reproduce",
                                 description="the paper's analyses for P0: figures and report.md")
    ap.add_argument("--quick", action="store_true", help="coarser grids (under 2 minutes)")
    ap.add_argument("--out", default="results", help="output folder (default results/)")
    ap.add_argument("--set", action="append", metavar="NAME=VALUE", help="change a parameter of P0")
    ap.add_argument("--quiet", action="store_true",
                    help="no progress bar (it is shown on stderr only when that is a terminal)")
    args = ap.parse_args(argv)
    params = parse_assignments(args.set, "--set")
    out = check_out_dir(args.out)
    t0 = time.perf_counter()
    path = reproduce(out, quick=args.quick, params=params, progress=not args.quiet)
    print(f"wrote {path} and figures in {os.path.dirname(os.path.abspath(path))} "
          f"({time.perf_counter() - t0:.1f} s)")
    return 0
