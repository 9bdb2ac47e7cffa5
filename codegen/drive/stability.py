"""Linear stability of the equilibrium: Hopf points, Hopf curves, charts, the stability surface.

Everything here evaluates the exact characteristic function through the
emitted coefficient kernels (``char_coef``, ``char_eval``) and the C root
finder / continuation (``csrc/dde_hopf.c``); no SymPy on these paths.

References
----------
K. L. Cooke, P. van den Driessche, Funkcialaj Ekvacioj 29 (1986) 77-90
(crossing polynomial, stability switches); E. L. Allgower, K. Georg,
Introduction to Numerical Continuation Methods, SIAM 2003 (pseudo-arclength).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..extension import extension_for_model
from ..model import DDEModel
from .integrate import _as_model

__all__ = [
    "HopfCurve",
    "HopfPoint",
    "StabilityChart",
    "delay_switches",
    "gain_delay_curves",
    "hopf_curves",
    "hopf_points",
    "stability_chart",
    "stability_surface",
]


@dataclass(frozen=True)
class HopfPoint:
    """A pair of characteristic roots ``±i omega`` at ``param = value``.

    ``crossing`` is ``"+"`` when the pair moves into the right half-plane as
    the parameter increases (``Re dlam/dparam > 0``), ``"-"`` otherwise.
    """

    param: str
    value: float
    omega: float
    crossing: str
    re_dlam: float
    params: dict = field(repr=False, compare=False, default_factory=dict)


@dataclass
class HopfCurve:
    """A Hopf curve in a parameter plane: points ``(x, y)`` with frequency ``omega``."""

    x_name: str
    y_name: str
    x: np.ndarray
    y: np.ndarray
    omega: np.ndarray
    message: str


# -- helpers ------------------------------------------------------------------

def _check_name(model: DDEModel, name: str, argname: str) -> int:
    if not isinstance(name, str) or name not in model.param_names:
        raise ValueError(f"{argname}: model {model.name} has no parameter {name!r}; "
                         f"it has {', '.join(model.param_names)}")
    return model.param_names.index(name)


def _check_range(lo: float, hi: float, argname: str) -> tuple[float, float]:
    try:
        lo, hi = float(lo), float(hi)
    except (TypeError, ValueError):
        raise ValueError(f"{argname} must be two numbers (lo, hi)") from None
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise ValueError(f"{argname} must be finite, got ({lo}, {hi})")
    if not hi > lo:
        raise ValueError(f"{argname} must have hi > lo (an empty or inverted range), got ({lo}, {hi})")
    return lo, hi


def _base(model: DDEModel, params: Mapping[str, float] | None, varied: dict[str, tuple[float, float]]):
    """Resolve parameters; check both ends of every varied range are valid."""
    vals = model.resolve(params, scope="equilibrium")
    for name, (lo, hi) in varied.items():
        for v in (lo, hi):
            try:
                model.resolve(dict(vals, **{name: v}), scope="equilibrium")
            except ValueError as exc:
                raise ValueError(f"range of {name} leaves the valid parameters: {exc}") from None
    return vals


def _pq(ext, name: str, p: np.ndarray):
    """Coefficients (ascending in lam) of P and Q for D = P + Q e^{-lam T} (one delay)."""
    nt, deg, powers, coef = ext.char_coef(name, p)
    c = np.frombuffer(coef, dtype=float).reshape(nt, deg + 1)
    if nt == 1:
        return c[0], np.zeros(deg + 1)
    if nt != 2 or tuple(powers) != (0, 1):
        raise ValueError(f"model {name}: D is not of the form P + Q exp(-lam T); "
                         "single-delay formulas do not apply")
    return c[0], c[1]


def _at_i_omega(c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Real and imaginary parts of sum c_j (i w)^j as polynomials in w (ascending)."""
    re = np.zeros_like(c)
    im = np.zeros_like(c)
    for j, cj in enumerate(c):
        r = j % 4
        if r == 0:
            re[j] = cj
        elif r == 1:
            im[j] = cj
        elif r == 2:
            re[j] = -cj
        else:
            im[j] = -cj
    return re, im


