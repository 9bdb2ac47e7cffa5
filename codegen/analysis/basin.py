"""Basin stability of an equilibrium: random perturbations, each settled and classified.

Basin stability (Menck, Heitzig, Marwan & Kurths, Nature Physics 9 (2013) 89) is
the probability that a random perturbation of a given size returns to the
equilibrium.  Each sample runs :func:`~codegen.simulate.settle.settle` (one
compiled call, without the GIL): a transient, then windows until the
peak-to-peak of the first state over two successive windows is below
``eq_tol`` (decayed) or changes by at most ``tol`` relative (a cycle), else
``unsettled`` at ``t_max``.  This module holds the numerics (drawing,
classification, grouping of cycles, Wilson intervals, the margin bisected
along rays); :func:`codegen.sweep.basin.basin_stability` distributes the
samples on threads or Dask and assembles a :class:`BasinResult`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..model import DDEModel
from ..models import as_model
from ..simulate.settle import settle

__all__ = ["BasinAttractor", "BasinResult", "SMOOTH_MODES", "classify", "draw_perturbations", "match_orbit",
           "orbit_candidates", "perturbation_norm", "run_ray", "run_samples", "wilson_interval"]

#: Fourier modes of a random smooth past (``history="smooth"``)
SMOOTH_MODES = 3
#: labels of samples counted apart from every attractor
APART = ("unsettled", "failed")


def wilson_interval(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """95 % Wilson score interval of a binomial fraction ``k / n`` (E. B. Wilson, JASA 22 (1927) 209)."""
    if n <= 0:
        return (0.0, 1.0)
    p = k / n
    d = 1.0 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z / d * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return (max(0.0, c - h), min(1.0, c + h))


def _smooth_shapes(rng: np.random.Generator, n: int, count: int, ts: np.ndarray, tau: float):
    """``count`` random trigonometric polynomials per state on ``ts`` in ``[-tau, 0]``, sup-norm 1."""
    k = np.arange(SMOOTH_MODES + 1)
    arg = np.pi * ts[None, :] / tau                               # half a period of mode 1 over the past
    cos, sin = np.cos(k[:, None] * arg), np.sin(k[:, None] * arg)
    a = rng.uniform(-1.0, 1.0, (count, n, SMOOTH_MODES + 1))
    b = rng.uniform(-1.0, 1.0, (count, n, SMOOTH_MODES + 1))
    y = a @ cos + b @ sin
    dy = (a * k) @ (-sin) * (np.pi / tau) + (b * k) @ cos * (np.pi / tau)
    s = np.max(np.abs(y), axis=2, keepdims=True)
    s = np.where(s > 0, s, 1.0)
    return y / s, dy / s


def draw_perturbations(m: DDEModel, amplitude: np.ndarray, samples: int, history: str, seed: int,
                       tau: float, dt_hist: float) -> list:
    """``samples`` seeded perturbations of the equilibrium's past.

    ``history="constant"``: each state ``i`` offset by ``U(-A_i, A_i)`` (``A_i = 0``:
    unperturbed), a constant past.  ``"smooth"``: state ``i`` of the past on
    ``[-tau, 0]`` is ``A_i r_i phi_i(s)`` with ``r_i ~ U(0, 1)`` and ``phi_i`` a
    random trigonometric polynomial of degree :data:`SMOOTH_MODES` in
    ``pi s / tau`` (coefficients ``U(-1, 1)``) scaled to sup-norm 1, so that
    ``|u_i(s) - u*_i| <= A_i`` over the whole past, as in the constant case.
    Returns arrays (n,) or tuples ``(ts, dy, ddy)`` of deviations (each (n, len(ts))).
    """
    rng = np.random.default_rng(seed)
    n = m.n
    if history == "constant" or tau <= 0:
        return list(rng.uniform(-1.0, 1.0, (samples, n)) * amplitude[None, :])
    ts = np.linspace(-tau, 0.0, max(2, int(math.ceil(tau / dt_hist - 1e-9)) + 1))
    shape, dshape = _smooth_shapes(rng, n, samples, ts, tau)
    r = rng.uniform(0.0, 1.0, (samples, n, 1)) * amplitude[None, :, None]
    return [(ts, shape[j] * r[j], dshape[j] * r[j]) for j in range(samples)]


def perturbation_norm(d) -> float:
    """Euclidean norm of a constant offset; for a past, its largest Euclidean norm over the samples."""
    if isinstance(d, tuple):
        return float(np.max(np.sqrt(np.sum(d[1] ** 2, axis=0))))
    return float(np.sqrt(np.sum(np.asarray(d) ** 2)))


def _history(u_eq: np.ndarray, d, s: float = 1.0):
    if isinstance(d, tuple):
        ts, dy, ddy = d
        return (ts, u_eq[:, None] + s * dy, s * ddy)
    return u_eq + s * np.asarray(d)


def classify(meas: Mapping[str, Any], final, u_eq: np.ndarray, eq_tol: float,
             last_window: bool = False) -> str:
    """The label of one settled sample: ``equilibrium``, ``cycle``, ``steady``, ``unsettled`` or ``failed``.

    A decayed sample (peak-to-peak of the measured state at most ``eq_tol`` over two
    windows) is at the equilibrium when its final state is within ``10 eq_tol`` of
    ``u*`` in every state (relative to ``max(1, |u*_i|)``); a converged amplitude
    without two upward crossings of the mean in the window has no period: ``unsettled``.
    ``last_window`` (no early stops: every sample capped at ``t_max``): the same
    tests on the last window alone.
    """
    if meas["status"] != 0:
        return "failed"
    if meas["capped"] and not last_window:
        return "unsettled"
    if meas["ptp_x"] <= eq_tol:
        far = np.abs(np.asarray(final) - u_eq) > 10 * eq_tol * np.maximum(1.0, np.abs(u_eq))
        return "steady" if np.any(far) else "equilibrium"
    return "cycle" if np.isfinite(meas["period"]) else "unsettled"


def _final_state(hist) -> np.ndarray | None:
    if hist is None:
        return None
    return np.asarray(hist[1][:, -1] if isinstance(hist, tuple) else hist, dtype=float)


def run_samples(model, vals: Mapping[str, float], u_eq: np.ndarray, perts: Sequence, opts: Mapping[str, Any],
                eq_tol: float, last_window: bool = False) -> list[tuple]:
    """Settle and classify each perturbation: ``(kind, ptp, period, t_used, status)`` per sample.

    Module level and given plain data, so that a chunk of samples is one unit of
    work for a thread or a Dask worker.
    """
    m = as_model(model)
    out = []
    for d in perts:
        meas, hist = settle(m, vals, _history(u_eq, d), **opts)
        kind = classify(meas, _final_state(hist), u_eq, eq_tol, last_window)
        out.append((kind, float(meas["ptp_x"]), float(meas["period"]), float(meas["t_used"]),
                    int(meas["status"])))
    return out


def _known(meas, known: Sequence[tuple[float, float]], rel: float) -> bool:
    a, T = meas["ptp_x"], meas["period"]
    return any(abs(a - ka) <= rel * max(a, ka) and abs(T - kT) <= rel * max(T, kT) for ka, kT in known)


def _settle_on(m, vals, u_eq, hist, opts, eq_tol, known, rel) -> str:
    """Classify one start; a cycle that is none of ``known`` (the unstable one, lingered near) is followed on.

    Near the basin boundary a trajectory stays close to the unstable cycle for a
    long time, and its amplitude looks converged; it counts as escaped only on
    reaching one of the attractors the samples found, else it is followed until
    the time integrated reaches ``t_max`` (then ``unsettled``).
    """
    spent = 0.0
    while True:
        meas, nxt = settle(m, vals, hist, **opts)
        spent += meas["t_used"]
        kind = classify(meas, _final_state(nxt), u_eq, eq_tol)
        if kind != "cycle" or _known(meas, known, rel):
            return kind
        if spent + opts["t_settle"] + 2 * opts["window"] > opts["t_max"]:
            return "unsettled"
        hist = nxt


def run_ray(model, vals: Mapping[str, float], u_eq: np.ndarray, d, opts: Mapping[str, Any], eq_tol: float,
            rel_tol: float, known: Sequence[tuple[float, float]], cycle_tol: float) -> dict[str, Any]:
    """Bisect ``s`` in ``[0, 1]`` on the ray ``u* + s d`` (``s = 1`` escapes) to ``rel_tol``.

    ``known``: ``(ptp, period)`` of the cycles the samples reached (an escape
    must end on one of them, within ``cycle_tol``).  Returns the bracket as
    norms ``returned`` (largest ``s`` seen to return) and ``escaped`` (smallest
    ``s`` seen to leave), the bisection steps and, when a step could not be
    classified, ``stopped`` with its label (the bracket so far kept).
    """
    m = as_model(model)
    norm = perturbation_norm(d)
    lo, hi, steps, stopped = 0.0, 1.0, 0, None
    while hi - lo > rel_tol * hi:
        s = 0.5 * (lo + hi)
        kind = _settle_on(m, vals, u_eq, _history(u_eq, d, s), opts, eq_tol, known, cycle_tol)
        steps += 1
        if kind == "equilibrium":
            lo = s
        elif kind in ("cycle", "steady"):
            hi = s
        else:
            stopped = kind
            break
    return {"returned": lo * norm, "escaped": hi * norm, "steps": steps, "stopped": stopped}


@dataclass
class BasinAttractor:
    """One attractor reached by the samples.

    Attributes
    ----------
    label : str
        ``"equilibrium"`` or ``"cycle<k>"`` (``k`` by decreasing count).
    count : int
        Samples that reached it.
    period : float
        Period (NaN for the equilibrium).
    ptp : dict
        Peak-to-peak of every state over one window of a representative sample
        (zeros for the equilibrium).
    orbit : dict or None
        The continued orbit it matches (``period``, ``ptp_x``, ``stable``,
        ``source``; :func:`orbit_candidates`) when one agrees within 2 % in period
        and peak-to-peak of the first state.
    """

    label: str
    count: int
    period: float
    ptp: dict
    orbit: dict | None = None


@dataclass
class BasinResult:
    """Basin stability of an equilibrium at one parameter point.

    Attributes
    ----------
    params : dict
        Every parameter value.
    equilibrium : ndarray, shape (n,)
    labels : ndarray of str, shape (samples,)
        ``"equilibrium"``, ``"cycle<k>"``, ``"steady"`` (another steady state),
        ``"unsettled"`` (not classified by ``t_max``) or ``"failed"`` (the
        integration failed); the last two are counted apart, never in a class.
    offsets : ndarray, shape (samples, n)
        Each perturbation at ``t = 0`` (``u(0) - u*``).
    norms : ndarray, shape (samples,)
        Euclidean norm of each perturbation (of a past: its largest over ``[-tau, 0]``).
    t_used : ndarray, shape (samples,)
        Time integrated per sample.
    fractions, intervals : dict
        Fraction of all samples per label, and its 95 % Wilson interval.
    attractors : list of BasinAttractor
    margin : float or None
        Smallest perturbation norm found to leave the basin: the bisected
        boundary (escaping end) along rays through the nearest escaping samples,
        an upper bound of the true margin.  None when no sample escaped (then
        every sampled norm up to ``returned_max`` returned), or when the
        equilibrium's linear stability could not be certified
        (:class:`codegen.CountNotCertified`; status ``"partial"``, the message
        says why).
    margin_samples : float or None
        Norm of the nearest escaping sample (before bisection).
    returned_max : float
        Largest norm of a sample that returned.
    rays : list of dict
        Per bisected ray: ``returned``/``escaped`` norms, ``steps``, ``stopped``.
    margin_norm : str
        ``"euclidean"``.
    status : str
        ``"ok"``, ``"partial"`` (unsettled or failed samples, or a ray stopped)
        or ``"unstable"`` (the equilibrium is linearly unstable: margin 0).
    message : str
    settings : dict
        The classification settings used.
    """

    params: dict
    equilibrium: np.ndarray
    labels: np.ndarray
    offsets: np.ndarray
    norms: np.ndarray
    t_used: np.ndarray
    fractions: dict
    intervals: dict
    attractors: list
    margin: float | None
    margin_samples: float | None
    returned_max: float
    rays: list = field(default_factory=list)
    margin_norm: str = "euclidean"
    status: str = "ok"
    message: str = ""
    settings: dict = field(default_factory=dict)

    @property
    def samples(self) -> int:
        return len(self.labels)

    def count(self, label: str) -> int:
        """Samples with ``label``."""
        return int(np.sum(self.labels == label))

    def summary(self) -> dict[str, Any]:
        """A JSON-serialisable summary (no per-sample arrays)."""
        return {"params": {k: float(v) for k, v in self.params.items()}, "samples": self.samples,
                "counts": {k: self.count(k) for k in self.fractions},
                "fractions": self.fractions, "intervals": {k: list(v) for k, v in self.intervals.items()},
                "attractors": [{"label": a.label, "count": a.count, "period": a.period, "ptp": a.ptp,
                                "orbit": a.orbit} for a in self.attractors],
                "margin": self.margin, "margin_samples": self.margin_samples,
                "returned_max": self.returned_max, "rays": self.rays, "margin_norm": self.margin_norm,
                "status": self.status, "message": self.message, "settings": self.settings}


def group_cycles(ptp: np.ndarray, period: np.ndarray, rel: float) -> np.ndarray:
    """Group index per cycle sample: neighbours in peak-to-peak order within ``rel`` in both measures.

    Groups are numbered by decreasing size (ties: smaller amplitude first).
    """
    order = np.argsort(ptp, kind="stable")
    gid = np.empty(len(ptp), dtype=int)
    g = -1
    for j, i in enumerate(order):
        if j == 0 or not (abs(ptp[i] - ptp[order[j - 1]]) <= rel * max(ptp[i], ptp[order[j - 1]])
                          and abs(period[i] - period[order[j - 1]]) <= rel * max(period[i],
                                                                               period[order[j - 1]])):
            g += 1
        gid[i] = g
    sizes = np.bincount(gid) if len(gid) else np.zeros(0, int)
    rank = np.argsort(-sizes, kind="stable")
    new = np.empty_like(rank)
    new[rank] = np.arange(len(rank))
    return new[gid] if len(gid) else gid


def orbit_candidates(orbits, vals: Mapping[str, float], state0: str) -> list[dict]:
    """Continued orbits at this parameter point: ``{"period", "ptp_x", "stable", "source"}`` each.

    ``orbits`` holds :class:`~codegen.analysis.orbits.OrbitBranch` objects (interpolated
    linearly in the continuation parameter between the two points that bracket
    its value here; stability when both agree, else None), branch points or
    :class:`~codegen.analysis.orbits.Orbit` objects (stability unknown).
    """
    out: list[dict] = []
    if orbits is None:
        return out
    if hasattr(orbits, "points") and hasattr(orbits, "vary"):
        orbits = [orbits]                                   # one branch
    if isinstance(orbits, (str, bytes, Mapping)) or not hasattr(orbits, "__iter__"):
        raise ValueError(f"orbits must be a sequence of OrbitBranch, branch points or Orbit objects, "
                         f"got {type(orbits).__name__}")
    for k, o in enumerate(orbits):
        if not (hasattr(o, "points") and hasattr(o, "vary")) and not hasattr(o, "period"):
            raise ValueError(f"orbits[{k}] must be an OrbitBranch, a branch point or an Orbit, "
                             f"got {type(o).__name__}")
        if hasattr(o, "points") and hasattr(o, "vary"):
            v = float(vals[o.vary])
            pts = o.points
            for a, b in zip(pts[:-1], pts[1:]):
                if min(a.value, b.value) <= v <= max(a.value, b.value) and a.value != b.value:
                    w = (v - a.value) / (b.value - a.value)
                    out.append({"period": (1 - w) * a.period + w * b.period,
                                "ptp_x": (1 - w) * a.peak_to_peak[state0] + w * b.peak_to_peak[state0],
                                "stable": a.stable if a.stable == b.stable else None,
                                "source": f"branch {k} at {o.vary} = {v:g}"})
        elif hasattr(o, "peak_to_peak") and isinstance(o.peak_to_peak, Mapping):
            out.append({"period": float(o.period), "ptp_x": float(o.peak_to_peak[state0]), "stable": o.stable,
                        "source": f"orbit {k}"})
        else:
            _, u = o.samples()
            out.append({"period": float(o.period), "ptp_x": float(np.ptp(u[:, 0])), "stable": None,
                        "source": f"orbit {k}"})
    return out


def match_orbit(period: float, ptp_x: float, candidates: Sequence[dict], rel: float = 0.02) -> dict | None:
    """The first of ``candidates`` (:func:`orbit_candidates`) within ``rel`` in period and ptp of state 0."""
    for c in candidates:
        if abs(c["period"] - period) <= rel * c["period"] and abs(c["ptp_x"] - ptp_x) <= rel * c["ptp_x"]:
            return dict(c)
    return None
