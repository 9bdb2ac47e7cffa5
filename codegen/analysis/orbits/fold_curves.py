"""Two-parameter curves of folds of cycles: continuation of the fold extended system, dense output.

The extended system and its Newton are in :mod:`.fold_system`.  A curve is
continued by pseudo-arclength from a located fold (``SpecialPoint.orbit``)
both ways and ends

* at a generalised Hopf point (``generalised_hopf``, from
  :func:`~codegen.analysis.criticality.criticality_along`): the fold's
  amplitude vanishes and the extended system is singular there, so the curve
  stops when it comes within ``gh_tol`` of the point, when it starts to move
  away from it again (it has passed through), or when the corrector fails
  close to it; the point itself closes the curve (``orbits[-1] is None``);
* on the box edge: the last point is a Newton solution with that parameter
  held at the edge value;
* or with a reported failure (``end_kinds`` ``"failed"``, ``"max_points"``,
  ``"generalised_hopf_unlisted"``: the fold's amplitude vanishes, or the curve
  turns back where it is small, away from every given generalised Hopf
  point; the curve stops there all the same).

A start outside the box is continued within a margin around it until the
curve enters the box; only the parts inside the box are kept.

Dense output: between two points the curve is the cubic Hermite interpolant
of the points and their unit tangents (box-scaled coordinates, chord-length
parametrisation).  After tracing, the interpolant's midpoint of every
segment is compared with a Newton solution of the extended system at the
same parameter value; where they differ by more than ``dense_tol`` (box
units) that solution is inserted and both halves are checked again.
``dense_error`` is the largest remaining difference, so reading the curve at
any ``y`` is right to about that (the Hermite error is ``O(h^4)``, the
midpoint is where it is largest).  :meth:`FoldCurve.at` gives Newton points.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ...models import as_model as _as_model
from ...simulate.validate import check_int
from .collocation import Orbit, phase_row
from .fold_system import FoldSystem, null_vector
from .fold_trace import FAIL as _FAIL
from .fold_trace import (
    _fill,
    _hermite_guess,
    _inside,
    _Rec,
    _record,
    _refine,
    _refs,
    _solve_fixed,
    _trace,
)
from .linsolve import one_blas_thread

__all__ = ["FoldCurve", "FoldPoint", "fold_curve", "fold_curves"]



@dataclass
class FoldPoint:
    """A fold of cycles solved by Newton at one fixed parameter value (:meth:`FoldCurve.at`)."""

    x: float
    y: float
    period: float
    peak_to_peak: float
    orbit: Orbit | None = field(repr=False)
    converged: bool = True
    message: str = ""


@dataclass
class FoldCurve:
    """A curve of folds of cycles in the plane ``(x_name, y_name)``.

    Attributes
    ----------
    x, y, period, peak_to_peak : ndarray, shape (n,)
        Points of the curve (peak-to-peak of the first state; 0 at a
        generalised Hopf end).
    ends : list of str
        How the curve ends at its first and at its last point.
    end_kinds : list of str
        The same as ``"generalised_hopf"``, ``"box_edge"``, ``"failed"``,
        ``"generalised_hopf_unlisted"`` or ``"max_points"`` (``"start"`` for a
        one-way curve).
    orbits : list of Orbit or None
        The fold orbit of each point (``None`` at a generalised Hopf end).
    tangent : ndarray, shape (n, 2)
        Unit tangents in box-scaled coordinates (``x / width_x``, ``y / width_y``).
    cycle_side : int
        +1 when the two cycles of the fold exist on the left of the curve's
        direction (normal ``(-t_y, t_x)``), -1 on its right, 0 unknown.
    dense_error : float
        Largest difference (box units) between the Hermite interpolant and
        a Newton point, over the segments checked (see the module docstring).
    """

    x_name: str
    y_name: str
    x: np.ndarray
    y: np.ndarray
    period: np.ndarray
    peak_to_peak: np.ndarray        # of the first state
    ends: list[str] = field(default_factory=list)
    orbits: list = field(default_factory=list, repr=False)
    end_kinds: list[str] = field(default_factory=list)
    tangent: np.ndarray | None = field(default=None, repr=False)
    widths: tuple[float, float] = (1.0, 1.0)
    cycle_side: int = 0
    dense_error: float = math.nan
    _recs: list = field(default_factory=list, repr=False)

    @property
    def complete(self) -> bool:
        """Both ends natural: a generalised Hopf point or the box edge."""
        return all(k in ("generalised_hopf", "box_edge") for k in self.end_kinds)

    def to_json(self) -> dict:
        return {"x": [float(v) for v in self.x], "y": [float(v) for v in self.y],
                "period": [float(v) for v in self.period],
                "peak_to_peak": [float(v) for v in self.peak_to_peak], "ends": self.ends,
                "end_kinds": self.end_kinds, "complete": self.complete, "cycle_side": self.cycle_side,
                "dense_error": None if not math.isfinite(self.dense_error) else float(self.dense_error)}

    # ---- dense output
    def _hermite(self, k: int):
        """Coefficients (4, 2) of the cubic of segment ``k`` in box-scaled coordinates, theta in [0, 1]."""
        wx, wy = self.widths
        p0 = np.array([self.x[k] / wx, self.y[k] / wy])
        p1 = np.array([self.x[k + 1] / wx, self.y[k + 1] / wy])
        c = float(np.hypot(*(p1 - p0)))
        m0, m1 = c * self.tangent[k], c * self.tangent[k + 1]
        # p(th) = a + b th + c th^2 + d th^3
        return np.array([p0, m0, 3 * (p1 - p0) - 2 * m0 - m1, 2 * (p0 - p1) + m0 + m1])

    def dense(self, per_segment: int = 16) -> tuple[np.ndarray, np.ndarray]:
        """The Hermite interpolant sampled ``per_segment`` times per segment: ``(x, y)``."""
        if len(self.x) < 2:
            return self.x.copy(), self.y.copy()
        th = np.arange(per_segment) / per_segment
        V = np.vander(th, 4, increasing=True)
        pts = [V @ self._hermite(k) for k in range(len(self.x) - 1)]
        pts.append(np.array([[self.x[-1] / self.widths[0], self.y[-1] / self.widths[1]]]))
        p = np.vstack(pts)
        return p[:, 0] * self.widths[0], p[:, 1] * self.widths[1]

    def crossings(self, *, y: float | None = None, x: float | None = None) -> list[tuple[float, int, int]]:
        """Where the dense curve crosses ``y = const`` (or ``x = const``).

        Returns a list of ``(other coordinate, segment, side)`` sorted by the
        coordinate, where ``side`` is +1 when the fold's cycles lie towards
        larger values of the other coordinate, -1 towards smaller, 0 unknown.
        """
        if (x is None) == (y is None):
            raise ValueError("give exactly one of x= and y=")
        axis, val = (1, y) if y is not None else (0, x)
        val = float(val) / self.widths[axis]
        out = []
        n = len(self.x)
        for k in range(n - 1):
            C = self._hermite(k)
            lo, hi = min(C[0, axis], C.sum(axis=0)[axis]), max(C[0, axis], C.sum(axis=0)[axis])
            # a cubic can cross without its ends bracketing only by bulging: check the extremes cheaply
            ext = np.abs(C[1:, axis]).sum()
            if not (lo - ext <= val <= hi + ext):
                continue
            roots = np.roots(C[::-1, axis] - np.array([0, 0, 0, val]))
            for r in roots:
                if abs(r.imag) > 1e-9:
                    continue
                th = float(r.real)
                # an end exactly on the line (a Newton point on the box edge) counts
                if not (-1e-9 <= th and (th < 1.0 or (k == n - 2 and th <= 1.0 + 1e-9))):
                    continue
                th = min(max(th, 0.0), 1.0)
                V = np.array([1.0, th, th * th, th ** 3])
                D = np.array([0.0, 1.0, 2 * th, 3 * th * th])
                p, d = V @ C, D @ C
                other = 1 - axis
                # the cycles lie on cycle_side * (-d_y, d_x); its component along the other axis
                nrm = (-d[1], d[0])[other]
                side = int(np.sign(self.cycle_side * nrm)) if self.cycle_side else 0
                out.append((float(p[other] * self.widths[other]), k, side))
        out.sort(key=lambda e: e[0])
        # a root at a shared vertex counts once
        dedup = []
        for e in out:
            if not dedup or abs(e[0] - dedup[-1][0]) > 1e-12 * max(1.0, abs(e[0])):
                dedup.append(e)
        return dedup

    def at(self, *, y: float | None = None, x: float | None = None) -> list[FoldPoint]:
        """Newton-corrected folds where the curve crosses ``y = const`` (or ``x = const``).

        Each crossing of the dense curve seeds Newton on the extended system
        with that parameter held fixed (from the nearer stored point, started
        at the cubic Hermite state of the segment).  A point whose Newton fails is returned with
        ``converged=False`` and the interpolated position.
        """
        axis = 1 if y is not None else 0
        val = float(y if y is not None else x)
        out = []
        for other, k, _ in self.crossings(y=y, x=x):
            cand = sorted((k, k + 1), key=lambda j: abs((self.y if axis else self.x)[j] - val))
            pt = None
            msg = "no stored state to start from"
            for j in cand:
                r = self._recs[j] if j < len(self._recs) else None
                if r is None or r.fs is None:
                    continue
                o = self._recs[k + 1 if j == k else k] if k + 1 < len(self._recs) else None
                try:
                    rec = _solve_fixed(r, axis, val, None if o is None else _hermite_guess(r, o, axis, val))
                    pt = FoldPoint(rec.x, rec.y, rec.period, rec.ptp, rec.orbit, True)
                    break
                except _FAIL as e:
                    msg = str(e)
            if pt is None:
                xy = (other, val) if axis else (val, other)
                pt = FoldPoint(xy[0], xy[1], math.nan, math.nan, None, False, msg)
            out.append(pt)
        return out


# ---------------------------------------------------------------- public

def _check(m, fold_orbit, x, y, step, max_step, max_points, adapt_every, params, margin, dense_tol):
    if not isinstance(fold_orbit, Orbit):
        raise ValueError("fold_orbit must be an Orbit (SpecialPoint.orbit of a fold), "
                         f"got {type(fold_orbit).__name__}")
    for nm, ax in (("x", x), ("y", y)):
        if not (isinstance(ax, (tuple, list)) and len(ax) == 3 and ax[0] in m.param_names):
            raise ValueError(f"{nm} must be (parameter, lo, hi) with a parameter of {m.name}, got {ax!r}")
        try:
            lo, hi = float(ax[1]), float(ax[2])
        except (TypeError, ValueError):
            raise ValueError(f"{nm}: lo and hi must be numbers, got {ax[1:]!r}") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ValueError(f"{nm}: need finite lo < hi, got {ax[1:]!r}")
    if x[0] == y[0]:
        raise ValueError(f"x and y must be two different parameters, got {x[0]!r} twice")
    for nm, v in (("step", step), ("max_step", max_step), ("dense_tol", dense_tol)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
            raise ValueError(f"{nm} must be a number > 0, got {v!r}")
    if step > max_step:
        raise ValueError(f"step must be <= max_step, got step = {step} > max_step = {max_step}")
    if isinstance(margin, bool) or not isinstance(margin, (int, float)) or not (0 <= margin <= 10):
        raise ValueError(f"margin must be a number in [0, 10], got {margin!r}")
    check_int(max_points, "max_points", 2, 10**5, "each point is a corrected orbit")
    check_int(adapt_every, "adapt_every", 1, 10**5)
    base = dict(fold_orbit.params)
    if params is not None:
        if not isinstance(params, Mapping):
            raise ValueError(f"params must be a mapping of parameter values, got {params!r}")
        vals = m.resolve(params)
        for k in params:
            if k in (x[0], y[0]):
                continue
            if not math.isclose(vals[k], base.get(k, math.nan), rel_tol=1e-12, abs_tol=1e-14):
                raise ValueError(f"params: {k} = {vals[k]:g} differs from the fold orbit's {k} = "
                                 f"{base.get(k)!r}; start from a fold located at those parameters")
    return base


def fold_curves(model, fold_orbit: Orbit, x: tuple, y: tuple, *, step: float = 0.02, max_step: float = 0.1,
                max_points: int = 200, adapt_every: int = 5, params: Mapping[str, float] | None = None,
                generalised_hopf: Sequence = (), cycles: Mapping[str, int] | None = None,
                margin: float = 0.25, dense_tol: float = 1e-7, gh_tol: float = 2e-3,
                max_dp: float = 0.04) -> list[FoldCurve]:
    """Continue a fold of cycles in two parameters both ways; the parts of the curve inside the box.

    Parameters
    ----------
    model : str or DDEModel
    fold_orbit : Orbit
        The orbit at a located fold (e.g. ``branch.folds()[0].orbit``).
    x, y : (name, lo, hi)
        The two parameters and the box.
    step, max_step : float
        Pseudo-arclength steps (weighted norm of profile, period and parameters).
    max_points : int
        Points per direction.
    adapt_every : int
        Adapt the mesh after this many points.
    params : mapping, optional
        The other parameters; they must be those of ``fold_orbit`` (checked).
    generalised_hopf : sequence of GeneralisedHopf
        Where the curve may end (:func:`~codegen.analysis.criticality.criticality_along`).
    cycles : mapping, optional
        ``{name: +1 or -1}``: at the start fold, the two cycles exist towards
        larger (+1) or smaller (-1) values of ``name`` (one of ``x``, ``y``;
        from the branch that located the fold).  Sets ``cycle_side``.
    margin : float
        A start outside the box is continued within this fraction of the box
        around it until the curve enters the box.
    dense_tol : float
        Tolerance (box units) of the dense output (see the module docstring).
    gh_tol : float
        Distance (box units) to a generalised Hopf point at which the curve stops.
    max_dp : float
        Largest change of the parameters per step (box units).

    Returns
    -------
    list of FoldCurve
        One curve when the start is inside the box; with a start outside it,
        one per way that enters the box (possibly none).
    """
    return _curves(model, fold_orbit, x, y, 0, step=step, max_step=max_step, max_points=max_points,
                   adapt_every=adapt_every, params=params, generalised_hopf=generalised_hopf,
                   cycles=cycles, margin=margin, dense_tol=dense_tol, gh_tol=gh_tol, max_dp=max_dp)


@one_blas_thread           # small dense pieces (SuperLU's supernodes and solves): threads only cost
def _curves(model, fold_orbit: Orbit, x: tuple, y: tuple, direction: int, *, step, max_step, max_points,
            adapt_every, params, generalised_hopf, cycles, margin, dense_tol, gh_tol=2e-3,
            max_dp=0.04) -> list[FoldCurve]:
    """:func:`fold_curves`; with ``direction`` (+1 or -1) and the start inside the box, only the way
    from the start towards larger (+1) or smaller (-1) ``y`` is traced (one curve from the start)."""
    m = _as_model(model)
    base = _check(m, fold_orbit, x, y, step, max_step, max_points, adapt_every, params, margin, dense_tol)
    if cycles is not None and not (isinstance(cycles, Mapping) and len(cycles) == 1
                                   and next(iter(cycles)) in (x[0], y[0])
                                   and next(iter(cycles.values())) in (1, -1)):
        raise ValueError(f"cycles must be {{{x[0]!r} or {y[0]!r}: +1 or -1}}, got {cycles!r}")
    names = (x[0], y[0])
    box = ((float(x[1]), float(x[2])), (float(y[1]), float(y[2])))
    widths = (box[0][1] - box[0][0], box[1][1] - box[1][0])
    opts = {"step": step, "max_step": max_step, "min_step": 1e-6, "max_points": max_points,
            "adapt_every": adapt_every, "ghs": list(generalised_hopf), "margin": margin, "gh_tol": gh_tol,
            "gh_near": 0.05, "amp_frac": 0.02, "max_dp": max_dp}
    orb = fold_orbit
    fs = FoldSystem(m, names, orb.mesh, orb.degree, base)
    prow = phase_row(orb.mesh, orb.degree, orb.profile)
    z = np.concatenate([orb.profile.ravel(), [orb.period, orb.params[names[0]], orb.params[names[1]]],
                        np.zeros(fs.N + 1)])
    fix = np.zeros_like(z)
    fix[fs.N + 2] = 1.0                      # the first correction at the fold's own y
    try:
        q = null_vector(fs, orb, prow)
        z[fs.N + 3:] = q
        ref = (prow, q.copy(), orb.profile.ravel().copy())
        z, _ = fs.correct(z, (z.copy(), fix), *ref)
        ref = _refs(fs, z)
        t0 = fs.tangent(z, *ref, fix)
    except _FAIL as e:
        o = fs.orbit(z)
        r = _Rec(float(orb.params[names[0]]), float(orb.params[names[1]]), o.period, 0.0, orb)
        c = FoldCurve(names[0], names[1], np.array([r.x]), np.array([r.y]), np.array([orb.period]),
                      np.array([math.nan]), [f"the fold did not converge on the extended system ({e})"] * 2,
                      [orb], ["failed", "failed"], np.zeros((1, 2)), widths)
        return [c]
    start = _record(fs, z, t0, ref)
    pieces: list[tuple[list[_Rec], list[str], list[str]]] = []
    if direction and _inside(start.x, start.y, box):
        # one way: the other half would be traced only to be dropped
        rr, kk, mm, _ = _trace(m, start, direction, names, box, opts)
        if not rr:                           # no tangent at the start: the start alone, with the reason
            rr, kk = [start], "failed"
        return [_finish(rr, ["the start fold", mm], ["start", kk], names, widths, cycles, start, dense_tol)]
    halves = [_trace(m, start, d, names, box, opts) for d in (-1, 1)]
    (ra, ka, ma, sa), (rb, kb, mb, sb) = halves
    if sa and sb:
        pieces.append((ra[::-1] + rb[1:], [ma, mb], [ka, kb]))
    else:
        for rr, kk, mm in ((ra, ka, ma), (rb, kb, mb)):
            if len(rr) >= 2:
                pieces.append((rr, ["entered the box (Newton point on the edge)", mm], ["box_edge", kk]))
    return [_finish(recs, ends, kinds, names, widths, cycles, start, dense_tol)
            for recs, ends, kinds in pieces]


def _finish(recs: list[_Rec], ends, kinds, names, widths, cycles, start: _Rec, dense_tol) -> FoldCurve:
    """The curve of the records ``recs``: tangents, the side of the cycles, the dense output checked."""
    c = FoldCurve(names[0], names[1], np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0), ends, [], kinds,
                  None, widths)
    _fill(c, recs)
    if cycles:
        # the side of the start fold where its cycles are, relative to the curve's normal
        (nm, sgn), = cycles.items()
        k0 = min(range(len(recs)), key=lambda k: math.hypot((recs[k].x - start.x) / widths[0],
                                                              (recs[k].y - start.y) / widths[1]))
        tx, ty = c.tangent[k0]
        nrm = -ty if nm == names[0] else tx
        c.cycle_side = int(np.sign(nrm * sgn))
    c.dense_error = _refine(recs, c, dense_tol, budget=4 * len(recs) + 20)
    return c


def fold_curve(model, fold_orbit: Orbit, x: tuple, y: tuple, *, direction: int = 0, step: float = 0.02,
               max_step: float = 0.1, max_points: int = 200, adapt_every: int = 5,
               params: Mapping[str, float] | None = None, generalised_hopf: Sequence = (),
               cycles: Mapping[str, int] | None = None, margin: float = 0.25,
               dense_tol: float = 1e-7) -> FoldCurve:
    """Continue a fold of cycles in two parameters from a located fold (``SpecialPoint.orbit``).

    The curve ends at a generalised Hopf point of ``generalised_hopf`` (it
    stops there), on the box edge (a Newton point on the edge) or with a
    reported failure; see :func:`fold_curves` for the arguments.

    Parameters
    ----------
    direction : int
        +1 or -1: only the way from the start towards larger (+1) or
        smaller (-1) ``y`` (the way the start's tangent points; a start
        outside the box is traced both ways and the part from it kept); 0:
        both ways, joined into one curve.

    Returns
    -------
    FoldCurve
        The curve through the start (the longest part inside the box when
        the start lies outside it).
    """
    if direction not in (-1, 0, 1) or isinstance(direction, bool):
        raise ValueError(f"direction must be -1, 0 or +1, got {direction!r}")
    cs = _curves(model, fold_orbit, x, y, direction, step=step, max_step=max_step, max_points=max_points,
                 adapt_every=adapt_every, params=params, generalised_hopf=generalised_hopf,
                 cycles=cycles, margin=margin, dense_tol=dense_tol)
    if not cs:
        orb = fold_orbit
        return FoldCurve(x[0], y[0], np.array([float(orb.params[x[0]])]), np.array([float(orb.params[y[0]])]),
                         np.array([orb.period]), np.array([math.nan]),
                         ["the curve from this fold never enters the box"] * 2, [orb], ["failed", "failed"],
                         np.zeros((1, 2)))
    c = max(cs, key=lambda c: len(c.x))
    if direction and len(c.x) > 1 and c.end_kinds[0] != "start":   # traced both ways (start outside)
        x0, y0 = float(fold_orbit.params[x[0]]), float(fold_orbit.params[y[0]])
        k0 = int(np.argmin(np.hypot((c.x - x0) / c.widths[0], (c.y - y0) / c.widths[1])))
        up = (c.y[-1] - c.y[k0]) * direction >= 0 if k0 < len(c.x) - 1 else (c.y[0] - c.y[k0]) * direction < 0
        keep = c._recs[k0:] if up else c._recs[:k0 + 1][::-1]
        i = 1 if up else 0
        c.ends, c.end_kinds = ["the start fold", c.ends[i]], ["start", c.end_kinds[i]]
        _fill(c, list(keep))
        c.cycle_side = -c.cycle_side if not up else c.cycle_side
    return c
