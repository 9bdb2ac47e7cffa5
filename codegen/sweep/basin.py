"""``basin_stability``: random perturbations of an equilibrium on local threads or Dask; ``basin_map``.

The numerics (drawing, classification, margin) are in :mod:`codegen.analysis.basin`;
this module validates the input, distributes chunks of samples (one compiled
``settle`` call per sample, without the GIL) and assembles the
:class:`~codegen.analysis.basin.BasinResult`.  :class:`BasinTask` is the
same computation as a sweep task, so :func:`basin_map` is a :func:`run_sweep`
over a grid (journaled, resumable, on Dask alike).
"""

from __future__ import annotations

import dataclasses
import inspect
import math
import os
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np

from ..analysis.basin import (
    APART,
    BasinAttractor,
    BasinResult,
    draw_perturbations,
    group_cycles,
    match_orbit,
    orbit_candidates,
    perturbation_norm,
    run_ray,
    run_samples,
    wilson_interval,
)
from ..analysis.spectrum import CountNotCertified, count_unstable
from ..model import DDEModel
from ..models import as_model
from ..simulate.equilibrium import equilibrium
from ..simulate.integrate import METHODS, integrate, parse_atol, solver_setup
from ..simulate.settle import settle
from ..simulate.validate import check_grid, check_int, check_mapping, finite_array, positive
from .backends import connect, is_cluster

__all__ = ["BasinTask", "basin_map", "basin_stability"]

HISTORIES = ("constant", "smooth")


def _amplitude(m: DDEModel, amplitude) -> np.ndarray:
    if isinstance(amplitude, Mapping):
        a = np.zeros(m.n)
        for k, v in amplitude.items():
            if k not in m.states:
                raise ValueError(f"unknown state {k!r} in amplitude; states: {', '.join(m.states)}")
            a[m.states.index(k)] = positive(v, f"amplitude[{k!r}]")
        if not np.any(a > 0):
            raise ValueError("amplitude must name at least one state")
        return a
    return np.full(m.n, positive(amplitude, "amplitude"))


def _mapper(workers: int | None, scheduler, connect_timeout: float) -> tuple[Callable, Callable]:
    """``(map, close)``: ``map(fn, [args, ...])`` runs ``fn(*args)`` per item, in order."""
    if scheduler is None:
        w = int(workers) if workers is not None else (os.cpu_count() or 1)
        pool = ThreadPoolExecutor(max_workers=w, thread_name_prefix="basin")
        return (lambda fn, items: list(pool.map(lambda a: fn(*a), items))), pool.shutdown
    client, owned = connect(scheduler, connect_timeout)

    def run(fn, items):
        futs = [client.submit(fn, *a, pure=False) for a in items]
        return client.gather(futs)
    return run, (client.close if owned else (lambda: None))


def _settle_options(m, vals, u_eq, *, t_settle, window, t_max, tol, eq_tol, rtol, atol, method, dt_eval,
                    dt_hist):
    p = np.ascontiguousarray(m.param_vector(vals), dtype=float)
    _, _, atol_arr, meth, _ = solver_setup(m, vals, p, u_eq, 0.0, rtol, parse_atol(atol, m.n), method)
    return dict(t_settle=t_settle, t_max=t_max, window=window, tol=tol, amp_tol=eq_tol, rtol=rtol,
                atol=atol_arr, method=meth, dt_eval=dt_eval, dt_hist=dt_hist)


def _attractor(m, vals, u_eq, d, opts, label, count, cands) -> BasinAttractor:
    """Period and peak-to-peak of every state over one more window of a representative sample."""
    meas, hist = settle(m, vals, (u_eq + d) if not isinstance(d, tuple) else
                        (d[0], u_eq[:, None] + d[1], d[2]), **opts)
    if hist is None:
        return BasinAttractor(label, count, float(meas["period"]), {})
    r = integrate(m, vals, (0.0, opts["window"]), hist, method=opts["method"], rtol=opts["rtol"],
                  atol=opts["atol"], t_eval=np.linspace(0.0, opts["window"], 4001), check_accuracy=False)
    ptp = {s: float(np.ptp(r.y[i])) for i, s in enumerate(m.states)} if r.status == 0 else {}
    return BasinAttractor(label, count, float(meas["period"]), ptp,
                          match_orbit(float(meas["period"]), float(meas["ptp_x"]), cands))


