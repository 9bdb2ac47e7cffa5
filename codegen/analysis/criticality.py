"""Criticality of Hopf bifurcations: MMS coefficients, the normal-form check, the criticality curve.

* :func:`mms_coefficients` evaluates the emitted MMS kernel (``alpha, beta`` of
  the slow flow ``A' = (alpha delta + beta |A|^2) A``, derived symbolically in
  :mod:`codegen.derive.mms`) at a Hopf point.
* :func:`lyapunov_coefficient` is the independent check: the first Lyapunov
  coefficient ``c1`` of the centre-manifold normal form computed numerically
  (null vectors by SVD, linear solves by LAPACK, second and third derivatives
  from the emitted directional-derivative kernels), after Kuznetsov,
  "Elements of Applied Bifurcation Theory" (2004) and the DDE-BIFTOOL manual
  (``nmfm_hopf``):  ``h20 = Delta(2 i w)^-1 B(phi, phi)``,
  ``h11 = Delta(0)^-1 B(phi, conj phi)``,
  ``c1 = 1/2 p (B(conj phi, h20) + 2 B(phi, h11) + C(phi, phi, conj phi))``
  with ``p Delta'(i w) phi = 1``.  With the same scaling ``phi_1 = 1`` the MMS
  ``beta`` equals ``c1`` (factor 1).
* :func:`criticality_along` gives ``Re beta`` along Hopf curves and locates
  its zeros, the generalised Hopf (Bautin) points.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..build.extension import extension_for_model
from ..model import DDEModel
from ..models import as_model
from .charfun import HopfCurve, crossing_omegas, phase, pq_coefficients

__all__ = ["Criticality", "GeneralisedHopf", "criticality_along", "lyapunov_coefficient",
           "mms_coefficients"]


@dataclass(frozen=True)
class Criticality:
    """MMS coefficients at a Hopf point for the bifurcation parameter ``vary``.

    ``amplitude_coefficient`` is the predicted amplitude of the first state
    (half its peak-to-peak) per square root of the distance to the boundary
    in ``vary``, on the side where the cycle exists (``side`` = +1 above,
    -1 below): ``2 sqrt(|Re alpha / Re beta|)`` since ``phi_1 = 1``.
    """

    vary: str
    omega: float
    alpha: complex
    beta: complex
    kind: str
    amplitude_coefficient: float
    side: int


def _omega(omega) -> float:
    if isinstance(omega, bool) or not isinstance(omega, (int, float, np.integer, np.floating)):
        raise ValueError(f"omega must be a finite number, got {omega!r}")
    return float(omega)


def _check_hopf(m: DDEModel, ext, p: np.ndarray, omega: float) -> None:
    if not (isinstance(omega, (int, float)) and math.isfinite(omega)):
        raise ValueError(f"omega must be a finite number, got {omega!r}")
    if omega <= 1e-9:
        raise ValueError(f"omega must be > 0 at a Hopf point (omega = {omega:g} is a real root: "
                         "no Hopf bifurcation)")
    D, Dl, _ = ext.char_eval(m.name, p, 1j * omega, False)
    aD, aDl = math.hypot(D.real, D.imag), math.hypot(Dl.real, Dl.imag)   # abs() overflows near 1e308
    if not (math.isfinite(aD) and math.isfinite(aDl)):
        raise ValueError(f"not at a Hopf point: D(i omega) or its derivative is not finite at omega = "
                         f"{omega:g}")
    if aD / omega > 1e-7 * max(1.0 / omega, aDl):   # |D| > 1e-7 max(1, |D'| omega), without overflow
        raise ValueError(f"not at a Hopf point: |D(i omega)| = {aD:.3g} at omega = {omega:g} "
                         "(locate it first with hopf_points)")
    if aDl < 1e-10:
        raise ValueError("degenerate Hopf point: i omega is a multiple root")
    if len(m.delays) == 1:
        iT = m.param_names.index(m.delays[0])
        P, Q = pq_coefficients(ext, m.name, p)
        if np.any(Q):
            for w in crossing_omegas(P, Q):
                if abs(w - omega) > 1e-6 * omega and abs(phase(P, Q, w, p[iT])) < 1e-7:
                    raise ValueError(f"double Hopf point: a second pair of roots sits on the "
                                     f"imaginary axis at omega = {w:.6g}")


def mms_coefficients(model: str | DDEModel, params: Mapping[str, float], vary: str,
                     omega: float) -> Criticality:
    """``alpha, beta`` of the MMS slow flow at the Hopf point ``(params, omega)``.

    Raises
    ------
    ValueError
        Away from a Hopf point, at ``omega <= 0``, at a double Hopf point, or
        for an unknown ``vary``.
    """
    m = as_model(model)
    if not isinstance(vary, str) or vary not in m.param_names:
        raise ValueError(f"vary: model {m.name} has no parameter {vary!r}; it has {', '.join(m.param_names)}")
    vals = m.resolve(params, scope="equilibrium")
    ext = extension_for_model(m)
    p = np.ascontiguousarray(m.param_vector(vals), dtype=float)
    omega = _omega(omega)
    _check_hopf(m, ext, p, omega)
    out = ext.mms(m.name, p, omega)
    iv = m.param_names.index(vary)
    alpha = complex(out[2 * iv], out[2 * iv + 1])
    beta = complex(out[-2], out[-1])
    if not (np.isfinite(alpha) and np.isfinite(beta)):
        raise ValueError("MMS coefficients are not finite here (degenerate Hopf point)")
    kind = "subcritical" if beta.real > 0 else "supercritical"
    ratio = -alpha.real / beta.real if beta.real != 0 else math.inf
    return Criticality(vary, float(omega), alpha, beta, kind, 2 * math.sqrt(abs(ratio)),
                       1 if ratio > 0 else -1)


def _stacked(vec: np.ndarray, zetas: np.ndarray) -> np.ndarray:
    return np.concatenate([vec] + [vec * z for z in zetas])


def lyapunov_coefficient(model: str | DDEModel, params: Mapping[str, float], omega: float) -> complex:
    """First Lyapunov coefficient ``c1`` of the normal form at the Hopf point (numerical)."""
    from .spectrum import linearization

    m = as_model(model)
    vals = m.resolve(params, scope="equilibrium")
    ext = extension_for_model(m)
    p = np.ascontiguousarray(m.param_vector(vals), dtype=float)
    omega = _omega(omega)
    _check_hopf(m, ext, p, omega)
    ue, A0, A, taus = linearization(m, vals)
    n = m.n
    lam = 1j * omega

    def Delta(z):
        return z * np.eye(n) - A0 - sum(A[k] * np.exp(-z * taus[k]) for k in range(len(taus)))

    U, s, Vh = np.linalg.svd(Delta(lam))
    phi = Vh[-1].conj()
    phi = phi / phi[0]
    pl = U[:, -1].conj()            # left null vector: pl @ Delta = 0
    Dp = np.eye(n) + sum(taus[k] * A[k] * np.exp(-lam * taus[k]) for k in range(len(taus)))
    pl = pl / (pl @ Dp @ phi)
    nd = len(taus)
    ud = np.ascontiguousarray(np.tile(ue, nd))
    u = np.ascontiguousarray(ue)

    def real_d(order, qs):
        q = np.ascontiguousarray(np.concatenate(qs))
        return np.frombuffer(ext.dkernel(m.name, order, u, ud, p, q), dtype=float)

    def Bc(a, b):
        # bilinear: split complex directions into real parts
        return (real_d(2, [a.real, b.real]) - real_d(2, [a.imag, b.imag])
                + 1j * (real_d(2, [a.real, b.imag]) + real_d(2, [a.imag, b.real])))

    def Cc(a, b, c):
        out = np.zeros(n, dtype=complex)
        for sa, ra in ((1, a.real), (1j, a.imag)):
            for sb, rb in ((1, b.real), (1j, b.imag)):
                for sc, rc in ((1, c.real), (1j, c.imag)):
                    out += sa * sb * sc * real_d(3, [ra, rb, rc])
        return out

    z1 = np.exp(-lam * np.asarray(taus))
    P = _stacked(phi, z1)
    Pb = P.conj()
    h20 = np.linalg.solve(Delta(2 * lam), Bc(P, P))
    h11 = np.linalg.solve(Delta(0.0), Bc(P, Pb))
    H20 = _stacked(h20, z1**2)
    H11 = _stacked(h11, np.ones(nd))
    return complex(0.5 * pl @ (Bc(Pb, H20) + 2 * Bc(P, H11) + Cc(P, P, Pb)))


@dataclass(frozen=True)
class GeneralisedHopf:
    """A zero of ``Re beta`` on a Hopf curve (a Bautin point)."""

    x: float
    y: float
    omega: float
    x_name: str
    y_name: str


def criticality_along(model: str | DDEModel, params: Mapping[str, float] | None, curve: HopfCurve,
                      tol: float = 1e-10) -> tuple[np.ndarray, list[GeneralisedHopf]]:
    """``Re beta`` at every point of ``curve`` and its zeros (generalised Hopf points).

    Each sign change between neighbouring points is refined by the Illinois
    (regula falsi) method on ``Re beta``, each trial point projected back onto
    the curve by Newton in ``y`` at fixed ``x`` (or the reverse where the curve
    is steep), until the bracket in the box-scaled coordinate is below ``tol``.
    """
    m = as_model(model)
    if not (isinstance(curve, HopfCurve) and {curve.x_name, curve.y_name} <= set(m.param_names)):
        raise ValueError(f"curve must be a HopfCurve (hopf_curves) in two parameters of {m.name}, "
                         f"got {curve!r:.80}")
    try:
        pts = [np.asarray(a, dtype=float).ravel() for a in (curve.x, curve.y, curve.omega)]
    except (TypeError, ValueError):
        raise ValueError("curve: x, y and omega must be arrays of numbers") from None
    if len({len(a) for a in pts}) != 1:
        raise ValueError("curve: x, y and omega must have one length, got "
                         + ", ".join(str(len(a)) for a in pts))
    if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not math.isfinite(tol) or tol <= 0:
        raise ValueError(f"tol must be a positive number, got {tol!r}")
    vals = m.resolve(params, scope="equilibrium")
    ext = extension_for_model(m)
    if not ext.info(m.name)["has_mms"]:
        raise ValueError(f"criticality_along needs the MMS kernel; model {m.name} has none "
                         "(derived for at most 5 states)")
    ix, iy = m.param_names.index(curve.x_name), m.param_names.index(curve.y_name)
    base = np.ascontiguousarray(m.param_vector(vals), dtype=float)

    def rb(x, y, w):
        p = base.copy()
        p[ix], p[iy] = x, y
        return ext.mms(m.name, p, w)[-2]

    re_b = np.array([rb(x, y, w) if np.isfinite(x) and np.isfinite(y) else np.nan
                     for x, y, w in zip(curve.x, curve.y, curve.omega)])
    ghs: list[GeneralisedHopf] = []
    for k in range(len(re_b) - 1):
        a, b = re_b[k], re_b[k + 1]
        if not (np.isfinite(a) and np.isfinite(b)) or a * b > 0 or a == b:
            continue
        xa, ya, wa = curve.x[k], curve.y[k], curve.omega[k]
        xb, yb, wb = curve.x[k + 1], curve.y[k + 1], curve.omega[k + 1]
        steep = abs(yb - ya) > abs(xb - xa)
        ifix, ifree = (iy, ix) if steep else (ix, iy)
        fa, fb = a, b
        lo, hi = 0.0, 1.0
        side = 0
        pt = None
        for _ in range(100):
            s = lo + (hi - lo) * fa / (fa - fb)
            x, y, w = xa + s * (xb - xa), ya + s * (yb - ya), wa + s * (wb - wa)
            p = base.copy()
            p[ix], p[iy] = x, y
            r = ext.hopf_newton(m.name, p, ifree, w, 1e-14, 30)
            if r["status"] != 0:
                break
            p[ifree] = r["value"]
            pt = (p[ix], p[iy], r["omega"])
            fs = ext.mms(m.name, p, r["omega"])[-2]
            if fs * fa > 0:
                lo, fa = s, fs
                if side == -1:
                    fb *= 0.5
                side = -1
            else:
                hi, fb = s, fs
                if side == 1:
                    fa *= 0.5
                side = 1
            if hi - lo < tol or fs == 0:
                break
        if pt is not None:
            ghs.append(GeneralisedHopf(float(pt[0]), float(pt[1]), float(pt[2]), curve.x_name, curve.y_name))
    return re_b, ghs
