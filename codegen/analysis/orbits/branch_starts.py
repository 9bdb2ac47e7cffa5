"""Starts of a branch of periodic orbits: near a Hopf point, from a simulated attractor, at a value.

A Hopf start puts the MMS amplitude (``|A| = coef sqrt(delta)`` with the
critical eigenvector normalised as in the MMS, ``phi_1 = 1``) on the side where
the cycle exists and corrects it; :func:`from_simulation` cuts one period out
of a long simulation; :func:`orbit_at` is Newton at a fixed parameter on the
orbit's own adapted mesh.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from ...build.extension import extension_for_model
from ...models import as_model as _as_model
from ...simulate.equilibrium import equilibrium
from ...simulate.validate import check_mapping
from .branch_data import SpecialPoint
from .branch_steps import Ctx, measures, own_mesh
from .collocation import (
    Orbit,
    OrbitSolveError,
    adapt_mesh,
    check_mesh_size,
    correct,
    interpolate_orbit,
    uniform_mesh,
)
from .special import switching_times
from .switch import switch_start

__all__ = ["first_orbit", "from_simulation", "hopf_start", "orbit_at"]


def hopf_start(ctx: Ctx, params: dict, hp, intervals: int, degree: int, amplitude: float | None):
    """First orbit near the Hopf point ``hp`` and the side (+1/-1) where the cycle exists."""
    from ..criticality import _check_hopf, mms_coefficients
    m = ctx.m
    vals = dict(params)
    vals[ctx.vary] = float(hp.value)
    p = ctx.pvec(vals)
    _check_hopf(m, ctx.ext, p, float(hp.omega))
    w = float(hp.omega)
    ustar = equilibrium(m, vals)
    n, nd = m.n, len(m.delays)
    ud = np.ascontiguousarray(np.tile(ustar, nd))
    A0 = np.frombuffer(ctx.ext.kernel(m.name, "jac_u", 0.0, ustar, ud, p), float).reshape(n, n)
    Ak = (np.frombuffer(ctx.ext.kernel(m.name, "jac_ud", 0.0, ustar, ud, p), float).reshape(nd, n, n)
          if nd else np.zeros((0, n, n)))
    taus = [vals[k] for k in m.delays]
    D = 1j * w * np.eye(n) - A0 - sum(Ak[k] * np.exp(-1j * w * taus[k]) for k in range(nd))
    _, sv, vh = np.linalg.svd(D)
    phi = vh[-1].conj()
    if abs(phi[0]) > 1e-8 * np.max(np.abs(phi)):
        phi = phi / phi[0]                       # the MMS normalisation phi_1 = 1
    else:
        phi = phi / phi[np.argmax(np.abs(phi))]
    try:
        crit = mms_coefficients(m, vals, ctx.vary, w)
        side = crit.side
        coef = crit.amplitude_coefficient / 2.0  # |A| per sqrt(delta)
    except (ValueError, AttributeError, KeyError):
        crit = None
        side, coef = 0, None
    scale = max(1.0, abs(hp.value))
    delta = 1e-4 * scale
    out = None
    last_err = "no attempt"
    sides = [side] if side else [1, -1]
    for sd in sides:
        for _ in range(8):
            if coef is not None and math.isfinite(coef) and coef > 0:
                r = coef * math.sqrt(delta)
            else:
                r = amplitude or 1e-3
            vals2 = dict(vals)
            vals2[ctx.vary] = float(hp.value + sd * delta)
            mesh = uniform_mesh(intervals)
            s = (mesh[:-1, None] + (np.arange(degree) / degree)[None, :] * np.diff(mesh)[:, None]).ravel()
            y = ustar[None, :] + 2 * r * np.real(phi[None, :] * np.exp(2j * np.pi * s)[:, None])
            try:
                out, _ = correct(ctx.ext, m, Orbit(vals2, mesh, degree, y, 2 * math.pi / w))
            except OrbitSolveError as e:
                last_err = str(e)
                delta *= 0.25
                continue
            ptp, _, _ = measures(m, out)
            if max(ptp.values()) < 1e-9:        # collapsed onto the equilibrium
                last_err = "the corrector fell onto the equilibrium"
                out = None
                delta *= 4
                continue
            return out, sd, crit
    raise ValueError(f"start: no periodic orbit found near the Hopf point {ctx.vary} = {hp.value:.8g} "
                     f"({last_err})")


def from_simulation(model, params: Mapping[str, float] | None = None, *, history=None, t_end: float = 500.0,
                    intervals: int = 80, degree: int = 4, perturb: Mapping[str, float] | None = None,
                    rtol: float = 1e-8) -> Orbit:
    """A periodic orbit from a simulated attractor: one period cut from ``integrate``'s dense output.

    The period is the mean spacing of the last upward crossings of the
    first state through its mean over the last fifth of ``[0, t_end]``; the
    profile is sampled on an equidistant mesh, corrected by Newton and the
    mesh adapted twice.

    Raises
    ------
    ValueError
        When the simulation does not settle on a periodic attractor.
    """
    from ...simulate.integrate import integrate
    m = _as_model(model)
    intervals, degree = check_mesh_size(intervals, degree)
    vals = m.resolve(params)
    if history is None:
        u0 = equilibrium(m, vals)
        off = np.zeros(m.n)
        off[0] = 1.0
        if perturb:
            off = np.zeros(m.n)
            for k, v in check_mapping(perturb, "perturb").items():
                if k not in m.states:
                    raise ValueError(f"perturb: model {m.name} has no state {k!r}")
                off[m.states.index(k)] = float(v)
        history = u0 + off
    r = integrate(m, vals, (0.0, float(t_end)), history, rtol=rtol, atol=rtol * 1e-2, dense_output=True)
    if not r.success:
        raise ValueError(f"from_simulation: the simulation failed ({r.message})")
    t = np.linspace(0.8 * t_end, t_end, 400_001)
    x = r.sol(t)[0]
    xm = 0.5 * (x.max() + x.min())
    up = np.where((x[:-1] < xm) & (x[1:] >= xm))[0]
    if len(up) < 4 or np.ptp(x) < 1e-8:
        raise ValueError("from_simulation: no periodic attractor found (the motion decays or does not "
                         "cross its mean); raise t_end or perturb more")
    tc = t[up] + (xm - x[up]) / (x[up + 1] - x[up]) * (t[1] - t[0])
    per = np.diff(tc)
    P = float(per[-1])
    if np.ptp(per[-3:]) > 1e-3 * P:
        raise ValueError(f"from_simulation: the attractor is not periodic (last periods {per[-3:]})")
    ext = extension_for_model(m)
    mesh = uniform_mesh(intervals)
    s = (mesh[:-1, None] + (np.arange(degree) / degree)[None, :] * np.diff(mesh)[:, None]).ravel()
    y = r.sol(tc[-1] - P + s * P).T.copy()
    try:  # as documented: no orbit found is a ValueError, Newton's failure included
        orb, _ = correct(ext, m, Orbit(dict(vals), mesh, degree, y, P))
        for _ in range(2):
            nm = adapt_mesh(orb, snap=switching_times(m, orb))
            orb, _ = correct(ext, m, Orbit(orb.params, nm, degree, interpolate_orbit(orb, nm), orb.period))
    except OrbitSolveError as e:
        raise ValueError(f"from_simulation: Newton on the simulated cycle failed ({e}); raise intervals or "
                         "t_end") from None
    return orb


def orbit_at(model, orb: Orbit, vary: str, value: float, *, own: bool = True,
             trivial_tol: float = 1e-6) -> Orbit:
    """Newton at the fixed parameter ``vary = value`` from a nearby orbit (no interpolation in the result).

    With ``own`` (default) the result is corrected again on a mesh adapted to
    itself, switching times snapped, until its trivial multiplier is within
    ``trivial_tol`` of 1 (or stops improving; see :func:`~.branch_steps.own_mesh`).
    """
    m = _as_model(model)
    vals = dict(orb.params)
    vals[vary] = float(value)
    out, _ = correct(extension_for_model(m), m, Orbit(vals, orb.mesh, orb.degree, orb.profile.copy(),
                                                            orb.period))
    if own:
        out, _ = own_mesh(Ctx(m, vary, trivial_tol=trivial_tol), out)
    return out


def first_orbit(ctx: Ctx, m, vals: dict, vary: str, lo: float, hi: float, start, direction, intervals: int,
                degree: int, specials: list):
    """The first orbit of :func:`~.branch.orbit_branch`, the side the branch leaves to (or, for a switched
    start, ``(direction, side)``), and the start's description; the Hopf point of a Hopf start is
    appended to ``specials``."""
    from ..charfun import HopfPoint
    from ..hopf import hopf_points
    if isinstance(start, SpecialPoint):
        # branch switching: the direction leaving the special point orients the first tangent
        orb, t2, info = switch_start(ctx, start)
        dv = float(orb.params[vary]) - float(start.value)
        if not lo <= orb.params[vary] <= hi:
            raise ValueError(f"start: the switched branch leaves {vary} in [{lo:g}, {hi:g}] at once")
        return orb, (t2, 1 if dv >= 0 else -1), info
    if isinstance(start, Orbit):
        orb = start
        if orb.params.get(vary) is None or not lo <= orb.params[vary] <= hi:
            raise ValueError(f"start: the orbit's {vary} is outside bounds")
        orb, _ = correct(ctx.ext, m, orb)
        return orb, direction or 1, {"kind": "orbit", "value": float(orb.params[vary])}
    if isinstance(start, str):
        if start != "hopf":
            raise ValueError("start must be 'hopf', a parameter value, a HopfPoint or an Orbit, "
                             f"got {start!r}")
        pts = hopf_points(m, vals, vary, (lo, hi))
        if not pts:
            raise ValueError(f"start: no Hopf point of the equilibrium for {vary} in [{lo:g}, {hi:g}]")
        hp = pts[0]
    elif isinstance(start, HopfPoint):
        hp = start
        if hp.param != vary:
            raise ValueError(f"start: the Hopf point is in {hp.param}, not in vary = {vary}")
    elif isinstance(start, (int, float)) and not isinstance(start, bool):
        v0 = float(start)
        pad = max(1e-6, 1e-3 * max(1.0, abs(v0)))
        pts = list(hopf_points(m, vals, vary, (v0 - pad, v0 + pad)))
        if not pts:
            raise ValueError(f"start: {vary} = {v0:g} is not a Hopf point of the equilibrium "
                             "(locate Hopf points with hopf_points)")
        hp = min(pts, key=lambda q: abs(q.value - v0))
    else:
        raise ValueError("start must be 'hopf', a parameter value, a HopfPoint, an Orbit or a SpecialPoint "
                         f"(period_doubling, branch_point), got {start!r}")
    orb, side, crit = hopf_start(ctx, vals, hp, intervals, degree, None)
    info = {"kind": "hopf", "value": float(hp.value), "omega": float(hp.omega)}
    if crit is not None:
        info["criticality"] = crit.kind
    specials.append(SpecialPoint("hopf", float(hp.value), 2 * math.pi / hp.omega, {s: 0.0 for s in m.states},
                                 {"omega": float(hp.omega)}))
    return orb, side, info
