"""Spot checks of a danger-zone chart by direct simulation.

A :class:`~codegen.analysis.orbits.danger.DangerChart` labels each grid point
``"equilibrium"``, ``"bistable"`` or ``"unstable"``.  :func:`verify_danger`
picks a few grid points inside each region, as far as the grid allows from the
Hopf and fold curves and from the other regions, and simulates the model there
from the equilibrium plus a small and several large offsets of the first state
(constant past).  Each run ends as ``"decays"`` (back to the equilibrium),
``"decaying"`` (capped by ``t_max`` below its offset but falling geometrically:
a slow focus near a Hopf curve, counted as a decay), ``"cycle"`` (peak-to-peak
and period of the first state stable over windows, checked twice),
``"unsettled"`` (neither within ``t_max``), ``"elsewhere"`` (at rest away from
the equilibrium) or ``"failed"`` (the integration failed, or the point could
not be set up: the message is kept).  The label is then
checked against the outcomes:

* ``"unstable"``: the small perturbation must not decay;
* ``"bistable"``: the small perturbation decays and some large one reaches a cycle;
* ``"equilibrium"``: every perturbation decays.  A cycle found there is a
  *false safe*, the worst disagreement a danger chart can have.

Each run is one compiled call (:func:`codegen.simulate.settle.settle`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field

import numpy as np

from ...models import as_model as _as_model
from ...simulate.equilibrium import equilibrium
from ...simulate.integrate import METHODS, parse_atol
from ...simulate.validate import check_sequence
from .select import boundary_distance, edge_mask, farthest_points
from .verify_runs import RunCheck, run_check

__all__ = ["DangerVerification", "PointCheck", "RunCheck", "verify_danger"]

_NAMES = {0: "equilibrium", 1: "bistable", 2: "unstable"}


@dataclass
class PointCheck:
    """The runs at one grid point and whether they agree with its label."""

    label: str
    x: float
    y: float
    index: tuple[int, int]     # (row j in gy, column i in gx)
    margin: float              # distance to the nearest curve or other region, in box units
    edge: bool = False         # an edge point: just beyond a boundary of the equilibrium region
    verdict: str = "inconclusive"   # agree | disagree | inconclusive
    reason: str = ""
    false_safe: bool = False
    equilibrium: list[float] = field(default_factory=list)
    runs: list[RunCheck] = field(default_factory=list)


@dataclass
class DangerVerification:
    """The outcome of :func:`verify_danger`: the checked points and the settings used."""

    x_name: str
    y_name: str
    points: list[PointCheck]
    settings: dict
    wall_time_s: float = 0.0

    @property
    def summary(self) -> dict[str, dict[str, int]]:
        """Per region: points ``checked`` and how many ``agree``, ``disagree``, are ``inconclusive``."""
        out = {}
        groups = [(name, [p for p in self.points if p.label == name and not p.edge])
                  for name in _NAMES.values()]
        edge = [p for p in self.points if p.edge]
        for name, pts in groups + ([("equilibrium (edge)", edge)] if edge else []):
            out[name] = {"checked": len(pts), **{v: sum(p.verdict == v for p in pts)
                                                 for v in ("agree", "disagree", "inconclusive")}}
        return out

    @property
    def disagreements(self) -> list[PointCheck]:
        return [p for p in self.points if p.verdict == "disagree"]

    @property
    def false_safe(self) -> list[PointCheck]:
        return [p for p in self.points if p.false_safe]

    @property
    def ok(self) -> bool:
        """True when no checked point disagrees with its label."""
        return not self.disagreements

    def to_json(self) -> dict:
        def clean(v):
            if isinstance(v, float):
                return v if math.isfinite(v) else None
            if isinstance(v, dict):
                return {k: clean(w) for k, w in v.items()}
            if isinstance(v, (list, tuple)):
                return [clean(w) for w in v]
            return v
        return clean({"x": self.x_name, "y": self.y_name, "summary": self.summary, "ok": self.ok,
                      "false_safe": len(self.false_safe), "settings": self.settings,
                      "wall_time_s": self.wall_time_s, "points": [asdict(p) for p in self.points]})

    def lines(self) -> list[str]:
        """A plain-text report: agreement per region, then every disagreement and inconclusive point."""
        out = []
        for name, s in self.summary.items():
            extra = "".join(f", {s[v]} {v}" for v in ("disagree", "inconclusive") if s[v])
            out.append(f"  {name}: {s['agree']}/{s['checked']} agree{extra}" if s["checked"] else
                       f"  {name}: no grid point with this label")
        for p in self.points:
            if p.verdict == "agree":
                continue
            tag = "FALSE SAFE" if p.false_safe else p.verdict.upper()
            out.append(f"  {tag} at {self.x_name} = {p.x:.6g}, {self.y_name} = {p.y:.6g} (label {p.label}, "
                       f"margin {p.margin:.3f}): {p.reason}")
            for r in p.runs:
                got = r.outcome + (f" (ptp {r.ptp:.4g}, period {r.period:.4g})" if r.outcome == "cycle" else
                                   f" (ptp {r.ptp:.3g} at t = {r.t_used:g})" if r.outcome == "unsettled" else
                                   f" ({r.message})" if r.message else "")
                out.append(f"      {r.kind} {r.amplitude:+.4g} -> {got}")
        return out


def _positive(v, name: str) -> float:
    try:
        f = float(v)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a positive number, got {v!r}") from None
    if not math.isfinite(f) or f <= 0:
        raise ValueError(f"{name} must be a positive number, got {v!r}")
    return f


def _count(n, name: str, low: int) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < low:
        raise ValueError(f"{name} must be an integer >= {low}, got {n!r}")
    return int(n)


def _periods(chart) -> list[float]:
    ps = [2 * np.pi / w for c in chart.hopf_curves for w in np.asarray(c.omega, float)
          if np.isfinite(w) and w > 0]
    ps += [p for f in chart.fold_curves for p in np.asarray(getattr(f, "period", []), float)
           if np.isfinite(p) and p > 0]
    return ps


def _fold_amplitude(chart, xn: float, yn: float, span) -> float:
    """Peak-to-peak of the first state at the fold point nearest to (xn, yn) (box units); NaN if none."""
    best, amp = np.inf, math.nan
    for f in chart.fold_curves:
        a = np.asarray(getattr(f, "peak_to_peak", []), float)
        if len(a) != len(f.x):
            continue
        d = np.hypot((np.asarray(f.x, float) - span[0]) / span[1] - xn,
                     (np.asarray(f.y, float) - span[2]) / span[3] - yn)
        d[~np.isfinite(d) | ~(a > 0)] = np.inf     # NaN or zero amplitude (the generalised Hopf end)
        if len(d) and d.min() < best:
            best, amp = float(d.min()), float(a[np.argmin(d)])
    return amp


def _judge(p: PointCheck, a_small: float) -> None:
    # a slow decay is a decay; the run keeps its own outcome for the report
    small, *large = ("decays" if r.outcome == "decaying" else r.outcome for r in p.runs)
    if p.label == "unstable":
        grows = small == "unsettled" and p.runs[0].ptp > 2 * abs(a_small)
        if small == "cycle" or grows:
            p.verdict, p.reason = "agree", f"the small perturbation does not decay ({small})"
        elif small == "decays":
            p.verdict, p.reason = "disagree", "the small perturbation decays: the equilibrium looks stable"
        else:
            p.reason = f"the small perturbation ended {small}"
    elif p.label == "bistable":
        if small == "decays" and "cycle" in large:
            p.verdict, p.reason = "agree", "the small perturbation decays and a large one reaches a cycle"
        elif small == "cycle":
            p.verdict, p.reason = "disagree", "the small perturbation reaches a cycle"
        elif small == "decays" and all(o == "decays" for o in large):
            p.verdict, p.reason = "disagree", "every perturbation decays: no stable cycle found"
        else:
            p.reason = f"small perturbation {small}, large ones: {', '.join(large)}"
    else:
        outs = [small] + large
        if "cycle" in outs:
            p.verdict, p.false_safe = "disagree", True
            p.reason = "a stable cycle coexists with the equilibrium (false safe)"
        elif all(o == "decays" for o in outs):
            p.verdict, p.reason = "agree", "every perturbation decays"
        else:
            p.reason = f"outcomes: {', '.join(outs)}"


def verify_danger(model, chart, n: int = 3, *, edge: int | None = None, seed: int = 0,
                  at: Sequence[tuple[float, float]] = (),
                  small: float = 1e-3, large: Sequence[float] = (0.5, 1.0, 2.0),
                  amplitudes: Sequence[float] = (0.1, 0.3, 1.0, 3.0), t_max: float | None = None,
                  window: float | None = None, tol: float = 1e-3, decay: float = 1e-3,
                  rtol: float = 1e-6, atol=None, method: str = "auto") -> DangerVerification:
    """Check the labels of a danger-zone chart by simulation at a few points per region.

    Parameters
    ----------
    model : str or DDEModel
        The chart's model.
    chart : DangerChart
        From :func:`~codegen.analysis.orbits.danger.danger_zone`.
    n : int
        Points per region (>= 1), chosen by greedy farthest-point sampling among
        the region's grid points: each maximises its distance (box units) to
        the Hopf and fold curves, to grid points of the other regions and to
        the points already chosen.
    edge : int, optional
        Further points of the ``"equilibrium"`` region in the band 0.5 to 1.5
        grid steps beyond its boundary (:func:`~codegen.analysis.orbits.select.edge_mask`),
        spread the same way: where a danger zone drawn too small or a missing
        fold curve would hide a false safe.  Default ``n``; 0 for none.
    seed : int
        Seeds the signs and the +-20 % jitter of the perturbation amplitudes
        (per point, so a point's runs do not depend on the others).
    at : sequence of (x, y)
        Extra points to check, each snapped to the nearest grid point.
    small : float
        Small perturbation, relative to the amplitude scale ``A`` (the median
        fold-orbit peak-to-peak of the first state, else ``max(|x*|, 1)``).
    large : sequence of float
        Large perturbations, relative to the peak-to-peak of the nearest
        fold orbit (used when the chart has fold curves).
    amplitudes : sequence of float
        Further large perturbations, relative to ``A`` (geometric by default).
    t_max, window : float, optional
        Time per run and window length; default ``1000 P`` and ``5 P`` with
        ``P`` the longest period on the chart's Hopf and fold curves (else ``2 pi``).
    tol : float
        Relative change of peak-to-peak between windows that counts as settled.
    decay : float
        A run decays when the peak-to-peak of two successive windows is at most
        ``decay`` times its initial offset and it ends at the equilibrium.
    rtol, atol, method
        Integrator settings (see :func:`codegen.integrate`).

    Returns
    -------
    DangerVerification
        ``points`` (each with its label, runs, ``verdict`` and ``reason``),
        ``summary`` per region, ``disagreements``, ``false_safe``, ``settings``.

    Raises
    ------
    ValueError
        For a bad ``n``, ``seed``, amplitude, tolerance or time, or a point of
        ``at`` outside the chart's box.
    """
    t0 = time.perf_counter()
    m = _as_model(model)
    n = _count(n, "n", 1)
    edge = n if edge is None else _count(edge, "edge", 0)
    seed = _count(seed, "seed", 0)
    small = _positive(small, "small")
    large = [_positive(v, "large") for v in check_sequence(large, "large")]
    amplitudes = [_positive(v, "amplitudes") for v in check_sequence(amplitudes, "amplitudes")]
    at = check_sequence(at, "at")
    if not amplitudes:
        raise ValueError("amplitudes must hold at least one large perturbation")
    tol, decay, rtol = _positive(tol, "tol"), _positive(decay, "decay"), _positive(rtol, "rtol")
    if decay >= 1:
        raise ValueError(f"decay must be below 1, got {decay!r}")
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    try:
        parse_atol(atol, m.n)           # a bad atol is refused here, not in every run
    except (TypeError, ValueError) as exc:
        raise ValueError(f"atol: {exc}") from None
    missing = [a for a in ("x_name", "y_name", "params", "gx", "gy", "regions", "hopf_curves", "fold_curves")
               if not hasattr(chart, a)]
    if missing:
        raise ValueError(f"chart must be a DangerChart (danger_zone), missing {', '.join(missing)}")
    gx, gy = np.asarray(chart.gx, float), np.asarray(chart.gy, float)
    reg = np.asarray(chart.regions)
    if reg.shape != (len(gy), len(gx)) or len(gx) < 2 or len(gy) < 2:
        raise ValueError("chart: regions must have shape (len(gy), len(gx)), at least 2 x 2")
    periods = _periods(chart)
    p_ref = max(periods) if periods else 2 * np.pi
    t_max = 1000 * p_ref if t_max is None else _positive(t_max, "t_max")
    window = 5 * p_ref if window is None else _positive(window, "window")
    if window > t_max / 2:
        raise ValueError(f"window must be at most t_max / 2, got window = {window!r}, t_max = {t_max!r}")
    span = (gx[0], gx[-1] - gx[0], gy[0], gy[-1] - gy[0])
    folds = [f for f in chart.fold_curves if len(getattr(f, "peak_to_peak", [])) == len(f.x)]
    fold_ptp = [a for f in folds for a in np.asarray(f.peak_to_peak, float) if np.isfinite(a) and a > 0]

    margin = boundary_distance(chart)
    picks = []                       # (j, i, edge point?) with the label of the chart
    for code in _NAMES:
        picks += [(j, i, False) for j, i in farthest_points(margin, reg == code, n)]
    if edge:
        band = edge_mask(margin, reg == 0)
        for j, i, _ in picks:
            band[j, i] = False
        picks += [(j, i, True) for j, i in farthest_points(margin, band, edge, spread=True)]
    try:
        at_pts = np.asarray(at if len(at) else np.zeros((0, 2)), dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"at must be a sequence of (x, y) points, got {at!r}") from None
    if at_pts.ndim != 2 or at_pts.shape[1] != 2:
        raise ValueError(f"at must be a sequence of (x, y) points, got {at!r}")
    for xa, ya in at_pts:
        if not (np.isfinite(xa) and np.isfinite(ya) and gx.min() <= xa <= gx.max()
                and gy.min() <= ya <= gy.max()):
            raise ValueError(f"at: point ({xa:g}, {ya:g}) is outside the chart's box")
        j, i = int(np.argmin(abs(gy - ya))), int(np.argmin(abs(gx - xa)))
        if all((j, i) != (pj, pi) for pj, pi, _ in picks):
            picks.append((j, i, False))
    opt = dict(t_max=t_max, window=window, tol=tol, decay=decay, rtol=rtol, atol=atol, method=method,
               dt_eval=min(p_ref / 200, window / 200))
    points = []
    for j, i, is_edge in picks:
        p = PointCheck(_NAMES[int(reg[j, i])], float(gx[i]), float(gy[j]), (j, i), float(margin[j, i]),
                       is_edge)
        points.append(p)
        try:
            vals = m.resolve(dict(chart.params, **{chart.x_name: p.x, chart.y_name: p.y}))
            ueq = np.asarray(equilibrium(m, vals), float)
        except Exception as exc:        # one point that cannot be set up never ends the check
            p.reason = f"no equilibrium to start from: {type(exc).__name__}: {exc}"
            continue
        p.equilibrium = [float(v) for v in ueq]
        scale = float(np.median(fold_ptp)) if fold_ptp else max(abs(float(ueq[0])), 1.0)
        near = _fold_amplitude(chart, (p.x - span[0]) / span[1], (p.y - span[2]) / span[3], span)
        amps = [small * scale]
        if p.label != "unstable":
            big = sorted({f * near for f in large if np.isfinite(near) and near > 0}
                         | {f * scale for f in amplitudes})
            amps += [a for k, a in enumerate(big) if k == 0 or a > 1.1 * big[k - 1]]
        rng = np.random.default_rng([seed, j, i])
        for k, a in enumerate(amps):
            a = float(a * (1 + 0.2 * rng.uniform(-1, 1)) * rng.choice((-1.0, 1.0)))
            u0 = ueq.copy()
            u0[0] += a
            p.runs.append(run_check(m, vals, u0, ueq, a, "small" if k == 0 else "large", opt))
        _judge(p, p.runs[0].amplitude)
    settings = {"n": n, "edge": edge, "seed": seed, "t_max": t_max, "window": window, "tol": tol,
                "decay": decay,
                "rtol": rtol, "atol": atol if atol is None or np.isscalar(atol) else list(np.ravel(atol)),
                "method": method, "dt_eval": opt["dt_eval"], "small": small, "large": list(large),
                "amplitudes": list(amplitudes), "perturbed_state": m.states[0], "past": "constant"}
    return DangerVerification(chart.x_name, chart.y_name, points, settings, time.perf_counter() - t0)
