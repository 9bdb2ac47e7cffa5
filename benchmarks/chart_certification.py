"""Stability charts before and after certification, checked against an independent count.

For each chart: the Hopf curves, the labels of the propagated method
(``certify=False``) and of the certified one, and at every label the number of
zeros of the hand-written characteristic function in the right half-plane by
the argument principle (a half-disc, radius from a root bound), or, for the
flagship (whose ``D`` is long), the pseudospectral count.

    python benchmarks/chart_certification.py [--labels N] [--only NAME ...]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from test_chart_certified import (  # noqa: E402
    ZETA,
    _chatter,
    _root_bound,
    _velocity_feedback,
    zeros_right,
)

import codegen  # noqa: E402
from codegen.analysis.spectrum import count_unstable  # noqa: E402


def charts():
    two = codegen.get_model("two_delay_oscillator")
    z2 = two.resolve({})["zeta"]
    yield ("lobes (tau, w), regenerative", _chatter(), {}, ("tau", 1.0, 100.0), ("w", 0.0, 0.5),
           lambda lam, t, w: lam ** 2 + 2 * ZETA * lam + 1 + w * (1 - np.exp(-lam * t)),
           lambda t, w: (_root_bound(2 * ZETA, 1 + 2 * w), t))
    yield ("(tau1, tau2), two_delay_oscillator kp=0.3 kd=0.2", two, {"kp": 0.3, "kd": 0.2},
           ("tau1", 0.05, 10.0), ("tau2", 0.05, 10.0),
           lambda lam, a, b: (lam ** 2 + 2 * z2 * lam + 1 + 0.3 * np.exp(-lam * a)
                              + 0.2 * lam * np.exp(-lam * b)),
           lambda a, b: (_root_bound(2 * z2 + 0.2, 1.3), max(a, b)))
    yield ("(K, T), delayed velocity feedback", _velocity_feedback(), {}, ("K", 0.0, 1.5), ("T", 0.05, 12.0),
           lambda lam, K, T: lam ** 2 + 2 * ZETA * lam + 1 + K * lam * np.exp(-lam * T),
           lambda K, T: (_root_bound(2 * ZETA + K, 1.0), T))
    yield ("(Kc, T), friction_lugre v_b=0.4", codegen.get_model("friction_lugre"), {"v_b": 0.4},
           ("Kc", 0.0, 3.0), ("T", 0.05, 10.0), None, None)


def truth(m, vals, X, Y, D, bound, xv, yv):
    if D is None:
        return int(count_unstable(m, dict(vals, **{X[0]: xv, Y[0]: yv})))
    R, tau = bound(xv, yv)
    return zeros_right(lambda lam: D(lam, xv, yv), R, tau)  # noqa: B023 (called at once)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--labels", type=int, default=20)
    ap.add_argument("--only", nargs="*", default=None, help="substrings of the chart names to run")
    args = ap.parse_args(argv)
    for name, m, vals, X, Y, D, bound in charts():
        if args.only and not any(s in name for s in args.only):
            continue
        print(f"== {name}, {args.labels}x{args.labels} labels")
        ref = None
        for certify in (False, True):
            t0 = time.perf_counter()
            ch = codegen.stability_chart(m, vals, X, Y, labels=args.labels, certify=certify)
            wall = time.perf_counter() - t0
            if ref is None:
                ref = np.array([[truth(m, vals, X, Y, D, bound, xv, yv) for xv in ch.gx] for yv in ch.gy])
            bad = int(np.sum(ch.unstable != ref))
            line = (f"  certify={certify!s:5}: {len(ch.curves):3d} curves, {bad:3d} of {ref.size} labels "
                    f"differ from the {'argument principle' if D is not None else 'pseudospectral count'}, "
                    f"labels {sorted(set(np.unique(ch.unstable).astype(int).tolist()))}, {wall:.1f} s")
            print(line)
            if ch.certificate is not None:
                c = ch.certificate
                print(f"    certificate: certified={c.certified}, counts={c.counts}, regions={c.regions}, "
                      f"lines scanned={c.lines_scanned}, edges checked={c.edges_checked}, curves traced="
                      f"{c.curves_traced}, added={c.curves_added}, dropped={c.curves_dropped}, "
                      f"retraced={len(c.repairs)}, disagreements found={c.disagreements_found}, "
                      f"left={c.disagreements_left}, unresolved={c.unresolved}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
