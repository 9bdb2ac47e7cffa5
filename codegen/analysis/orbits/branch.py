"""Branches of periodic orbits in one parameter: the pseudo-arclength continuation loop.

Unknowns ``z = (profile, period, parameter)``; the corrector adds the plane
``<W (z - z_pred), t> = 0`` to collocation and phase condition, with the
weights ``W`` of :func:`~.collocation.profile_weights` (an approximation of
the L2 norm of the profile) and 1 for the period and the parameter.

One step: predict along the tangent, correct on the last point's mesh, then
correct the new point again on a mesh adapted to itself (switching times
snapped) until its trivial multiplier is within ``trivial_tol`` of 1
(:func:`~.branch_steps.own_mesh`).  Step control: the step grows by 1.4 after
an easy corrector (<= 3 Newton steps), shrinks by 0.7 after a hard one,
halves after a failure, after a tangent that turned too fast, and after a
step that moved a leading nontrivial multiplier by more than
``max_multiplier_change`` (the structure bound: a step never jumps over
grazing or a period-doubling window).  At a corner of the branch (grazing)
pseudo-arclength steps fail and natural-parameter steps, bounded the same
way, pass it.  Between two accepted points a change of the number of
multipliers outside the unit circle, a fold or a grazing is located
(:mod:`.branch_locate`).  Starts in :mod:`.branch_starts`, the records in
:mod:`.branch_data`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from ...models import as_model as _as_model
from ...simulate.validate import check_int, check_real
from .branch_data import BranchPoint, OrbitBranch, SpecialPoint
from .branch_ends import branch_end, hopf_between
from .branch_locate import locate_change, locate_fold, locate_grazing
from .branch_starts import first_orbit, from_simulation, orbit_at
from .branch_steps import (
    TRIVIAL_TOL,
    Ctx,
    carry_tangent,
    evaluate,
    from_z,
    graze_sign,
    natural_step,
    structure_change,
    switch_values,
    tangent,
    weights,
    zvec,
)
from .collocation import OrbitSolveError, check_mesh_size, correct
from .linsolve import one_blas_thread
from .switch import max_antiperiodic
from .switch_loop import (
    FallBack,
    carry_direction,
    collapse_end,
    collapsed,
    evaluate_switched,
    switch_tangent,
)

__all__ = ["BranchPoint", "OrbitBranch", "SpecialPoint", "from_simulation", "orbit_branch", "orbit_at"]


@one_blas_thread
def orbit_branch(model, params: Mapping[str, float] | None = None, vary: str | None = None,
                 bounds: Sequence[float] | None = None, start="hopf", *, intervals: int | None = None,
                 degree: int = 4, step: float = 0.02, max_step: float = 0.25, min_step: float = 1e-5,
                 max_dvalue: float | None = None, max_points: int = 400, adapt: bool = True,
                 max_period: float | None = None, direction: int | None = None,
                 stop_at_fold: bool = False, trivial_tol: float = TRIVIAL_TOL,
                 max_multiplier_change: float = 0.1) -> OrbitBranch:
    """Continue a branch of periodic orbits in the parameter ``vary`` over ``bounds``.

    Parameters
    ----------
    model : str or DDEModel
        A compiled model with constant delays (autonomous).
    params : mapping, optional
        The other parameters (defaults otherwise).
    vary : str, optional
        The continuation parameter; default the model's ``default_vary`` (``v_b`` for
        the friction oscillator), required otherwise.
    bounds : (lo, hi), optional
        The branch ends when the parameter leaves this interval (the last
        point is then corrected exactly onto the bound); default the declared
        ``Param.bounds`` of ``vary``, required otherwise.
    start : "hopf", float, HopfPoint, Orbit or SpecialPoint
        ``"hopf"``: the first Hopf point of the equilibrium in ``bounds``; a
        float: the Hopf point at that parameter value (located by
        ``hopf_points``; ValueError when there is none); a ``HopfPoint``
        (checked); an :class:`Orbit` (e.g. from :func:`from_simulation`);
        a ``SpecialPoint`` of kind ``period_doubling`` or ``branch_point``
        of another branch (with its orbit): branch switching, the branch of
        doubled period or the other branch through the branch point
        (:mod:`.switch`).  A period-doubled branch ends where its two halves
        become equal again (the period doubling at the other end of the
        window), reported as a ``period_doubling`` special point with
        ``info["end_of"]``.
    intervals, degree : int
        Collocation mesh (``L`` intervals, polynomials of ``degree``).
        Default 60, for a period-doubling start twice the intervals of the
        special point's orbit.
    step, max_step, min_step : float
        Pseudo-arclength steps in the weighted norm.
    max_dvalue : float, optional
        Largest change of the parameter per step (default ``(hi - lo)/25``).
    max_points : int
    adapt : bool
        Correct every point on its own adapted mesh (default); without it
        points stay on the mesh of the start and their stability is reported
        only where the trivial multiplier still meets ``trivial_tol``.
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
    trivial_tol : float
        A point is stable or unstable only when its trivial multiplier is
        within this of 1 on its own mesh, else ``"uncertain"``; special
        points are ``located`` to this tolerance, else ``"bracketed"``.
    max_multiplier_change : float
        A step that moves a leading nontrivial multiplier by more than this
        is halved (down to ``min_step``): no step across grazing or a
        period-doubling window.

    Returns
    -------
    OrbitBranch
        Ends (``reason``): a bound (the last point on it), another Hopf
        point (the amplitude vanishes; reported as a special point), the
        branch closing on itself, the period growing without bound,
        ``max_points``, or a corrector failure at ``min_step`` (``status
        "failed"``, the points so far kept).

    Raises
    ------
    ValueError
        For an unknown parameter, bad bounds or mesh, a start that is not a
        Hopf point, no Hopf point in ``bounds``, or no orbit found at the start.
    """
    m = _as_model(model)
    from ..charfun import default_bounds, default_vary  # no friction defaults: the model's own
    vary = default_vary(m, vary)
    bounds = default_bounds(m, vary, bounds)
    if vary not in m.param_names:
        raise ValueError(f"vary: model {m.name} has no parameter {vary!r}; known: {', '.join(m.param_names)}")
    try:
        lo, hi = (float(b) for b in bounds)
    except (TypeError, ValueError):
        raise ValueError(f"bounds must be two numbers, got {bounds!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise ValueError(f"bounds must be finite with lo < hi, got {bounds!r}")
    if intervals is None:
        intervals = (start.orbit.intervals * (2 if start.kind == "period_doubling" else 1)
                     if isinstance(start, SpecialPoint) and start.orbit is not None else 60)
    intervals, degree = check_mesh_size(intervals, degree)
    for nm, v in (("step", step), ("max_step", max_step), ("min_step", min_step)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ValueError(f"{nm} must be a number > 0, got {v!r}")
    if not (min_step <= step <= max_step):
        raise ValueError("need min_step <= step <= max_step")
    check_int(max_points, "max_points", 2, 10**5, "each point is a corrected orbit")
    for nm, v in (("max_period", max_period), ("max_dvalue", max_dvalue)):
        if v is not None:
            check_real(v, nm, 0.0, lo_open=True)
    if not isinstance(max_points, int) or max_points < 2:
        raise ValueError(f"max_points must be an integer >= 2, got {max_points!r}")
    if not (isinstance(trivial_tol, (int, float)) and 0 < trivial_tol < 1):
        raise ValueError(f"trivial_tol must be in (0, 1), got {trivial_tol!r}")
    if not (isinstance(max_multiplier_change, (int, float)) and max_multiplier_change > 0):
        raise ValueError(f"max_multiplier_change must be > 0, got {max_multiplier_change!r}")
    if direction not in (None, 1, -1):
        raise ValueError(f"direction must be +1 or -1, got {direction!r}")
    if len(m.delays) and not m.autonomous:
        raise ValueError(f"model {m.name} is not autonomous: periodic orbits need f(u, ud; p)")
    vals = m.resolve(params)
    ctx = Ctx(m, vary, intervals, float(trivial_tol))
    dvmax = max_dvalue or (hi - lo) / 25
    specials: list[SpecialPoint] = []
    orb, side, start_info = first_orbit(ctx, m, vals, vary, lo, hi, start, direction, intervals, degree,
                                        specials)
    max_period = max_period or 20 * orb.period
    prev = np.zeros(orb.profile.size + 2)
    switched = isinstance(side, tuple)
    if switched:
        # next to the special point the tangent system is nearly singular: the first tangent is the
        # switching direction, and the first steps are a few times the distance from the point
        prev, side = side
        t = switch_tangent(ctx, orb, prev)
        min_step = min(min_step, 1e-2 * start_info["eps"])
    else:
        prev[-1] = side
        t = tangent(ctx, orb, prev)
    lu_own: dict = {}       # the LU of the last own-mesh correction (for the tangent on that mesh)
    ev = evaluate_switched if switched else (lambda c, o, a, _: evaluate(c, o, a, info=lu_own, chord=True))
    try:
        bp, nun, rest = ev(ctx, orb, adapt, t)
    except OrbitSolveError:
        bp, nun, rest = evaluate(ctx, orb, False)
    if bp.orbit is not orb:
        t = carry_direction(ctx, t, orb, bp.orbit) if switched else carry_tangent(ctx, orb, t, bp.orbit)
    orb = bp.orbit
    points = [bp]
    graze = graze_sign(switch_values(ctx, orb))
    h = min(step, 2 * start_info["eps"]) if switched else step
    guard = FallBack(start_info) if switched else None
    dv_nat = 0.5 * dvmax
    dv_cap = dvmax          # the structure bound on the next change of the parameter
    dirv = float(side)      # the direction of travel in the parameter
    status, reason = "ok", f"reached max_points = {max_points}"
    counts = {"natural_steps": 0, "structure_rejections": 0}
    while len(points) < max_points:
        z = zvec(ctx, orb)
        if abs(t[-1]) * h > dv_cap:
            h = max(min_step, dv_cap / abs(t[-1]))
        new, natural = None, False
        try:
            lu_step: dict = {}
            new, its = correct(ctx.ext, m, from_z(ctx, z + h * t, orb), ivary=ctx.iv,
                               plane=(z + h * t, t), ref=orb, maxiter=10, out=lu_step)
            t_new = tangent(ctx, new, t, lu_step)
            cosang = float(np.sum(weights(orb, m.n) * t * t_new))
            if cosang < 0.9 and h > min_step * 2:
                raise OrbitSolveError(f"tangent turned too fast (cos = {cosang:.3f})")
        except OrbitSolveError as e:
            new = None
            h *= 0.5
            if h < 0.05 * step and abs(t[-1]) > 0.05:
                # a corner of the branch (grazing: the profile's direction turns back while the
                # parameter goes on): pseudo-arclength cannot turn it, a natural-parameter step can
                for frac in (1.0, 0.25, 0.05):
                    got = natural_step(ctx, orb, t, frac * min(dv_nat, dv_cap), dirv)
                    if got is not None:
                        (new, t_new), its, natural = got, 0, True
                        break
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
            guess = from_z(ctx, z + frac * (zvec(ctx, new) - z), orb)
            guess.params[vary] = vb
            try:
                last, _ = correct(ctx.ext, m, guess)
                bl, nun_l, rest_l = evaluate(ctx, last, adapt)
                if nun_l != nun:            # a crossing within the last, partial step
                    specials += locate_change(ctx, points[-1], rest, bl, rest_l)
                points.append(bl)
            except OrbitSolveError:
                pass
            reason = f"reached the bound {vary} = {vb:g}"
            break
        if switched and h > 2 * min_step and guard.falls_back(new, orb):
            # the two halves of the orbit became equal in one step: the corrector fell onto the doubled
            # cycle of half the period (it crosses this branch at both ends of a window); halve
            h *= 0.5
            continue
        gz_new = graze_sign(switch_values(ctx, new))
        fold = t[-1] * t_new[-1] < 0 and not natural
        if not natural and not fold and (v_new - float(orb.params[vary])) * t[-1] < 0 and h > min_step:
            # moved against the tangent without turning: the corrector jumped to the other piece of a
            # corner (grazing); halve until natural-parameter steps take over
            h *= 0.5
            continue
        if fold and gz_new != graze:
            # a corner (grazing), not a fold: the profile's direction turns while the parameter goes
            # on; halve until natural-parameter steps take over
            h *= 0.5
            continue
        amp_max = max(max(q.peak_to_peak.values()) for q in points)
        if fold and its > 0 and start_info["kind"] == "hopf" and \
                min(max(np.ptp(o.samples(4)[1], axis=0)) for o in (orb, new)) < 0.05 * amp_max:
            hp = hopf_between(m, vals, vary, float(orb.params[vary]), v_new)
            if hp is not None:
                # the branch reached a Hopf point of the equilibrium (a pseudo-arclength step would be
                # reflected onto the same branch there): it ends
                specials.append(SpecialPoint("hopf", float(hp.value), 2 * math.pi / hp.omega,
                                             {s: 0.0 for s in m.states}, {"omega": float(hp.omega)}))
                reason = f"reached the Hopf point {vary} = {hp.value:.10g}"
                break
        lu_own.clear()
        try:
            bpn, nun_new, rest_new = ev(ctx, new, adapt, t_new)
        except OrbitSolveError:
            bpn, nun_new, rest_new = evaluate(ctx, new, False)
        # ---- the structure bound: a step that moves the multipliers too far is halved
        dmu = structure_change(rest, rest_new)
        if dmu > max_multiplier_change and not fold:
            small = (dv_nat * (0.5 if natural else 1.0) < 1e-9 * max(1.0, abs(v_new))) if natural \
                else h < 4 * min_step
            if not small:
                counts["structure_rejections"] += 1
                if natural:
                    dv_nat = 0.5 * abs(v_new - float(orb.params[vary]))
                else:
                    h *= 0.5
                continue
        dv_step = abs(v_new - float(orb.params[vary]))
        if natural:
            counts["natural_steps"] += 1
            h = step
        if dv_step > 0:
            dirv = math.copysign(1.0, v_new - float(orb.params[vary]))
        # the next step moves the multipliers by about max_multiplier_change / 2 at the present rate,
        # and the parameter by at most twice this step's change (from a tiny step near grazing, the
        # steps grow back gradually: a multiplier that leaves the unit circle and returns within one
        # step is not missed)
        dv_cap = min(dvmax, 2 * max(dv_step, 1e-12 * max(1.0, abs(v_new))),
                     0.5 * max_multiplier_change * dv_step / max(dmu, 1e-300))
        # ---- special points between orb and new (each on its own mesh)
        new_orb = bpn.orbit
        if fold and its > 0:
            sp_ = locate_fold(ctx, orb, t, h)
            end = None if sp_ is None else collapse_end(
                ctx, sp_, start_info, max(max_antiperiodic(q.orbit) for q in points))
            if end is not None:
                reason, sp_ = end
                specials.append(sp_)
                break
            if sp_ is not None:
                specials.append(sp_)
                if stop_at_fold:
                    reason = "stopped at the first fold of cycles"
                    break
        elif nun_new != nun:
            specials += locate_change(ctx, points[-1], rest, bpn, rest_new)
        for k, (g0, g1) in enumerate(zip(graze, gz_new)):
            if g0 != g1:
                sp_ = locate_grazing(ctx, orb, points[-1].multipliers, new_orb, bpn.multipliers, k)
                if sp_ is not None:
                    specials.append(sp_)
        graze = gz_new
        if natural:
            # past a corner the tangent is oriented by the direction of travel in the parameter alone
            e = np.zeros(new_orb.profile.size + 2)
            e[-1] = dirv
            t_new = tangent(ctx, new_orb, e)
        elif new_orb is not new:
            tc = carry_tangent(ctx, new, t_new, new_orb, lu_own if lu_own else None)
            # on the orbit's own mesh (a short stick phase resolved) the profile part of the tangent can
            # change a lot; the direction of travel in the parameter is the one seen on the branch mesh
            t_new = -tc if tc[-1] * t_new[-1] < 0 and abs(t_new[-1]) > 0.1 else tc
        orb, t = new_orb, t_new
        points.append(bpn)
        nun, rest = nun_new, rest_new
        end = (collapsed(ctx, start_info, points) if switched else None) or \
            branch_end(m, vals, vary, start_info, points, max_period)
        if end is not None:
            reason, sp_ = end
            if sp_ is not None:
                specials.append(sp_)
            break
        if not natural:
            h = min(max_step, h * (1.4 if its <= 3 else (1.0 if its <= 4 else 0.7)))
        dv_nat = min(0.5 * dvmax, 2 * dv_nat)
    specials.sort(key=lambda s: s.value)
    return OrbitBranch(m.name, vary, {k: v for k, v in vals.items() if k != vary}, start_info, points,
                       specials, status, reason,
                       {"intervals": intervals, "degree": degree, "adapt": adapt, "trivial_tol": trivial_tol,
                        "stop_at_fold": stop_at_fold, **counts})