def basin_stability(model: str | DDEModel, params: Mapping[str, float] | None = None, *,
                    perturbations=None, samples: int = 1000, amplitude: float | Mapping[str, float] = 1.0,
                    history: str = "constant", seed: int = 0, t_settle: float = 50.0, window: float = 30.0,
                    t_max: float = 3000.0, tol: float = 1e-3, eq_tol: float = 1e-3, rtol: float = 1e-6,
                    atol=None, method: str = "auto", dt_eval: float = 0.01, dt_hist: float = 0.01,
                    early_stop: bool = True, margin_rays: int = 3, margin_tol: float = 1e-3,
                    cycle_tol: float = 0.02, orbits: Sequence | None = None, workers: int | None = None,
                    scheduler=None, chunk: int | None = None, connect_timeout: float = 5.0) -> BasinResult:
    """Basin stability of the equilibrium: the fraction of random perturbations that return to it.

    Each sample starts from the equilibrium ``u*`` plus a perturbation of its
    past and is settled in one compiled call (:func:`codegen.simulate.settle.settle`):
    a transient of ``t_settle``, then windows of ``window`` until the peak-to-peak
    of the first state over two successive windows is at most ``eq_tol``
    (``equilibrium``, when the final state is also within ``10 eq_tol`` of ``u*``,
    else ``steady``) or changes by at most ``tol`` relative (a cycle, with its
    period), else ``unsettled`` at ``t_max``.  Cycles are grouped by
    peak-to-peak and period (within ``cycle_tol`` relative) into ``cycle0``,
    ``cycle1``, ... by decreasing count.

    Parameters
    ----------
    model : str or DDEModel
    params : mapping, optional
        Parameter overrides (validated by ``model.resolve``).
    perturbations : array (k, n_states), optional
        Explicit constant offsets from ``u*`` (then ``samples``, ``amplitude``,
        ``seed`` are not used and ``history`` must be ``"constant"``).
    samples : int
        Number of random perturbations.
    amplitude : float or dict
        Half-width of the box: one number for every state, or ``{state: A}``
        (states not named stay at the equilibrium).
    history : {"constant", "smooth"}
        ``"constant"``: the past is ``u* + d`` with ``d_i ~ U(-A_i, A_i)``.
        ``"smooth"``: state ``i`` of the past on ``[-tau_max, 0]`` is
        ``u*_i + A_i r_i phi_i(s)``, ``r_i ~ U(0, 1)``, ``phi_i`` a random
        trigonometric polynomial of degree 3 in ``pi s / tau_max`` with
        coefficients ``U(-1, 1)`` scaled to sup-norm 1 (so the same bound
        ``|u_i(s) - u*_i| <= A_i`` holds over the past); without delays, as constant.
    seed : int
        Seed of :func:`numpy.random.default_rng`.
    t_settle, window, t_max, tol, eq_tol : float
        Classification (see above); ``t_max >= t_settle + 2 window``.
    rtol, atol, method, dt_eval, dt_hist
        Integrator settings (see :func:`codegen.integrate`; ``method="auto"`` and the
        default ``atol`` are resolved once, at ``u*``) and sample spacings.
    early_stop : bool
        False: every sample runs to ``t_max`` and is classified by its last
        window only (for benchmarks; no ``unsettled`` then).
    margin_rays : int
        Rays bisected through the nearest escaping samples (0: none).
    margin_tol : float
        Relative width of each ray's final bracket.
    cycle_tol : float
    orbits : sequence, optional
        Continued orbits to match the cycles to: :class:`~codegen.OrbitBranch`
        objects (interpolated at this point), their points, or :class:`~codegen.Orbit`
        objects (:func:`~codegen.analysis.basin.orbit_candidates`).  Samples on a
        "cycle" that matches an *unstable* orbit lingered near it (their
        amplitude looked converged) and are relabelled ``unsettled``.
    workers : int, optional
        Local threads (default ``os.cpu_count()``); not with ``scheduler``.
    scheduler : None, dask.distributed.Client, a cluster or str
        As in :func:`codegen.run_sweep`: chunks of samples run on its workers.
    chunk : int, optional
        Samples per unit of work (default: about four units per worker, at most 64).
    connect_timeout : float

    Returns
    -------
    BasinResult
        Labels, fractions with 95 % Wilson intervals (over all samples: the
        ``unsettled`` and ``failed`` ones are counted apart), attractors, the
        margin (Euclidean norm), status and message.

    Raises
    ------
    ValueError
        For bad input, naming the parameter.  Numerical failures of single
        samples are labelled ``failed`` and reported in ``status``/``message``.

    References
    ----------
    P. J. Menck, J. Heitzig, N. Marwan, J. Kurths, "How basin stability complements
    the linear-stability paradigm", Nature Physics 9 (2013) 89-92.
    """
    m = as_model(model)
    vals = m.resolve(params)
    if history not in HISTORIES:
        raise ValueError(f"history must be one of {', '.join(HISTORIES)}, got {history!r}")
    t_settle = float(finite_array([t_settle], "t_settle")[0])
    if t_settle < 0:
        raise ValueError(f"t_settle must be >= 0, got {t_settle}")
    window = positive(window, "window")
    t_max = positive(t_max, "t_max")
    if t_max < t_settle + 2 * window:
        raise ValueError(f"t_max must be >= t_settle + 2 window = {t_settle + 2 * window:g}, got {t_max:g}")
    tol, eq_tol, rtol = positive(tol, "tol"), positive(eq_tol, "eq_tol"), positive(rtol, "rtol")
    dt_eval, dt_hist = positive(dt_eval, "dt_eval"), positive(dt_hist, "dt_hist")
    margin_tol, cycle_tol = positive(margin_tol, "margin_tol"), positive(cycle_tol, "cycle_tol")
    margin_rays = check_int(margin_rays, "margin_rays", 0)
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    if workers is not None:
        workers = check_int(workers, "workers", 1)
        if scheduler is not None:
            raise ValueError("workers applies to local runs; with a scheduler the cluster's workers are used")
    if scheduler is not None and not isinstance(scheduler, str) and not hasattr(scheduler, "submit") \
            and not is_cluster(scheduler):
        raise ValueError("scheduler must be None, a dask.distributed.Client, a cluster or an address "
                         f"'tcp://HOST:PORT', got {type(scheduler).__name__}")
    if chunk is not None:
        chunk = check_int(chunk, "chunk", 1)
    tau = max((vals[d] for d in m.delays), default=0.0)
    if perturbations is not None:
        if history != "constant":
            raise ValueError("perturbations are constant offsets: history must be 'constant' with them")
        try:
            arr = np.asarray(perturbations, dtype=float) if not isinstance(perturbations, str) else None
        except (TypeError, ValueError):
            arr = None
        if arr is None or arr.ndim != 2 or arr.shape[1] != m.n or arr.shape[0] < 1:
            raise ValueError(f"perturbations must be an array of shape (k, {m.n}) with k >= 1")
        perts = list(finite_array(arr, "perturbations"))
    else:
        samples = check_int(samples, "samples", 1, 10**7, "one simulation each")
        seed = check_int(seed, "seed", 0)
        perts = draw_perturbations(m, _amplitude(m, amplitude), samples, history, seed, tau, dt_hist)
    cands = orbit_candidates(orbits, vals, m.states[0])      # checked before any work
    if (t_max - t_settle) / window > 1e7:   # each window is one pass of the settle loop
        raise ValueError(f"window must be >= (t_max - t_settle) / 1e7 = {(t_max - t_settle) / 1e7:g} "
                         f"(at most 1e7 windows per sample), got {window:g}")
    check_grid(window, dt_eval, "dt_eval", 2 * m.n, "window samples")     # before any sample is run
    check_grid(tau, dt_hist, "dt_hist", 2 * m.n, "history samples")
    u_eq = equilibrium(m, vals)
    opts = _settle_options(m, vals, u_eq, t_settle=t_settle, window=window, t_max=t_max, tol=tol,
                           eq_tol=eq_tol, rtol=rtol, atol=atol, method=method, dt_eval=dt_eval,
                           dt_hist=dt_hist)
    # without early stops every sample runs to t_max and is classified by its last window (the
    # margin rays and the attractors' measures keep them)
    sample_opts = opts if early_stop else {**opts, "tol": 1e-300, "amp_tol": 1e-300}
    settings = {k: (v if not isinstance(v, np.ndarray) else v.tolist()) for k, v in opts.items()}
    settings.update(eq_tol=eq_tol, tol=tol, early_stop=bool(early_stop), history=history,
                    cycle_tol=cycle_tol, margin_tol=margin_tol)
    ref = model if isinstance(model, (str, DDEModel)) else m

    run, close = _mapper(workers, scheduler, positive(connect_timeout, "connect_timeout"))
    try:
        nw = workers or os.cpu_count() or 1
        size = chunk or max(1, min(64, math.ceil(len(perts) / (4 * nw))))
        chunks = [perts[k:k + size] for k in range(0, len(perts), size)]
        recs = [r for part in run(run_samples, [(ref, vals, u_eq, c, sample_opts, eq_tol, not early_stop)
                                                     for c in chunks])
                for r in part]
        labels, norms, t_used = _label(recs, perts, cycle_tol)
        attractors, near_unstable = [], 0
        for lab in sorted({str(s) for s in labels if s.startswith("cycle")}, key=lambda s: int(s[5:])):
            idx = np.nonzero(labels == lab)[0]
            rep = idx[np.argsort([recs[i][1] for i in idx])[len(idx) // 2]]
            a = _attractor(m, vals, u_eq, perts[rep], opts, lab, len(idx), cands)
            if a.orbit is not None and a.orbit["stable"] is False:
                labels[idx] = "unsettled"        # lingered near the unstable cycle: not an attractor
                near_unstable += len(idx)
            else:
                attractors.append(a)
        for k, a in enumerate(attractors):       # renumber by decreasing count
            labels[labels == a.label] = f"cycle{k}"
            a.label = f"cycle{k}"
        attractors.insert(0, BasinAttractor("equilibrium", int(np.sum(labels == "equilibrium")), math.nan,
                                            {s: 0.0 for s in m.states}))
        escaping = [i for i, lab in enumerate(labels) if lab.startswith("cycle") or lab == "steady"]
        try:
            unstable = count_unstable(m, vals) > 0
        except CountNotCertified as e:    # stability unknown: no margin claimed, the result says why
            unstable = None
            settings["count_refused"] = str(e)
        rays = []
        if margin_rays and escaping and unstable is False:
            near = sorted(escaping, key=lambda i: norms[i])[:margin_rays]
            known = [(recs[i][1], recs[i][2]) for i in escaping if recs[i][0] == "cycle"]
            rays = run(run_ray, [(ref, vals, u_eq, perts[i], opts, eq_tol, margin_tol, known, cycle_tol)
                                 for i in near])
        settings["near_unstable_cycle"] = near_unstable
    finally:
        close()
    return _assemble(vals, u_eq, perts, labels, norms, t_used, escaping, rays, attractors, unstable, settings)


def _label(recs, perts, cycle_tol):
    kinds = np.array([r[0] for r in recs], dtype=object)
    norms = np.array([perturbation_norm(d) for d in perts])
    t_used = np.array([r[3] for r in recs])
    labels = kinds.copy()
    cyc = np.nonzero(kinds == "cycle")[0]
    if len(cyc):
        gid = group_cycles(np.array([recs[i][1] for i in cyc]), np.array([recs[i][2] for i in cyc]),
                           cycle_tol)
        for i, g in zip(cyc, gid):
            labels[i] = f"cycle{g}"
    return labels.astype("<U32"), norms, t_used


def _assemble(vals, u_eq, perts, labels, norms, t_used, escaping, rays, attractors, unstable, settings):
    n = len(labels)
    cycles = {str(s) for s in labels if s.startswith("cycle")}
    names = ["equilibrium"] + sorted(cycles, key=lambda s: int(s[5:]))
    names += [s for s in ("steady", *APART) if s in set(labels)]
    fractions = {k: float(np.sum(labels == k)) / n for k in names}
    intervals = {k: wilson_interval(int(np.sum(labels == k)), n) for k in names}
    ret = norms[labels == "equilibrium"]
    margin_samples = float(min(norms[i] for i in escaping)) if escaping else None
    margin = None
    if unstable:
        margin = 0.0
    elif escaping and unstable is False:
        margin = min([r["escaped"] for r in rays] + [margin_samples])
    notes = []
    if unstable is None:
        notes.append(f"the equilibrium's linear stability is not certified ({settings['count_refused']}): "
                     "no margin")
    apart = {k: int(np.sum(labels == k)) for k in APART if np.any(labels == k)}
    if apart:
        notes.append(", ".join(f"{v} {k}" for k, v in apart.items()) + " (counted apart)")
    if settings.get("near_unstable_cycle"):
        notes.append(f"{settings['near_unstable_cycle']} sample(s) on an unstable continued orbit: unsettled")
    stopped = [r["stopped"] for r in rays if r["stopped"]]
    if stopped:
        notes.append(f"{len(stopped)} margin ray(s) stopped at an unclassified step (bracket kept)")
    status = "unstable" if unstable else ("partial" if notes else "ok")
    if unstable:
        notes.insert(0, "the equilibrium is linearly unstable: margin 0")
    if not escaping and unstable is False:
        notes.append(f"no sample left the basin: margin > {float(ret.max()) if len(ret) else 0.0:.6g}")
    offsets = np.array([d[1][:, -1] if isinstance(d, tuple) else d for d in perts], dtype=float)
    return BasinResult(params=dict(vals), equilibrium=u_eq, labels=labels, offsets=offsets, norms=norms,
                       t_used=t_used,
                       fractions=fractions, intervals=intervals, attractors=attractors, margin=margin,
                       margin_samples=margin_samples, returned_max=float(ret.max()) if len(ret) else 0.0,
                       rays=list(rays), status=status, message="; ".join(notes) or "ok", settings=settings)


@dataclasses.dataclass
class BasinTask:
    """Basin stability at each sweep point: a :func:`run_sweep` task (``workers=1`` inside a point).

    ``task(point)`` returns ``fraction`` (of the equilibrium), ``fraction_lo``,
    ``fraction_hi`` (95 % Wilson), ``margin`` (NaN when no sample escaped, 0 when
    the equilibrium is unstable), ``cycles`` (attractors besides the equilibrium),
    ``apart`` (unsettled or failed samples) and ``unstable`` (bool).
    """

    model: str | DDEModel = "friction_lugre"
    params: Mapping[str, float] = dataclasses.field(default_factory=dict)
    samples: int = 200
    amplitude: Any = 1.0
    history: str = "constant"
    seed: int = 0
    options: Mapping[str, Any] = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        m = as_model(self.model)
        self.params = check_mapping(self.params, "params")
        m.resolve(self.params)
        self.samples = check_int(self.samples, "samples", 1, 10**7, "one simulation each")
        _amplitude(m, self.amplitude)
        self.options = check_mapping(self.options, "options")
        known = set(inspect.signature(basin_stability).parameters) - {
            "model", "params", "samples", "amplitude", "history", "seed", "workers", "scheduler"}
        for k in self.options:
            if k not in known:
                raise ValueError(f"unknown option {k!r} in BasinTask options; "
                                 f"known: {', '.join(sorted(known))}")

    @property
    def model_name(self) -> str:
        return self.model.name if isinstance(self.model, DDEModel) else str(self.model)

    def describe(self) -> dict:
        """JSON-serialisable description (identifies the sweep)."""
        amp = ({k: float(v) for k, v in sorted(self.amplitude.items())} if isinstance(self.amplitude, Mapping)
               else float(self.amplitude))
        return {"task": "BasinTask", "model": self.model_name, "samples": self.samples, "amplitude": amp,
                "params": {k: float(v) for k, v in sorted(self.params.items())}, "history": self.history,
                "seed": int(self.seed), "options": {k: self.options[k] for k in sorted(self.options)}}

    def __call__(self, point: Mapping[str, float]) -> dict[str, float]:
        r = basin_stability(self.model, {**self.params, **point}, samples=self.samples,
                            amplitude=self.amplitude, history=self.history, seed=self.seed, workers=1,
                            **self.options)
        lo, hi = r.intervals["equilibrium"]
        return {"fraction": r.fractions["equilibrium"], "fraction_lo": lo, "fraction_hi": hi,
                "margin": math.nan if r.margin is None else float(r.margin),
                "cycles": sum(a.label.startswith("cycle") for a in r.attractors),
                "apart": int(sum(r.count(k) for k in APART)), "unstable": r.status == "unstable"}


def _axis(spec, name: str) -> tuple[str, np.ndarray]:
    try:
        pname, lo, hi, n = spec
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be (parameter, lo, hi, n), got {spec!r}") from None
    lo, hi = float(lo), float(hi)
    n = check_int(n, f"{name}[3] (n)", 1)
    if not (math.isfinite(lo) and math.isfinite(hi)) or (n > 1 and not lo < hi):
        raise ValueError(f"{name} must have finite lo < hi, got {lo}, {hi}")
    return str(pname), np.linspace(lo, hi, n)


def basin_map(model: str | DDEModel, params: Mapping[str, float] | None = None, *, x, y,
              samples: int = 200, amplitude: Any = 1.0, history: str = "constant", seed: int = 0,
              out=None, scheduler=None, workers: int | None = None, progress: bool = False,
              **options):
    """Basin stability over a grid ``x`` by ``y``: a :func:`codegen.run_sweep` of :class:`BasinTask`.

    Parameters
    ----------
    model, params, samples, amplitude, history, seed
        As in :func:`basin_stability` (the same seeded samples at every point).
    x, y : (name, lo, hi, n)
        The grid axes (``n`` points each, ``numpy.linspace``).
    out, scheduler, workers, progress
        As in :func:`codegen.run_sweep` (journal and resume with ``out``; Dask
        with ``scheduler``; one point per thread or worker).
    **options
        Further keywords of :func:`basin_stability` (``t_max``, ``eq_tol``, ...).

    Returns
    -------
    xarray.Dataset
        Dims ``(x name, y name)``; variables as returned by :class:`BasinTask`.
    """
    from .engine import run_sweep
    xn, xs = _axis(x, "x")
    yn, ys = _axis(y, "y")
    if xn == yn:
        raise ValueError(f"x and y must be different parameters, got {xn!r} twice")
    task = BasinTask(model, dict(params or {}), samples, amplitude, history, seed, options)
    return run_sweep(task, {xn: xs, yn: ys}, out=out, scheduler=scheduler, workers=workers,
                     progress=progress)
