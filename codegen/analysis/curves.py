"""Hopf curves in a parameter plane: pseudo-arclength continuation in C, and the closed forms.

``hopf_curves`` seeds from Hopf points on lines across the box and continues
each curve in C (``csrc/dde_hopf.c``); ``gain_delay_curves`` is the closed form
in the ``(Kc, T)`` plane and ``delay_switches`` the crossing delays for fixed
other parameters.

References
----------
E. L. Allgower, K. Georg, Introduction to Numerical Continuation Methods, SIAM 2003
(pseudo-arclength); K. L. Cooke, P. van den Driessche, Funkcialaj Ekvacioj 29 (1986) 77-90.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from ..build.extension import extension_for_model
from ..model import DDEModel
from ..models import as_model
from ..simulate.validate import check_int, check_memory, check_real, positive
from .charfun import (
    HopfCurve,
    HopfPoint,
    check_name,
    check_range,
    crossing_omegas,
    crossing_rate,
    default_axis,
    pq_coefficients,
    resolve_ranges,
)
from .hopf import check_engine, hopf_points

__all__ = ["delay_switches", "gain_delay_curves", "hopf_curves"]


def delay_switches(model: str | DDEModel, params: Mapping[str, float] | None = None,
                   T_max: float = 10.0) -> list[HopfPoint]:
    """Exact stability switches in the delay for fixed other parameters (one delay).

    The crossing frequencies are the positive roots ``w`` of the crossing
    polynomial (independent of the delay when ``P, Q`` are); the delays are
    ``T_k = (arg(-Q(iw)/P(iw)) + 2 pi k)/w`` with ``arg`` in ``[0, 2 pi)``; the
    direction is the sign of ``Re dlam/dT`` at each.
    """
    m = as_model(model)
    if len(m.delays) != 1:
        raise ValueError("delay_switches needs a model with one delay")
    T_name = m.delays[0]
    T_max = check_real(T_max, "T_max", 0.0, lo_open=True)
    vals = m.resolve(params, scope="equilibrium")
    ext = extension_for_model(m)
    p = np.ascontiguousarray(m.param_vector(vals), dtype=float)
    iT = m.param_names.index(T_name)
    P, Q = pq_coefficients(ext, m.name, p)
    out = []
    ws = crossing_omegas(P, Q)
    if sum(T_max * w / (2 * math.pi) + 1 for w in ws) > 10**6:
        raise ValueError(f"T_max={T_max:g} gives more than 10**6 delay switches; lower T_max")
    for w in ws:
        pv = np.polynomial.polynomial.polyval(1j * w, P)
        qv = np.polynomial.polynomial.polyval(1j * w, Q)
        base = float(np.mod(np.angle(-qv / pv), 2 * math.pi)) / w
        k = 0
        while base + 2 * math.pi * k / w <= T_max:
            T = base + 2 * math.pi * k / w
            k += 1
            if T <= 0:
                continue
            pk = p.copy()
            pk[iT] = T
            d = crossing_rate(ext, m.name, pk, w, iT)
            out.append(HopfPoint(T_name, T, float(w), "+" if d > 0 else "-", d, dict(vals, **{T_name: T})))
    return sorted(out, key=lambda h: h.value)


def gain_delay_curves(model: str | DDEModel, params: Mapping[str, float] | None = None,
                      omega: np.ndarray | None = None, branches: int = 10) -> list[HopfCurve]:
    """Closed-form Hopf curves in the ``(gain, delay)`` plane of a model with ``control_gain``.

    With ``D = P_0 + g R (1 - e^{-lam T})`` and ``W = -P_0(iw)/R(iw)``:
    ``g(w) = |W|^2 / (2 Re W)``, ``T_k(w) = ((2 atan2(Re W, Im W) mod 2 pi) + 2 pi k)/w``.
    One curve per ``k < branches``, sampled at ``omega`` (default 4000 points on
    (0, 6]); the parts with ``Re W <= 0`` (``g`` of the wrong sign) are kept as NaN gaps.
    """
    m = as_model(model)
    g = m.control_gain
    if g is None or len(m.delays) != 1:
        raise ValueError(f"model {m.name} has no control gain with closed-form (gain, delay) curves")
    check_int(branches, "branches", 1, 10**6)
    vals = m.resolve(params, scope="equilibrium")
    ext = extension_for_model(m)
    ig = m.param_names.index(g)
    p = np.ascontiguousarray(m.param_vector(vals), dtype=float)
    p[ig] = 0.0
    P0, _ = pq_coefficients(ext, m.name, p)
    p[ig] = 1.0
    _, Q1 = pq_coefficients(ext, m.name, p)
    R = -Q1
    w = np.linspace(6.0 / 4000, 6.0, 4000) if omega is None else np.asarray(omega, dtype=float)
    if w.ndim != 1 or np.any(~np.isfinite(w)) or np.any(w <= 0):
        raise ValueError("omega must be a 1-D array of positive frequencies")
    check_memory(5 * 8.0 * branches * w.size, "branches", "the curves")
    W = -np.polynomial.polynomial.polyval(1j * w, P0) / np.polynomial.polynomial.polyval(1j * w, R)
    with np.errstate(divide="ignore", invalid="ignore"):
        gain = np.abs(W) ** 2 / (2 * W.real)
    theta = np.mod(2 * np.arctan2(W.real, W.imag), 2 * math.pi)
    curves = []
    for k in range(branches):
        T = (theta + 2 * math.pi * k) / w
        gk = np.where(W.real > 0, gain, np.nan)
        curves.append(HopfCurve(g, m.delays[0], gk, T, w, f"closed form, branch k={k}"))
    return curves


def _near(curves: list[HopfCurve], x: float, y: float, w: float, Lx: float, Ly: float, tol: float) -> bool:
    """Whether the seed ``(x, y, w)`` lies on a traced curve: within ``tol`` (box-scaled) of one of
    its segments, at a matching frequency (two curves can cross, or pass close, at other frequencies)."""
    for c in curves:
        if len(c.x) < 1:
            continue
        px, py = (c.x - x) / Lx, (c.y - y) / Ly
        if len(px) == 1:
            d2, wn = px[0] ** 2 + py[0] ** 2, c.omega[0]
        else:
            ax, ay, bx, by = px[:-1], py[:-1], px[1:], py[1:]
            ex, ey = bx - ax, by - ay
            ll = ex * ex + ey * ey
            with np.errstate(invalid="ignore", divide="ignore"):
                s = np.clip(np.where(ll > 0, -(ax * ex + ay * ey) / ll, 0.0), 0.0, 1.0)
            dx, dy = ax + s * ex, ay + s * ey
            dd = dx * dx + dy * dy
            if not np.any(np.isfinite(dd)):
                continue
            k = int(np.nanargmin(dd))
            d2, wn = dd[k], c.omega[k] + s[k] * (c.omega[k + 1] - c.omega[k])
        if d2 < tol * tol and abs(wn - w) <= 1e-2 * max(abs(w), 1e-12):
            return True
    return False


def hopf_curves(model: str | DDEModel, params: Mapping[str, float] | None = None,
                x: tuple | str | None = None, y: tuple | str | None = None, *,
                lines: int = 5, h: float = 0.01, hmax: float = 0.03, tol: float = 1e-12,
                maxpts: int = 20000, engine: str = "compiled") -> list[HopfCurve]:
    """Hopf curves in the plane of two parameters, by pseudo-arclength continuation in C.

    Seeds are the Hopf points (:func:`hopf_points`) on ``lines`` lines of each
    direction across the box, its edges included; each seed not already on a
    traced curve is continued both ways until the curve leaves the box, closes,
    or its frequency reaches 0.  A branch that leaves and re-enters the box is
    found again from the seeds where it re-enters.  Curves lying wholly between
    two seed lines (small closed loops) can be missed; raise ``lines``.  A seed
    within ``3 hmax`` (box-scaled) of a traced curve at the same frequency is
    taken as lying on it, so of many close branches at one frequency (the
    stability lobes of a long-delay box) some can be missed, and a
    continuation step can land on a nearby branch; :func:`stability_chart`
    checks the curves against scans of every grid line and direct counts,
    retraces and adds what is missing (``analysis/chart_check.py``).

    Parameters
    ----------
    model : str or DDEModel
    params : mapping, optional
        The other parameters.
    x, y : (name, lo, hi), optional
        The plane and the box; a bare name takes the parameter's declared
        ``bounds``, ``None`` the model's ``default_plane`` (``Kc``, ``T`` for the
        friction oscillator; required otherwise).
    lines : int
        Seed lines per direction (>= 2), the box edges included.
    h, hmax : float
        First and largest arclength step in box-scaled units, ``0 < h <= hmax <= 0.25``.
    tol : float
        Corrector tolerance (box-scaled), ``0 < tol < 1e-3``.
    maxpts : int
        Points per traced direction, in ``[2, 10**7]``.
    engine : {"compiled", "python"}
        ``"compiled"``: seeding, deduplication and continuation in one C call
        (``dde_hopf_chart``); ``"python"``: the reference implementation (seeds
        by :func:`hopf_points` with ``engine="python"``, one C continuation per
        half curve).  Both give the same curves, point for point.

    Returns
    -------
    list of HopfCurve
        Points are Newton-accurate (``tol`` in box-scaled units); the end
        points on the box edge are interpolated.

    Raises
    ------
    ValueError
        Naming the argument: unknown parameters, bad ranges, non-finite or out-of-range
        ``h``, ``hmax``, ``tol``, ``lines``, ``maxpts``.
    """
    m = as_model(model)
    hmax = positive(hmax, "hmax")
    h = positive(h, "h")
    tol = positive(tol, "tol")
    if hmax > 0.25:
        raise ValueError(f"hmax must be <= 0.25 (box-scaled units), got {hmax!r}")
    if h > hmax:
        raise ValueError(f"h must be <= hmax={hmax!r}, got {h!r}")
    if tol >= 1e-3:
        raise ValueError(f"tol must be < 1e-3 (box-scaled units), got {tol!r}")
    check_real(h, "h", 1e-6, why="box-scaled units: the continuation's smallest step is 1e-7")
    check_real(hmax, "hmax", 1e-4, why="box-scaled units: finer steps need more than maxpts points per curve")
    if isinstance(maxpts, bool) or not isinstance(maxpts, (int, np.integer)) or not 2 <= maxpts <= 10**7:
        raise ValueError(f"maxpts must be an integer in [2, 10**7], got {maxpts!r}")
    x, y = default_axis(m, x, 0, "x"), default_axis(m, y, 1, "y")
    ix = check_name(m, x[0], "x")
    iy = check_name(m, y[0], "y")
    if ix == iy:
        raise ValueError(f"x and y must be different parameters, got {x[0]!r} twice")
    xlo, xhi = check_range(x[1], x[2], "x range")
    ylo, yhi = check_range(y[1], y[2], "y range")
    check_int(lines, "lines", 2, 10**4, "each line is scanned for Hopf points")
    check_engine(engine)
    if len(m.delays) != 1:
        engine = "python"  # the chart core is one-delay; seeds from the several-delay scan
    vals = resolve_ranges(m, params, {x[0]: (xlo, xhi), y[0]: (ylo, yhi)})
    ext = extension_for_model(m)
    if engine == "compiled":
        p = np.ascontiguousarray(m.param_vector(vals), dtype=float)
        r = ext.hopf_chart(m.name, p, ix, iy, (xlo, xhi, ylo, yhi), (float(h), min(1e-7, h), float(hmax)),
                           float(tol), 8, lines, 60, 1e-13, 3 * hmax, maxpts)
        if r["status"] != 0:
            raise RuntimeError(f"Hopf curves in ({x[0]}, {y[0]}): {r['message']}")
        W, X, Y = (np.frombuffer(r[k]).copy() for k in ("omega", "x", "y"))
        st = r["start"]
        return [HopfCurve(x[0], y[0], X[a:b], Y[a:b], W[a:b], msg)
                for a, b, msg in zip(st[:-1], st[1:], r["messages"])]
    Lx, Ly = xhi - xlo, yhi - ylo
    seeds: list[tuple[float, float, float]] = []
    for xv in np.linspace(xlo, xhi, lines):
        for hp in hopf_points(m, dict(vals, **{x[0]: xv}), y[0], (ylo, yhi), grid=60, engine="python"):
            seeds.append((xv, hp.value, hp.omega))
    for yv in np.linspace(ylo, yhi, lines):
        for hp in hopf_points(m, dict(vals, **{y[0]: yv}), x[0], (xlo, xhi), grid=60, engine="python"):
            seeds.append((hp.value, yv, hp.omega))
    curves: list[HopfCurve] = []
    base = np.ascontiguousarray(m.param_vector(vals), dtype=float)
    for xs, ys, ws in seeds:
        # a seed on a traced curve lies near one of its segments (end points on the box edge are
        # interpolated on a secant, up to a step away): within 3 hmax, at the same frequency
        if _near(curves, xs, ys, ws, Lx, Ly, 3 * hmax):
            continue
        p = base.copy()
        p[ix], p[iy] = xs, ys
        halves = []
        for direction in (1, -1):
            r = ext.hopf_continue(m.name, p, ix, iy, (xlo, xhi, ylo, yhi), ws, direction,
                                  (h, min(1e-7, h), hmax), tol, 8, int(maxpts))
            halves.append((np.frombuffer(r["omega"]), np.frombuffer(r["x"]), np.frombuffer(r["y"]),
                           r["message"]))
            if r["status"] == 1:  # closed: one direction is the whole curve
                break
        if len(halves) == 2:
            (w1, x1, y1, m1), (w2, x2, y2, m2) = halves
            wv = np.concatenate([w2[::-1], w1[1:]])
            xv = np.concatenate([x2[::-1], x1[1:]])
            yv = np.concatenate([y2[::-1], y1[1:]])
            msg = f"backward: {m2}; forward: {m1}"
        else:
            wv, xv, yv, msg = halves[0]
        curves.append(HopfCurve(x[0], y[0], xv.copy(), yv.copy(), wv.copy(), msg))
    return curves