def _crossing_omegas(P: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """Positive roots of |P(i w)|^2 - |Q(i w)|^2, sorted."""
    Pr, Pi = _at_i_omega(P)
    Qr, Qi = _at_i_omega(Q)
    mul = np.polynomial.polynomial.polymul
    F = np.polynomial.polynomial.polysub(np.polynomial.polynomial.polyadd(mul(Pr, Pr), mul(Pi, Pi)),
                                         np.polynomial.polynomial.polyadd(mul(Qr, Qr), mul(Qi, Qi)))
    F = np.trim_zeros(F, "b")
    if len(F) < 2:
        return np.zeros(0)
    roots = np.polynomial.polynomial.polyroots(F)
    scale = np.abs(roots).max(initial=1.0)
    w = roots.real[(np.abs(roots.imag) <= 1e-7 * max(1.0, scale)) & (roots.real > 1e-10)]
    return np.unique(np.round(w, 12))


def _phase(P: np.ndarray, Q: np.ndarray, w: float, T: float) -> float:
    """angle(-P/Q e^{i w T}): zero exactly at a Hopf point on this crossing frequency."""
    lam = 1j * w
    pv = np.polynomial.polynomial.polyval(lam, P)
    qv = np.polynomial.polynomial.polyval(lam, Q)
    return float(np.angle(-pv / qv * np.exp(1j * w * T)))


def _direction(ext, name: str, p: np.ndarray, omega: float, ivary: int) -> float:
    _, Dl, Dp = ext.char_eval(name, p, 1j * omega, True)
    return float((-Dp[ivary] / Dl).real)


# -- Hopf points along one parameter -----------------------------------------

def hopf_points(model: str | DDEModel, params: Mapping[str, float] | None = None,
                vary: str = "v_b", bounds: Sequence[float] = (0.05, 3.0), *,
                grid: int = 400, tol: float = 1e-13) -> list[HopfPoint]:
    """All Hopf points of the equilibrium as ``vary`` runs over ``bounds``.

    Method (single delay, ``D = P + Q e^{-lam T}``): on a grid of the
    parameter, the crossing frequencies ``w_i`` are the positive roots of the
    crossing polynomial ``|P(iw)|^2 - |Q(iw)|^2``; along each branch ``w_i(q)``
    the phase ``psi_i(q) = angle(-P/Q e^{i w T})`` vanishes exactly at the Hopf
    points.  Where ``Q = 0`` (no delayed feedback, e.g. ``Kc = 0``) the branches
    are the roots of ``P`` in the upper half-plane and ``psi_i`` their real
    parts.  Sign changes of ``psi_i`` that are not ``±pi`` wraps bracket them,
    and Newton on ``D(i w; q) = 0`` (in C) locates each to ``tol``.

    Guarantee: a grid interval is bisected (up to 12 times) until along every
    branch ``|psi|`` changes by less than ``pi/4`` and the number of branches is
    the same at both ends; every transversal zero of ``psi_i`` is then
    bracketed.  Points missed are those where two branches are born at a
    tangency of the crossing polynomial exactly at a Hopf point (a
    codimension-two degeneracy).

    Parameters
    ----------
    model : str or DDEModel
    params : mapping, optional
        The other parameters (defaults otherwise).
    vary : str
        The parameter to vary.
    bounds : (lo, hi)
    grid : int
        Initial number of grid points (>= 8).

    Returns
    -------
    list of HopfPoint
        Sorted by ``value``.
    """
    m = _as_model(model)
    iv = _check_name(m, vary, "vary")
    lo, hi = _check_range(*bounds, argname="bounds")
    if not isinstance(grid, int) or grid < 8:
        raise ValueError(f"grid must be an integer >= 8, got {grid!r}")
    if len(m.delays) != 1:
        raise ValueError("hopf_points needs a model with one delay")
    vals = _base(m, params, {vary: (lo, hi)})
    ext = extension_for_model(m.name)
    p0 = np.ascontiguousarray(m.param_vector(vals), dtype=float)
    iT = m.param_names.index(m.delays[0])

    def sample(q: float):
        p = p0.copy()
        p[iv] = q
        P, Q = _pq(ext, m.name, p)
        if not (np.all(np.isfinite(P)) and np.all(np.isfinite(Q))):
            return "nonfinite", np.zeros(0), np.zeros(0)
        if not np.any(Q):
            # no delayed term (e.g. Kc = 0): an ODE; branches are the roots of P in
            # the upper half-plane and their real parts vanish at the Hopf points
            r = np.polynomial.polynomial.polyroots(np.trim_zeros(P, "b"))
            r = r[r.imag > 1e-12]
            r = r[np.argsort(r.imag)]
            return "ode", r.imag, r.real
        ws = _crossing_omegas(P, Q)
        with np.errstate(divide="ignore", invalid="ignore"):
            ph = np.array([_phase(P, Q, w, p[iT]) for w in ws])
        return "dde", ws, ph

    found: list[tuple[float, float]] = []

    def scan(qa, sa, qb, sb, depth):
        (ma, wa, pa), (mb, wb, pb) = sa, sb
        ok = ma == mb and len(wa) == len(wb) and np.all(np.isfinite(pa)) and np.all(
            np.isfinite(pb)) and (len(wa) == 0 or np.all(
            (np.abs(pa - pb) < math.pi / 4) | (np.abs(np.abs(pa - pb) - 2 * math.pi) < math.pi / 4)))
        if not ok and depth < 12:
            qm = 0.5 * (qa + qb)
            sm = sample(qm)
            scan(qa, sa, qm, sm, depth + 1)
            scan(qm, sm, qb, sb, depth + 1)
            return
        for i in range(min(len(wa), len(wb))):
            if pa[i] == 0.0:
                found.append((qa, wa[i]))
            elif pa[i] * pb[i] < 0 and abs(pa[i] - pb[i]) < math.pi:
                s = pa[i] / (pa[i] - pb[i])
                found.append((qa + s * (qb - qa), wa[i] + s * (wb[i] - wa[i])))

    qs = np.linspace(lo, hi, grid)
    samples = [sample(q) for q in qs]
    for k in range(grid - 1):
        scan(qs[k], samples[k], qs[k + 1], samples[k + 1], 0)
    _, wb, pb = samples[-1]
    for i in range(len(wb)):
        if pb[i] == 0.0:
            found.append((hi, wb[i]))

    out: list[HopfPoint] = []
    for q, w in found:
        p = p0.copy()
        p[iv] = q
        r = ext.hopf_newton(m.name, p, iv, w, tol, 60)
        if r["status"] != 0 or not (lo - 1e-9 * max(1, abs(lo)) <= r["value"] <= hi + 1e-9 * max(1, abs(hi))):
            continue
        q, w = r["value"], r["omega"]
        if any(abs(h.value - q) <= 1e-9 * max(1, abs(q)) and abs(h.omega - w) <= 1e-9 * max(1, w)
               for h in out):
            continue
        p[iv] = q
        d = _direction(ext, m.name, p, w, iv)
        out.append(HopfPoint(vary, q, w, "+" if d > 0 else "-", d, dict(vals, **{vary: q})))
    return sorted(out, key=lambda h: (h.value, h.omega))


# -- closed forms ---------------------------------------------------------------

def delay_switches(model: str | DDEModel, params: Mapping[str, float] | None = None,
                   T_max: float = 10.0) -> list[HopfPoint]:
    """Exact stability switches in the delay for fixed other parameters (one delay).

    The crossing frequencies are the positive roots ``w`` of the crossing
    polynomial (independent of the delay when ``P, Q`` are); the delays are
    ``T_k = (arg(-Q(iw)/P(iw)) + 2 pi k)/w`` with ``arg`` in ``[0, 2 pi)``; the
    direction is the sign of ``Re dlam/dT`` at each.
    """
    m = _as_model(model)
    if len(m.delays) != 1:
        raise ValueError("delay_switches needs a model with one delay")
    T_name = m.delays[0]
    T_max = float(T_max)
    if not (math.isfinite(T_max) and T_max > 0):
        raise ValueError(f"T_max must be > 0, got {T_max}")
    vals = m.resolve(params, scope="equilibrium")
    ext = extension_for_model(m.name)
    p = np.ascontiguousarray(m.param_vector(vals), dtype=float)
    iT = m.param_names.index(T_name)
    P, Q = _pq(ext, m.name, p)
    out = []
    for w in _crossing_omegas(P, Q):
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
            d = _direction(ext, m.name, pk, w, iT)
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
    m = _as_model(model)
    g = m.control_gain
    if g is None or len(m.delays) != 1:
        raise ValueError(f"model {m.name} has no control gain with closed-form (gain, delay) curves")
    if not isinstance(branches, int) or branches < 1:
        raise ValueError(f"branches must be a positive integer, got {branches!r}")
    vals = m.resolve(params, scope="equilibrium")
    ext = extension_for_model(m.name)
    ig = m.param_names.index(g)
    p = np.ascontiguousarray(m.param_vector(vals), dtype=float)
    p[ig] = 0.0
    P0, _ = _pq(ext, m.name, p)
    p[ig] = 1.0
    _, Q1 = _pq(ext, m.name, p)
    R = -Q1
    w = np.linspace(6.0 / 4000, 6.0, 4000) if omega is None else np.asarray(omega, dtype=float)
    if w.ndim != 1 or np.any(~np.isfinite(w)) or np.any(w <= 0):
        raise ValueError("omega must be a 1-D array of positive frequencies")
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


# -- continuation -----------------------------------------------------------------

def _near(curves: list[HopfCurve], x: float, y: float, Lx: float, Ly: float, tol: float) -> bool:
    for c in curves:
        dx = (c.x - x) / Lx
        dy = (c.y - y) / Ly
        if len(dx) and np.nanmin(dx * dx + dy * dy) < tol * tol:
            return True
    return False


def hopf_curves(model: str | DDEModel, params: Mapping[str, float] | None = None,
                x: tuple = ("Kc", 0.0, 3.0), y: tuple = ("T", 0.05, 10.0), *,
                lines: int = 5, h: float = 0.01, hmax: float = 0.03, tol: float = 1e-12,
                maxpts: int = 20000) -> list[HopfCurve]:
    """Hopf curves in the plane of two parameters, by pseudo-arclength continuation in C.

    Seeds are the Hopf points (:func:`hopf_points`) on ``lines`` lines of each
    direction across the box, its edges included; each seed not already on a
    traced curve is continued both ways until the curve leaves the box, closes,
    or its frequency reaches 0.  A branch that leaves and re-enters the box is
    found again from the seeds where it re-enters.  Curves lying wholly between
    two seed lines (small closed loops) can be missed; raise ``lines``.

    Returns
    -------
    list of HopfCurve
        Points are Newton-accurate (``tol`` in box-scaled units); the end
        points on the box edge are interpolated.
    """
    m = _as_model(model)
    if not (isinstance(x, tuple) and isinstance(y, tuple) and len(x) == 3 and len(y) == 3):
        raise ValueError("x and y must be (name, lo, hi) tuples")
    ix = _check_name(m, x[0], "x")
    iy = _check_name(m, y[0], "y")
    if ix == iy:
        raise ValueError(f"x and y must be different parameters, got {x[0]!r} twice")
    xlo, xhi = _check_range(x[1], x[2], "x range")
    ylo, yhi = _check_range(y[1], y[2], "y range")
    if not isinstance(lines, int) or lines < 2:
        raise ValueError(f"lines must be an integer >= 2, got {lines!r}")
    vals = _base(m, params, {x[0]: (xlo, xhi), y[0]: (ylo, yhi)})
    ext = extension_for_model(m.name)
    Lx, Ly = xhi - xlo, yhi - ylo
    seeds: list[tuple[float, float, float]] = []
    for xv in np.linspace(xlo, xhi, lines):
        for hp in hopf_points(m, dict(vals, **{x[0]: xv}), y[0], (ylo, yhi), grid=60):
            seeds.append((xv, hp.value, hp.omega))
    for yv in np.linspace(ylo, yhi, lines):
        for hp in hopf_points(m, dict(vals, **{y[0]: yv}), x[0], (xlo, xhi), grid=60):
            seeds.append((hp.value, yv, hp.omega))
    curves: list[HopfCurve] = []
    base = np.ascontiguousarray(m.param_vector(vals), dtype=float)
    for xs, ys, ws in seeds:
        if _near(curves, xs, ys, Lx, Ly, 3 * hmax):
            continue
        p = base.copy()
        p[ix], p[iy] = xs, ys
        halves = []
        for direction in (1, -1):
            r = ext.hopf_continue(m.name, p, ix, iy, (xlo, xhi, ylo, yhi), ws, direction,
                                  (h, 1e-7, hmax), tol, 8, maxpts)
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


# -- charts -----------------------------------------------------------------------------

@dataclass
class StabilityChart:
    """Hopf curves of a plane plus the number of unstable roots on a grid (region labels)."""

    x_name: str
    y_name: str
    curves: list[HopfCurve]
    gx: np.ndarray
    gy: np.ndarray
    unstable: np.ndarray   # shape (len(gy), len(gx))

    def to_json(self) -> dict:
        return {"x": self.x_name, "y": self.y_name,
                "curves": [{"x": _clean(c.x), "y": _clean(c.y), "omega": _clean(c.omega),
                            "message": c.message} for c in self.curves],
                "grid_x": self.gx.tolist(), "grid_y": self.gy.tolist(),
                "unstable_roots": self.unstable.tolist()}

    def plot(self, ax=None, title: str | None = None):
        import matplotlib.pyplot as plt
        if ax is None:
            _, ax = plt.subplots(figsize=(6, 4.5))
        from matplotlib.colors import BoundaryNorm, ListedColormap
        top = int(max(2, np.nanmax(self.unstable)))
        levels = np.arange(-1, top + 2, 2)
        shades = ListedColormap([str(1 - 0.55 * i / max(1, len(levels) - 2)) for i in range(len(levels) - 1)])
        cs = ax.contourf(self.gx, self.gy, self.unstable, levels=levels, cmap=shades,
                         norm=BoundaryNorm(levels, shades.N))
        for c in self.curves:
            ax.plot(c.x, c.y, "k-", lw=1.2)
        for j in range(0, len(self.gy), max(1, len(self.gy) // 6)):
            for i in range(0, len(self.gx), max(1, len(self.gx) // 6)):
                n = int(self.unstable[j, i])
                ax.text(self.gx[i], self.gy[j], "S" if n == 0 else str(n), fontsize=7,
                        ha="center", va="center", color="tab:blue" if n == 0 else "tab:red")
        ax.set_xlabel(f"{self.x_name} (non-dimensional)")
        ax.set_ylabel(f"{self.y_name} (non-dimensional)")
        ax.set_xlim(self.gx[0], self.gx[-1])
        ax.set_ylim(self.gy[0], self.gy[-1])
        if title:
            ax.set_title(title)
        return ax, cs


def _clean(a: np.ndarray) -> list:
    return [None if not np.isfinite(v) else float(v) for v in np.asarray(a, dtype=float)]


def _row_crossings(curves: list[HopfCurve], yv: float) -> list[tuple[float, float]]:
    """Points ``(x, omega)`` where the polylines cross the horizontal line ``y = yv``."""
    out = []
    for c in curves:
        d = c.y - yv
        k = np.nonzero((d[:-1] * d[1:] <= 0) & (d[:-1] != d[1:]))[0]
        for i in k:
            s = d[i] / (d[i] - d[i + 1])
            out.append((float(c.x[i] + s * (c.x[i + 1] - c.x[i])),
                        float(c.omega[i] + s * (c.omega[i + 1] - c.omega[i]))))
    return out


def _reference_count(ext, m: DDEModel, vals: dict) -> int:
    """Unstable roots at one point: exact polynomial roots when there is no delayed term."""
    p = np.ascontiguousarray(m.param_vector(vals), dtype=float)
    P, Q = _pq(ext, m.name, p)
    if not np.any(Q):
        r = np.polynomial.polynomial.polyroots(np.trim_zeros(P, "b"))
        return int(np.sum(r.real > 0))
    from .spectrum import count_unstable
    return int(count_unstable(m, vals))


def stability_chart(model: str | DDEModel, params: Mapping[str, float] | None = None,
                    x: tuple = ("Kc", 0.0, 3.0), y: tuple = ("T", 0.05, 10.0), *,
                    labels: int = 20, **kw) -> StabilityChart:
    """Hopf curves (continuation) and region labels: the number of unstable roots on a grid.

    Labels are exact counts, not samples of a brute-force spectrum: along each
    grid row (fixed ``y``) the count at ``x = lo`` is computed once (from the
    roots of ``P`` when the delayed term vanishes there, as at ``Kc = 0``; else
    from the pseudospectral rightmost roots), then updated by ``±2`` where the
    row crosses a Hopf curve (the crossing polished by Newton, its direction
    the sign of ``Re dlam/dx``).
    Real roots crossing at ``lam = 0`` are not tracked (they do not occur at a
    sliding equilibrium of the friction oscillator, where ``D(0) != 0``).
    """
    m = _as_model(model)
    curves = hopf_curves(m, params, x, y, **kw)
    if not isinstance(labels, int) or labels < 2:
        raise ValueError(f"labels must be an integer >= 2, got {labels!r}")
    vals = m.resolve(params, scope="equilibrium")
    ext = extension_for_model(m.name)
    ix = m.param_names.index(x[0])
    iy = m.param_names.index(y[0])
    gx = np.linspace(float(x[1]), float(x[2]), labels)
    gy = np.linspace(float(y[1]), float(y[2]), labels)
    cnt = np.zeros((labels, labels))
    base = np.ascontiguousarray(m.param_vector(vals), dtype=float)
    for j, yv in enumerate(gy):
        row = dict(vals, **{y[0]: yv})
        ref = _reference_count(ext, m, dict(row, **{x[0]: gx[0]}))
        steps = np.zeros(labels)
        for xc, wc in _row_crossings(curves, yv):
            p = base.copy()
            p[ix], p[iy] = xc, yv
            r = ext.hopf_newton(m.name, p, ix, wc, 1e-13, 20)  # polish onto the row
            if r["status"] == 0:
                xc, wc = r["value"], r["omega"]
                p[ix] = xc
            d = _direction(ext, m.name, p, wc, ix)
            steps[gx >= xc] += 2 if d > 0 else -2
        cnt[j] = ref + steps
    return StabilityChart(x[0], y[0], curves, gx, gy, cnt)


def stability_surface(model: str | DDEModel = "friction_lugre", params: Mapping[str, float] | None = None,
                      v_b: tuple = (0.05, 1.5), Kc: tuple = (0.0, 3.0), T: tuple = (0.0, 10.0), *,
                      n_vb: int = 60, n_omega: int = 400, branches: int = 10,
                      omega: np.ndarray | None = None) -> dict:
    """The stability surface in ``(v_b, Kc, T)``: the closed-form ``(Kc, T)`` curves at each ``v_b``.

    Returns a dict with ``v_b`` (n_vb), ``omega`` (``omega``, default ``n_omega``
    points on (0, 6]) and, per branch ``k``, arrays ``Kc[k]``, ``T[k]`` of shape
    ``(n_vb, len(omega))`` (NaN outside the box and where ``T <= 0``).
    """
    m = _as_model(model)
    vlo, vhi = _check_range(*v_b, argname="v_b range")
    klo, khi = _check_range(*Kc, argname="Kc range")
    tlo, thi = _check_range(*T, argname="T range")
    if vlo <= 0:
        raise ValueError(f"v_b range must be > 0 (pure sliding), got ({vlo}, {vhi})")
    vbs = np.linspace(vlo, vhi, n_vb)
    w = np.linspace(6.0 / n_omega, 6.0, n_omega) if omega is None else np.asarray(omega, dtype=float)
    Ks = np.full((branches, n_vb, len(w)), np.nan)
    Ts = np.full((branches, n_vb, len(w)), np.nan)
    base = m.resolve(params, scope="equilibrium")
    for i, vb in enumerate(vbs):
        for k, c in enumerate(gain_delay_curves(m, dict(base, v_b=vb), w, branches)):
            ok = (c.x >= klo) & (c.x <= khi) & (c.y >= tlo) & (c.y > 0) & (c.y <= thi)
            Ks[k, i] = np.where(ok, c.x, np.nan)
            Ts[k, i] = np.where(ok, c.y, np.nan)
    return {"v_b": vbs, "omega": w, "Kc": Ks, "T": Ts}
