"""Branches of periodic orbits in one parameter: starts, pseudo-arclength continuation, special points.

Unknowns ``z = (profile, period, parameter)``; the corrector adds the plane
``<W (z - z_pred), t> = 0`` to collocation and phase condition, with the
weights ``W`` of :func:`~.collocation.profile_weights` (an approximation of
the L2 norm of the profile) and 1 for the period and the parameter.  Step
control: the step grows by 1.4 after an easy corrector (<= 3 Newton steps),
shrinks by 0.7 after a hard one, halves after a failure; the angle between
successive tangents and the change of the parameter are capped as well.
After every accepted point the mesh is adapted (equidistribution of the
``(d+1)``-th derivative, :func:`~.collocation.adapt_mesh`) and the point is
corrected again on the new mesh at the same parameter value.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sps
import scipy.sparse.linalg as spla

from ...build.extension import extension_for_model
from ...models import as_model as _as_model
from ...simulate.equilibrium import equilibrium
from .collocation import (
    Orbit,
    OrbitSolveError,
    adapt_mesh,
    assemble,
    check_mesh_size,
    correct,
    interpolate_orbit,
    phase_row,
    profile_weights,
    uniform_mesh,
)
from .floquet import multipliers, split_multipliers
from .special import classify_crossing, illinois, switching_functions, switching_times

__all__ = ["BranchPoint", "OrbitBranch", "SpecialPoint", "from_simulation", "orbit_branch", "orbit_at"]


@dataclass
class BranchPoint:
    """One converged orbit of a branch.

    ``trivial_error`` is ``|mu_trivial - 1|``, the accuracy monitor of the
    discretisation; ``multipliers`` excludes nothing (the trivial one is the
    one closest to 1).
    """

    value: float
    period: float
    peak_to_peak: dict
    minimum: dict
    maximum: dict
    stable: bool
    multipliers: np.ndarray
    trivial_error: float
    orbit: Orbit = field(repr=False)

    def to_json(self) -> dict:
        return {"value": self.value, "period": self.period, "peak_to_peak": self.peak_to_peak,
                "min": self.minimum, "max": self.maximum, "stable": self.stable,
                "multipliers": [[float(z.real), float(z.imag)] for z in self.multipliers],
                "trivial_multiplier_error": self.trivial_error}


@dataclass
class SpecialPoint:
    """A located special point: ``kind`` in fold, period_doubling, torus, grazing, hopf, branch_point."""

    kind: str
    value: float
    period: float
    peak_to_peak: dict
    info: dict = field(default_factory=dict)
    orbit: Orbit | None = field(default=None, repr=False)

    def to_json(self) -> dict:
        out = {"kind": self.kind, "value": self.value, "period": self.period,
               "peak_to_peak": self.peak_to_peak}
        out.update({k: v for k, v in self.info.items() if isinstance(v, (int, float, str))})
        return out


@dataclass
class OrbitBranch:
    """A continued branch of periodic orbits.

    ``status`` is ``"ok"`` when the branch ran to a natural end (a bound, a
    Hopf point, the point limit) and ``"failed"`` when the corrector failed
    with the smallest step; ``reason`` says which.
    """

    model: str
    vary: str
    params: dict
    start: dict
    points: list[BranchPoint]
    special_points: list[SpecialPoint]
    status: str
    reason: str
    settings: dict = field(default_factory=dict)

    @property
    def values(self) -> np.ndarray:
        return np.array([p.value for p in self.points])

    @property
    def periods(self) -> np.ndarray:
        return np.array([p.period for p in self.points])

    def peak_to_peak(self, state: str) -> np.ndarray:
        return np.array([p.peak_to_peak[state] for p in self.points])

    @property
    def stable(self) -> np.ndarray:
        return np.array([p.stable for p in self.points])

    def folds(self) -> list[SpecialPoint]:
        return [s for s in self.special_points if s.kind == "fold"]

    def to_json(self) -> dict:
        """The JSON shape of ``python -m codegen orbits``."""
        return {"start": self.start, "vary": self.vary, "status": self.status, "reason": self.reason,
                "points": [p.to_json() for p in self.points],
                "special_points": [s.to_json() for s in self.special_points]}

    def plot(self, ax=None, state: str | None = None, label: str | None = None, color: str = "C0",
             lw: float = 1.8, zorder: float = 3):
        """Peak-to-peak of ``state`` along the branch: stable solid, unstable dashed, specials marked."""
        import matplotlib.pyplot as plt
        if ax is None:
            _, ax = plt.subplots(figsize=(6, 4))
        state = state or next(iter(self.points[0].peak_to_peak)) if self.points else "x"
        if not self.points:
            return ax
        v, a, st = self.values, self.peak_to_peak(state), self.stable
        first = True
        k = 0
        while k < len(v):
            j = k
            while j + 1 < len(v) and st[j + 1] == st[k]:
                j += 1
            seg = slice(k, min(j + 2, len(v)))
            ax.plot(v[seg], a[seg], "-" if st[k] else "--", color=color, lw=lw, zorder=zorder,
                    label=(label if first else None))
            first = False
            k = j + 1
        marks = {"fold": ("o", "fold of cycles"), "period_doubling": ("s", "period doubling"),
                 "torus": ("D", "torus"), "grazing": ("^", "grazing"), "hopf": ("*", "Hopf")}
        seen = set()
        for sp_ in self.special_points:
            mk, lab = marks.get(sp_.kind, ("x", sp_.kind))
            ax.plot([sp_.value], [sp_.peak_to_peak.get(state, 0.0)], mk, color="k", ms=7, zorder=zorder + 1,
                    mfc="none" if sp_.kind != "fold" else "k", label=None if sp_.kind in seen else lab)
            seen.add(sp_.kind)
        ax.set_xlabel(self.vary)
        ax.set_ylabel(f"peak-to-peak {state}")
        return ax


_DEBUG = False

# ---------------------------------------------------------------- helpers

class _Ctx:
    """What a continuation needs about the model: extension, parameter indices, switching functions."""

    def __init__(self, model, vary: str):
        self.m = model
        self.ext = extension_for_model(model)
        self.names = model.param_names
        self.iv = self.names.index(vary)
        self.vary = vary
        self.switch = switching_functions(model)

    def pvec(self, params: Mapping[str, float]) -> np.ndarray:
        return np.array([params[k] for k in self.names], float)


def _measures(m, orb: Orbit) -> tuple[dict, dict, dict]:
    _, u = orb.samples(8)
    lo, hi = u.min(axis=0), u.max(axis=0)
    return ({s: float(hi[i] - lo[i]) for i, s in enumerate(m.states)},
            {s: float(lo[i]) for i, s in enumerate(m.states)},
            {s: float(hi[i]) for i, s in enumerate(m.states)})


def _stability(mu: np.ndarray) -> tuple[bool, int, float, np.ndarray]:
    triv, rest = split_multipliers(mu)
    err = abs(triv - 1.0)
    eps = max(1e-6, 10 * err)
    nun = int(np.sum(np.abs(rest) > 1 + eps))
    return nun == 0, nun, float(err), rest


def _point(ctx: _Ctx, orb: Orbit) -> tuple[BranchPoint, int, np.ndarray]:
    mu = multipliers(ctx.ext, ctx.m, orb)
    stable, nun, err, rest = _stability(mu)
    ptp, lo, hi = _measures(ctx.m, orb)
    return (BranchPoint(float(orb.params[ctx.vary]), float(orb.period), ptp, lo, hi, stable, mu, err, orb),
            nun, rest)


def _zvec(ctx: _Ctx, orb: Orbit) -> np.ndarray:
    return np.concatenate([orb.profile.ravel(), [orb.period, orb.params[ctx.vary]]])


def _from_z(ctx: _Ctx, z: np.ndarray, like: Orbit) -> Orbit:
    n = ctx.m.n
    N = len(z) - 2
    vals = dict(like.params)
    vals[ctx.vary] = float(z[-1])
    return Orbit(vals, like.mesh, like.degree, z[:N].reshape(N // n, n).copy(), float(z[N]))


def _weights(orb: Orbit, n: int) -> np.ndarray:
    return np.concatenate([profile_weights(orb.mesh, orb.degree, n), [1.0, 1.0]])


def _tangent(ctx: _Ctx, orb: Orbit, prev: np.ndarray) -> np.ndarray:
    """Unit tangent (weighted norm) of the branch at ``orb``, oriented along ``prev``."""
    m, d, mesh = ctx.m, orb.degree, orb.mesh
    n = m.n
    Ld = (len(mesh) - 1) * d
    a = assemble(ctx.ext, m, ctx.pvec(orb.params), mesh, d, orb.profile, orb.period, ctx.iv)
    J = a.periodic_matrix(Ld, n)
    prow = phase_row(mesh, d, orb.profile)
    W = _weights(orb, n)
    A = sps.vstack([sps.hstack([J, sps.csc_matrix(a.dP.reshape(-1, 1)),
                                sps.csc_matrix(a.dpar.reshape(-1, 1))]),
                    sps.csc_matrix(np.concatenate([prow, [0.0, 0.0]])[None, :]),
                    sps.csc_matrix((W * prev)[None, :])]).tocsc()
    rhs = np.zeros(A.shape[0])
    rhs[-1] = 1.0
    try:
        t = spla.splu(A).solve(rhs)
    except RuntimeError as e:
        raise OrbitSolveError(f"singular tangent system ({e})") from None
    t /= math.sqrt(float(np.sum(W * t * t)))
    if float(np.sum(W * t * prev)) < 0:
        t = -t
    return t


def _remesh(ctx: _Ctx, orb: Orbit, t: np.ndarray, intervals: int) -> tuple[Orbit, np.ndarray]:
    """Adapt the mesh of ``orb``, correct on it at the same parameter, carry the tangent over."""
    new_mesh = adapt_mesh(orb, intervals, snap=switching_times(ctx.m, orb, ctx.switch))
    y = interpolate_orbit(orb, new_mesh)
    guess = Orbit(dict(orb.params), new_mesh, orb.degree, y, orb.period)
    n = ctx.m.n
    N = orb.profile.size
    tp = Orbit(orb.params, orb.mesh, orb.degree, t[:N].reshape(-1, n), 1.0)
    ty = interpolate_orbit(tp, new_mesh).ravel()
    new, _ = correct(ctx.ext, ctx.m, guess)
    t_new = _tangent(ctx, new, np.concatenate([ty, t[N:]]))
    return new, t_new


def _switch_values(ctx: _Ctx, orb: Orbit) -> list[tuple[float, float]]:
    """(min, max) of each switching function along the orbit (current and delayed states)."""
    if not ctx.switch:
        return []
    s, u = orb.samples(16)
    p = ctx.pvec(orb.params)
    taus = [orb.params[k] for k in ctx.m.delays]
    ud = np.stack([orb(s - tau / orb.period) for tau in taus], axis=1) if taus else \
        np.zeros((len(s), 0, ctx.m.n))
    out = []
    for _, fn in ctx.switch:
        g = fn(u, ud, p)
        out.append((float(g.min()), float(g.max())))
    return out


def _graze_sign(vals: list[tuple[float, float]]) -> list[int]:
    # +1: the switching function keeps one sign along the orbit; -1: it changes sign
    return [1 if lo * hi > 0 else -1 for lo, hi in vals]


# ---------------------------------------------------------------- starts

def _hopf_start(ctx: _Ctx, params: dict, hp, intervals: int, degree: int, amplitude: float | None):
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
            ptp, _, _ = _measures(m, out)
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
            for k, v in perturb.items():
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
    orb, _ = correct(ext, m, Orbit(dict(vals), mesh, degree, y, P))
    for _ in range(2):
        nm = adapt_mesh(orb, snap=switching_times(m, orb))
        orb, _ = correct(ext, m, Orbit(orb.params, nm, degree, interpolate_orbit(orb, nm), orb.period))
    return orb


def orbit_at(model, orb: Orbit, vary: str, value: float) -> Orbit:
    """Newton at the fixed parameter ``vary = value`` from a nearby orbit (no interpolation in the result)."""
    m = _as_model(model)
    vals = dict(orb.params)
    vals[vary] = float(value)
    out, _ = correct(extension_for_model(m), m, Orbit(vals, orb.mesh, orb.degree, orb.profile.copy(),
                                                            orb.period))
    return out


# ---------------------------------------------------------------- continuation

def orbit_branch(model, params: Mapping[str, float] | None = None, vary: str = "v_b",
                 bounds: Sequence[float] = (0.05, 3.0), start="hopf", *, intervals: int = 60,
                 degree: int = 4, step: float = 0.02, max_step: float = 0.25, min_step: float = 1e-5,
                 max_dvalue: float | None = None, max_points: int = 400, adapt: bool = True,
                 max_period: float | None = None, direction: int | None = None,
                 stop_at_fold: bool = False) -> OrbitBranch:
    """Continue a branch of periodic orbits in the parameter ``vary`` over ``bounds``.

    Parameters
    ----------
    model : str or DDEModel
        A compiled model with constant delays (autonomous).
    params : mapping, optional
        The other parameters (defaults otherwise).
    vary : str
        The continuation parameter.
    bounds : (lo, hi)
        The branch ends when the parameter leaves this interval (the last
        point is then corrected exactly onto the bound).
    start : "hopf", float, HopfPoint or Orbit
        ``"hopf"``: the first Hopf point of the equilibrium in ``bounds``; a
        float: the Hopf point at that parameter value (located by
        ``hopf_points``; ValueError when there is none); a ``HopfPoint``
        (checked); an :class:`Orbit` (e.g. from :func:`from_simulation`).
    intervals, degree : int
        Collocation mesh (``L`` intervals, polynomials of ``degree``).
    step, max_step, min_step : float
        Pseudo-arclength steps in the weighted norm.
    max_dvalue : float, optional
        Largest change of the parameter per step (default ``(hi - lo)/25``).
    max_points : int
    adapt : bool
        Adapt the mesh after every point.
    max_period : float, optional
        End the branch when the period exceeds it (default 20 times the
        starting period): the homoclinic or sticking limit.
    direction : +1 or -1, optional
        Initial direction of the parameter for an orbit start (default +1;
        from a Hopf point the branch always leaves towards the side where
        the cycle exists).
    stop_at_fold : bool
        End the branch at its first located fold of cycles (the last point
        of ``points`` is then the one before the fold).

    Returns
    -------
    OrbitBranch

    Raises
    ------
    ValueError
        For an unknown parameter, bad bounds or mesh, a start that is not a
        Hopf point, no Hopf point in ``bounds``, or no orbit found at the start.
    """
    from ..charfun import HopfPoint
    from ..hopf import hopf_points
    m = _as_model(model)
    if vary not in m.param_names:
        raise ValueError(f"vary: model {m.name} has no parameter {vary!r}; known: {', '.join(m.param_names)}")
    try:
        lo, hi = (float(b) for b in bounds)
    except (TypeError, ValueError):
        raise ValueError(f"bounds must be two numbers, got {bounds!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise ValueError(f"bounds must be finite with lo < hi, got {bounds!r}")
    intervals, degree = check_mesh_size(intervals, degree)
    for nm, v in (("step", step), ("max_step", max_step), ("min_step", min_step)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ValueError(f"{nm} must be a number > 0, got {v!r}")
    if not (min_step <= step <= max_step):
        raise ValueError("need min_step <= step <= max_step")
    if not isinstance(max_points, int) or max_points < 2:
        raise ValueError(f"max_points must be an integer >= 2, got {max_points!r}")
    if direction not in (None, 1, -1):
        raise ValueError(f"direction must be +1 or -1, got {direction!r}")
    if len(m.delays) and not m.autonomous:
        raise ValueError(f"model {m.name} is not autonomous: periodic orbits need f(u, ud; p)")
    vals = m.resolve(params)
    ctx = _Ctx(m, vary)
    dvmax = max_dvalue or (hi - lo) / 25
    specials: list[SpecialPoint] = []
    # ---- start
    if isinstance(start, Orbit):
        orb = start
        if orb.params.get(vary) is None or not lo <= orb.params[vary] <= hi:
            raise ValueError(f"start: the orbit's {vary} is outside bounds")
        orb, _ = correct(ctx.ext, m, orb)
        side = direction or 1
        start_info = {"kind": "orbit", "value": float(orb.params[vary])}
    else:
        if isinstance(start, str):
            if start != "hopf":
                raise ValueError(f"start must be 'hopf', a parameter value, a HopfPoint or an Orbit, "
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
            pts = [q for q in hopf_points(m, vals, vary, (v0 - pad, v0 + pad))]
            if not pts:
                raise ValueError(f"start: {vary} = {v0:g} is not a Hopf point of the equilibrium "
                                 "(locate Hopf points with hopf_points)")
            hp = min(pts, key=lambda q: abs(q.value - v0))
        else:
            raise ValueError("start must be 'hopf', a parameter value, a HopfPoint or an Orbit, "
                             f"got {start!r}")
        orb, side, crit = _hopf_start(ctx, vals, hp, intervals, degree, None)
        start_info = {"kind": "hopf", "value": float(hp.value), "omega": float(hp.omega)}
        if crit is not None:
            start_info["criticality"] = crit.kind
        ptp0 = {s: 0.0 for s in m.states}
        specials.append(SpecialPoint("hopf", float(hp.value), 2 * math.pi / hp.omega, ptp0,
                                     {"omega": float(hp.omega)}))
    P0 = orb.period
    max_period = max_period or 20 * P0
    N = orb.profile.size
    prev = np.zeros(N + 2)
    prev[-1] = side
    t = _tangent(ctx, orb, prev)
    if adapt:
        orb, t = _remesh(ctx, orb, t, intervals)
    bp, nun, rest = _point(ctx, orb)
    points = [bp]
    graze = _graze_sign(_switch_values(ctx, orb))
    h = step
    status, reason = "ok", f"reached max_points = {max_points}"
    natural_steps = 0
    while len(points) < max_points:
        z = _zvec(ctx, orb)
        # cap the parameter change and step
        if abs(t[-1]) * h > dvmax:
            h = max(min_step, dvmax / abs(t[-1]))
        new = None
        try:
            new, its = correct(ctx.ext, m, _from_z(ctx, z + h * t, orb), ivary=ctx.iv,
                               plane=(z + h * t, t), ref=orb, maxiter=10)
            t_new = _tangent(ctx, new, t)
            cosang = float(np.sum(_weights(orb, m.n) * t * t_new))
            if cosang < 0.9 and h > min_step * 2:
                raise OrbitSolveError(f"tangent turned too fast (cos = {cosang:.3f})")
        except OrbitSolveError as e:
            new = None
            h *= 0.5
            if _DEBUG:
                print("fail", h, e, orb.params[vary], orb.period)
            if h < 0.05 * step and abs(t[-1]) > 0.05:
                # a corner of the branch (grazing: the profile's direction turns back while the
                # parameter goes on): pseudo-arclength cannot turn it, a natural-parameter step can
                got = _natural_step(ctx, orb, t, dvmax)
                if got is not None:
                    new, t_new, its = got
                    natural_steps += 1
                    h = step
            if new is None:
                if h < min_step:
                    status, reason = "failed", f"corrector failed at the minimum step ({e})"
                    break
                continue
        v_new = float(new.params[vary])
        if not lo <= v_new <= hi:
            # the last point exactly on the bound, by Newton at the fixed parameter
            vb = hi if v_new > hi else lo
            frac = (vb - orb.params[vary]) / (v_new - orb.params[vary])
            guess = _from_z(ctx, z + frac * (_zvec(ctx, new) - z), orb)
            guess.params[vary] = vb
            try:
                last, _ = correct(ctx.ext, m, guess)
                points.append(_point(ctx, last)[0])
            except OrbitSolveError:
                pass
            reason = f"reached the bound {vary} = {vb:g}"
            break
        # ---- special points between orb and new (both on orb's mesh)
        bpn, nun_new, rest_new = _point(ctx, new)
        fold = t[-1] * t_new[-1] < 0
        if fold and its > 0:
            sp_ = _locate(ctx, orb, t, h, "fold", None)
            if sp_ is not None:
                specials.append(sp_)
                if stop_at_fold:
                    reason = "stopped at the first fold of cycles"
                    break
        elif nun_new != nun:
            kind, mu = classify_crossing(rest, rest_new)
            if kind in ("period_doubling", "torus"):
                sp_ = _locate(ctx, orb, t, h, kind, (nun, nun_new))
                if sp_ is not None:
                    specials.append(sp_)
        gz_new = _graze_sign(_switch_values(ctx, new))
        for k, (g0, g1) in enumerate(zip(graze, gz_new)):
            if g0 != g1:
                sp_ = _locate_natural(ctx, orb, new, k)
                if sp_ is not None:
                    specials.append(sp_)
        graze = gz_new
        orb, t = new, t_new
        if adapt:
            try:
                orb, t = _remesh(ctx, orb, t, intervals)
                bpn, nun_new, rest_new = _point(ctx, orb)
            except OrbitSolveError:
                pass
        points.append(bpn)
        nun, rest = nun_new, rest_new
        if start_info["kind"] == "hopf" and len(points) > 3 and max(bpn.peak_to_peak.values()) < \
                1e-3 * max(max(q.peak_to_peak.values()) for q in points):
            reason = "returned to a Hopf point (the amplitude vanished)"
            specials.append(SpecialPoint("hopf", bpn.value, bpn.period, bpn.peak_to_peak))
            break
        if orb.period > max_period:
            reason = (f"the period grows without bound (P = {orb.period:.4g} > {max_period:.4g}): "
                      "homoclinic or sticking limit")
            break
        h = min(max_step, h * (1.4 if its <= 3 else (1.0 if its <= 4 else 0.7)))
    specials.sort(key=lambda s: s.value)
    return OrbitBranch(m.name, vary, {k: v for k, v in vals.items() if k != vary}, start_info, points,
                       specials, status, reason,
                       {"intervals": intervals, "degree": degree, "adapt": adapt,
                        "stop_at_fold": stop_at_fold, "natural_steps": natural_steps})


def _natural_step(ctx: _Ctx, orb: Orbit, t: np.ndarray, dvmax: float):
    """Newton at a fixed parameter a little further along (returns (orbit, tangent, 0) or None)."""
    sgn = 1.0 if t[-1] > 0 else -1.0
    N = orb.profile.size
    for frac in (0.02, 0.005, 0.001):
        dv = sgn * frac * dvmax * 25
        g = _from_z(ctx, _zvec(ctx, orb) + (dv / t[-1]) * t, orb)
        g.params[ctx.vary] = float(orb.params[ctx.vary] + dv)
        for guess in (g, Orbit(dict(orb.params, **{ctx.vary: g.params[ctx.vary]}), orb.mesh, orb.degree,
                               orb.profile.copy(), orb.period)):
            try:
                new, _ = correct(ctx.ext, ctx.m, guess, maxiter=20)
                prev = np.zeros(N + 2)
                prev[-1] = sgn
                return new, _tangent(ctx, new, prev), 0
            except OrbitSolveError:
                continue
    return None


def _locate_natural(ctx: _Ctx, a: Orbit, b: Orbit, k: int) -> SpecialPoint | None:
    """Grazing of switching function ``k`` between orbits ``a`` and ``b``, in the natural parameter."""
    m, iv = ctx.m, ctx.vary
    va, vb = float(a.params[iv]), float(b.params[iv])
    lo0, hi0 = _switch_values(ctx, a)[k]
    lo1, hi1 = _switch_values(ctx, b)[k]
    pick = 0 if lo0 * lo1 <= 0 else 1
    cache: dict[float, Orbit] = {}

    def orbit(v):
        if v not in cache:
            f = (v - va) / (vb - va)
            g = Orbit(dict(a.params, **{iv: v}), a.mesh, a.degree,
                      (1 - f) * a.profile + f * b.profile, (1 - f) * a.period + f * b.period)
            cache[v] = correct(ctx.ext, m, g, maxiter=20)[0]
        return cache[v]

    def fun(v):
        o = a if v == va else (b if v == vb else orbit(v))
        return _switch_values(ctx, o)[k][pick]
    fa, fb = (lo0, lo1) if pick == 0 else (hi0, hi1)
    if fa * fb > 0:
        return None
    try:
        v = illinois(fun, va, fa, vb, fb, xtol=1e-10 * abs(vb - va), ftol=1e-10, maxiter=15)
        o = a if v == va else (b if v == vb else orbit(v))
    except OrbitSolveError:
        return None
    ptp, _, _ = _measures(m, o)
    mu = multipliers(ctx.ext, m, o)
    triv, _ = split_multipliers(mu)
    return SpecialPoint("grazing", float(o.params[iv]), float(o.period), ptp,
                        {"switching_function": ctx.switch[k][0],
                         "trivial_multiplier_error": float(abs(triv - 1))}, o)


def _locate(ctx: _Ctx, orb: Orbit, t: np.ndarray, h: float, kind: str, extra) -> SpecialPoint | None:
    """Locate a special point between ``orb`` (arclength 0) and the next point (arclength ``h``)."""
    m = ctx.m
    z = _zvec(ctx, orb)
    cache: dict[float, tuple] = {}

    def on_branch(s: float):
        if s in cache:
            return cache[s]
        o, _ = correct(ctx.ext, m, _from_z(ctx, z + s * t, orb), ivary=ctx.iv, plane=(z + s * t, t),
                       ref=orb, maxiter=10)
        cache[s] = (o,)
        return cache[s]

    if kind == "fold":
        def fun(s):
            if s == 0.0:
                return float(t[-1])
            o = on_branch(s)[0]
            return float(_tangent(ctx, o, t)[-1])
    elif kind == "grazing":
        k = extra

        def fun(s):
            o = orb if s == 0.0 else on_branch(s)[0]
            lo_, hi_ = _switch_values(ctx, o)[k]
            return lo_ if abs(lo_) < abs(hi_) else -hi_
    else:
        def fun(s):
            o = orb if s == 0.0 else on_branch(s)[0]
            _, rest = split_multipliers(multipliers(ctx.ext, m, o))
            want = rest[np.abs(rest.real) < 0] if False else rest
            if kind == "period_doubling":
                cand = want[(want.real < 0) & (np.abs(want.imag) < 1e-6 * np.abs(want) + 1e-12)]
            else:
                cand = want[np.abs(want.imag) > 1e-6 * np.abs(want)]
            if len(cand) == 0:
                cand = want
            return float(np.abs(cand[np.argmin(np.abs(np.abs(cand) - 1))]) - 1)
    try:
        fa = fun(0.0)
        fb = fun(h)
        if kind == "grazing" and fa * fb > 0:
            # the sign of the nearer extreme flips: use the extreme that crossed
            lo0, hi0 = _switch_values(ctx, orb)[extra]
            lo1, hi1 = _switch_values(ctx, on_branch(h)[0])[extra]
            pick = 0 if lo0 * lo1 < 0 else 1

            def fun(s, pick=pick):      # noqa: F811
                o = orb if s == 0.0 else on_branch(s)[0]
                return _switch_values(ctx, o)[extra][pick]
            fa, fb = fun(0.0), fun(h)
        if fa * fb > 0:
            return None
        s = illinois(fun, 0.0, fa, h, fb, xtol=1e-10 * h, ftol=1e-9, maxiter=15)
        o = on_branch(s)[0] if s != 0.0 else orb
    except OrbitSolveError:
        return None
    ptp, _, _ = _measures(m, o)
    info: dict = {}
    mu = multipliers(ctx.ext, m, o)
    triv, rest = split_multipliers(mu)
    info["trivial_multiplier_error"] = float(abs(triv - 1))
    if kind in ("period_doubling", "torus") and len(rest):
        c = rest[np.argmin(np.abs(np.abs(rest) - 1))]
        info["multiplier_re"], info["multiplier_im"] = float(c.real), float(c.imag)
    if kind == "grazing":
        info["switching_function"] = ctx.switch[extra][0]
    return SpecialPoint(kind, float(o.params[ctx.vary]), float(o.period), ptp, info, o)
