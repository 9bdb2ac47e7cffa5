"""The characteristic function on the imaginary axis: P, Q, crossing polynomial, phase; Hopf types.

Shared by Hopf points, curves, charts and criticality: coefficients from the
emitted ``char_coef`` kernel, the crossing polynomial ``|P(iw)|^2 - |Q(iw)|^2``
and the phase whose zeros are Hopf points; argument checks naming the argument.

References
----------
K. L. Cooke, P. van den Driessche, Funkcialaj Ekvacioj 29 (1986) 77-90
(crossing polynomial, stability switches).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ..model import DDEModel

__all__ = ["HopfCurve", "HopfPoint", "at_i_omega", "check_name", "check_range", "crossing_omegas",
           "crossing_rate", "default_axis", "default_bounds", "default_vary", "phase", "polish_candidates",
           "pq_coefficients", "resolve_ranges"]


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

    @property
    def truncated(self) -> bool:
        """Whether a traced direction stopped at ``maxpts`` points: the curve goes on beyond its end."""
        return "output buffer full" in self.message


def check_name(model: DDEModel, name: str, argname: str) -> int:
    if not isinstance(name, str) or name not in model.param_names:
        raise ValueError(f"{argname}: model {model.name} has no parameter {name!r}; "
                         f"it has {', '.join(model.param_names)}")
    return model.param_names.index(name)


def check_range(lo: float, hi: float, argname: str) -> tuple[float, float]:
    try:
        lo, hi = float(lo), float(hi)
    except (TypeError, ValueError):
        raise ValueError(f"{argname} must be two numbers (lo, hi)") from None
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise ValueError(f"{argname} must be finite, got ({lo}, {hi})")
    if not hi > lo:
        raise ValueError(f"{argname} must have hi > lo (an empty or inverted range), got ({lo}, {hi})")
    return lo, hi


def default_vary(model: DDEModel, vary: str | None, argname: str = "vary") -> str:
    """``vary``, else the model's ``default_vary``; ``ValueError`` naming ``argname`` if neither."""
    if vary is None:
        if model.default_vary is None:
            raise ValueError(f"{argname} is required: model {model.name} declares no default_vary; "
                             f"one of {', '.join(model.param_names)}")
        vary = model.default_vary
    check_name(model, vary, argname)
    return vary


def default_bounds(model: DDEModel, name: str, bounds, argname: str = "bounds") -> tuple[float, float]:
    """``bounds`` checked, else the declared ``Param.bounds`` of ``name``; else ``ValueError``."""
    if bounds is None:
        b = model.params[model.param_names.index(name)].bounds
        if b is None:
            raise ValueError(f"{argname} is required: parameter {name!r} of model {model.name} "
                             "declares no bounds")
        bounds = b
    try:
        lo, hi = bounds
    except (TypeError, ValueError):
        raise ValueError(f"{argname} must be two numbers (lo, hi), got {bounds!r}") from None
    return check_range(lo, hi, argname=argname)


def default_axis(model: DDEModel, axis, which: int, argname: str) -> tuple[str, float, float]:
    """A chart axis ``(name, lo, hi)``; ``None`` takes ``default_plane[which]`` and its bounds,
    a bare name its declared bounds."""
    if axis is None:
        if model.default_plane is None:
            raise ValueError(f"{argname} is required: model {model.name} declares no default_plane; "
                             f"give ({argname}_name, lo, hi)")
        axis = model.default_plane[which]
    if isinstance(axis, str):
        check_name(model, axis, argname)
        return (axis, *default_bounds(model, axis, None, argname))
    try:
        name, lo, hi = axis
    except (TypeError, ValueError):
        raise ValueError(f"{argname} must be (name, lo, hi), got {axis!r}") from None
    check_name(model, name, argname)
    return (name, *check_range(lo, hi, argname=argname))


def resolve_ranges(model: DDEModel, params: Mapping[str, float] | None,
                   varied: dict[str, tuple[float, float]]):
    """Resolve parameters; check both ends of every varied range are valid."""
    vals = model.resolve(params, scope="equilibrium")
    for name, (lo, hi) in varied.items():
        for v in (lo, hi):
            try:
                model.resolve(dict(vals, **{name: v}), scope="equilibrium")
            except ValueError as exc:
                raise ValueError(f"range of {name} leaves the valid parameters: {exc}") from None
    return vals


def pq_coefficients(ext, name: str, p: np.ndarray):
    """Coefficients (ascending in lam) of P and Q for D = P + Q e^{-lam T} (one delay)."""
    nt, deg, powers, coef = ext.char_coef(name, p)
    c = np.frombuffer(coef, dtype=float).reshape(nt, deg + 1)
    if nt == 1:
        return c[0], np.zeros(deg + 1)
    if nt != 2 or tuple(powers) != (0, 1):
        raise ValueError(f"model {name}: D is not of the form P + Q exp(-lam T); "
                         "single-delay formulas do not apply")
    return c[0], c[1]


def at_i_omega(c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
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


def crossing_omegas(P: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """Positive roots of |P(i w)|^2 - |Q(i w)|^2, sorted."""
    Pr, Pi = at_i_omega(P)
    Qr, Qi = at_i_omega(Q)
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


def phase(P: np.ndarray, Q: np.ndarray, w: float, T: float) -> float:
    """angle(-P/Q e^{i w T}): zero exactly at a Hopf point on this crossing frequency."""
    lam = 1j * w
    pv = np.polynomial.polynomial.polyval(lam, P)
    qv = np.polynomial.polynomial.polyval(lam, Q)
    return float(np.angle(-pv / qv * np.exp(1j * w * T)))


def crossing_rate(ext, name: str, p: np.ndarray, omega: float, ivary: int) -> float:
    _, Dl, Dp = ext.char_eval(name, p, 1j * omega, True)
    return float((-Dp[ivary] / Dl).real)


def polish_candidates(ext, m: DDEModel, vals: Mapping[str, float], p0: np.ndarray, iv: int, vary: str,
                      bounds: tuple[float, float], cands, tol: float) -> list[HopfPoint]:
    """Hopf points from candidates ``(value, omega)``: Newton in C on ``D(i omega) = 0``.

    Candidates whose Newton fails, leaves ``bounds`` or ends at ``omega <= 1e-10`` (a real root
    through 0) are dropped, duplicates
    (value and omega within 1e-9 relative) merged; sorted by value, then omega.
    """
    lo, hi = bounds
    out: list[HopfPoint] = []
    for q, w in cands:
        p = np.array(p0, dtype=float)
        p[iv] = q
        r = ext.hopf_newton(m.name, p, iv, w, tol, 60)
        if r["status"] != 0 or not (lo - 1e-9 * max(1, abs(lo)) <= r["value"] <= hi + 1e-9 * max(1, abs(hi))):
            continue
        if not r["omega"] > 1e-10:   # a real root through 0, not a Hopf pair (the branches' floor)
            continue
        q, w = r["value"], r["omega"]
        if any(abs(h.value - q) <= 1e-9 * max(1, abs(q)) and abs(h.omega - w) <= 1e-9 * max(1, w)
               for h in out):
            continue
        p[iv] = q
        d = crossing_rate(ext, m.name, p, w, iv)
        out.append(HopfPoint(vary, q, w, "+" if d > 0 else "-", d, dict(vals, **{vary: q})))
    return sorted(out, key=lambda h: (h.value, h.omega))
