"""Bifurcation diagrams by simulation: continuation of the attractor up and down one parameter."""

from __future__ import annotations

import math
import threading
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import TYPE_CHECKING, Any

import numpy as np

from ..model import DDEModel
from ..models import as_model
from ..simulate.equilibrium import equilibrium, state_offsets
from ..simulate.validate import check_grid, check_mapping, positive
from .dataset import annotate
from .describe import canonical, import_xarray, package_version
from .points import cover, settle_point, unstable_count
from .progress import Progress

if TYPE_CHECKING:  # pragma: no cover
    import xarray

__all__ = ["bifurcation_sweep"]


def _segment_count(segments, n: int, parallel: bool) -> int:
    if segments is None:
        # one segment per direction: the sequential sweep's numbers to the digit (each point is
        # one compiled call without the GIL, so the two chains already run side by side)
        return 1
    if not isinstance(segments, int) or isinstance(segments, bool) or not 1 <= segments <= n:
        raise ValueError(f"segments must be an integer in [1, {n}] (the number of values), got {segments!r}")
    return segments


def _agree(a: dict, b: dict, tol: float, amp_tol: float) -> bool:
    """Two converged results at one point describe the same attractor (to the convergence tolerance)."""
    if a["status"] != 0 or b["status"] != 0 or a["capped"] or b["capped"]:
        return False
    pa, pb = a["ptp_x"], b["ptp_x"]
    return max(pa, pb) <= amp_tol or abs(pa - pb) <= 2 * tol * max(pa, pb)


def _run_segments(m: DDEModel, all_vals: list[dict], pert: np.ndarray, dirs: list[str], nseg: int,
                  workers: int, opts: dict, tick=None, unstable: list[int] | None = None) -> list[list[dict]]:
    """Coarse chains through the segment starts, the segments, the junction checks (see bifurcation_sweep).

    ``tick()``, if given, is called once per point of the first pass (``len(dirs) * n`` calls in
    all); the junction checks that recompute points after it are not counted."""
    tick = tick if tick is not None else (lambda: None)
    n = len(all_vals)
    unstable = unstable if unstable is not None else [-1] * n
    taus = [max((v[d] for d in m.delays), default=0.0) for v in all_vals]
    cuts = [round(k * n / nseg) for k in range(nseg)]
    rows = {d: [None] * n for d in dirs}
    # per direction, the segments kept so far as [first, end) positions along the direction, the
    # history at each segment's end, and which segments are done
    segs: dict[str, list[tuple[int, int]]] = {d: [] for d in dirs}
    final: dict[str, list] = {d: [] for d in dirs}
    seg_done: dict[str, list[bool]] = {d: [] for d in dirs}
    next_junction = dict.fromkeys(dirs, 1)
    running = dict.fromkeys(dirs, False)
    lock = threading.Lock()

    def order(d: str) -> list[int]:
        return list(range(n)) if d == "up" else list(range(n - 1, -1, -1))

    def point(d: str, j: int, past):
        # the previous point's past, extended to this point's largest delay (a sweep along a delay)
        hist = equilibrium(m, all_vals[j]) + pert if past is None else cover(past, taus[j])
        return settle_point(m, all_vals[j], hist, opts, unstable[j])

    def junction(d: str, k: int) -> None:
        """Continue segment k - 1's end into segment k until it agrees with what is there."""
        idx = order(d)
        hist = final[d][k - 1]
        first, end = segs[d][k]
        for pos in range(first, end):
            res, hist = point(d, idx[pos], hist)
            same = _agree(res, rows[d][idx[pos]], opts["tol"], opts["amp_tol"])
            rows[d][idx[pos]] = res
            if same:
                break
        else:
            final[d][k] = hist

    # Junction k needs segments k - 1 and k and junction k - 1 done: it runs on the worker that
    # completes the last of them, so junctions overlap the remaining segments; its inputs are
    # fixed by then, so the results do not depend on the order in which the workers finish.
    def junctions(d: str) -> None:
        while True:
            with lock:
                k = next_junction[d]
                if running[d] or k >= len(segs[d]) or not (seg_done[d][k - 1] and seg_done[d][k]):
                    return
                running[d] = True
            try:
                junction(d, k)
            finally:
                with lock:
                    running[d] = False
                    next_junction[d] = k + 1

    def segment(d: str, k: int, hist) -> None:
        idx = order(d)
        first, end = segs[d][k]
        for pos in range(first + 1, end):
            rows[d][idx[pos]], hist = point(d, idx[pos], hist)
            tick()
        with lock:
            final[d][k] = hist
            seg_done[d][k] = True
        junctions(d)

    def coarse(d: str, submit) -> None:
        """The segment starts in a chain; a start whose point is capped or failed is dropped (a
        slow transient there depends on the past, so a junction could not agree): the segment
        before runs through it."""
        idx = order(d)
        hist = None
        first, first_res, first_hist = 0, None, None
        for k in range(nseg + 1):
            if k < nseg:
                res, hist = point(d, idx[cuts[k]], hist)
                if k == 0:
                    first_res, first_hist = res, hist
                    continue
                if res["capped"] or res["status"] != 0:
                    continue
            end = cuts[k] if k < nseg else n
            with lock:
                kk = len(segs[d])
                segs[d].append((first, end))
                final[d].append(None)
                seg_done[d].append(False)
            rows[d][idx[first]] = first_res
            tick()
            submit(segment, d, kk, first_hist)
            if k < nseg:
                first, first_res, first_hist = cuts[k], res, hist

    if workers == 1:
        for d in dirs:
            coarse(d, lambda fn, *a: fn(*a))
    else:
        with ThreadPoolExecutor(max_workers=workers, thread_name_prefix="bifurcation") as pool:
            futures = []

            def submit(fn, *a):
                futures.append(pool.submit(fn, *a))

            heads = [pool.submit(coarse, d, submit) for d in dirs]
            for f in heads:
                f.result()
            for f in list(futures):   # every segment is submitted once the coarse chains are done
                f.result()
    assert all(next_junction[d] >= len(segs[d]) for d in dirs)
    return [rows[d] for d in dirs]


def bifurcation_sweep(model: str | DDEModel, params: Mapping[str, float] | None, vary: str,
                      values: Sequence[float], *, direction: str = "both", t_settle: float = 50.0,
                      t_max: float = 1000.0, window: float = 20.0, tol: float = 1e-2,
                      amp_tol: float = 1e-6, perturb: Mapping[str, float] | None = None,
                      rtol: float = 1e-6, atol: float = 1e-9, method: str = "auto",
                      dt_eval: float = 0.01, parallel: bool = True,
                      segments: int | None = None, workers: int = 2, progress: bool = True,
                      progress_leave: bool = True) -> xarray.Dataset:
    """Continuation of the attractor in one parameter, sweeping up and down (hysteresis).

    Each direction starts at its first value (the lowest for ``up``, the
    highest for ``down``) from the equilibrium plus ``perturb`` as constant
    past.  Each later point continues from the previous point's final
    trajectory: the last ``max delay`` time units of its dense output, as
    history samples with exact derivatives, shifted to end at ``t = 0`` (a
    constant past would only approximate the continuation of a DDE).

    At every point the model is integrated for ``t_settle``, then in windows of
    ``window`` time units; it stops when the peak-to-peak of the first state
    over two successive windows differs by at most ``tol`` relative, or both
    are at most ``amp_tol`` (an equilibrium), or when the next window would
    exceed ``t_max`` (then ``capped`` is True).  The measures are those of the
    last window.  A failed integration records its status (measures NaN) and
    the next point restarts from the equilibrium plus ``perturb``.  Any parameter may
    be swept, a delay included: when the next point's largest delay is longer, the
    past handed on is extended backwards (by whole periods of a measured cycle, else
    held at its earliest value; :func:`codegen.sweep.points.cover`).

    A point is never settled on an unstable equilibrium: where the linear count
    (``unstable_roots``) is positive, the equilibrium shortcut (two windows below
    ``amp_tol``) does not end the point; it goes on until the grown oscillation
    converges and stops growing over successive windows, or is ``capped``
    (:func:`codegen.sweep.points.settle_point`).

    Parallel work: each direction is split into ``segments`` runs of
    consecutive values.  A coarse pass continues each direction through the
    first value of every segment (each from the previous segment's first
    value, by the same rules; a first value whose point is capped or failed,
    a slow transient that depends on the past, is dropped and the segment
    before runs through it); segment ``k`` then continues from the coarse
    state at its first value through the rest of its values, exactly as the
    sequential sweep does.  The coarse chains and the segments run on
    ``workers`` threads (a segment starts as soon as its coarse state is
    known; each point is one compiled call, :func:`codegen.simulate.settle.settle`,
    without the GIL).  With one segment per direction this is the sequential
    sweep.  With more, each junction is checked as soon as the segments on
    both sides are done:
    the end state of segment ``k - 1`` is continued into segment ``k``, point
    after point, replacing its results, until a point agrees with the one
    already there (both converged, amplitudes within ``2 tol``); only then
    is the rest of segment ``k`` kept.  So each point either is what the
    sequential sweep computes or follows a point where both chains sit on
    the same attractor: where the attractor is unique the measures agree
    with the sequential sweep to the convergence tolerance, and slow
    transients near a bifurcation (capped points) and jumps between
    coexisting attractors (hysteresis) are recomputed in sequence.  Results
    depend on ``segments`` only, never on ``parallel`` or ``workers``.

    Parameters
    ----------
    model : str or DDEModel
    params : mapping or None
        Fixed parameter overrides.
    vary : str
        The continuation parameter.
    values : 1-D array
        Its values (distinct; sorted ascending in the result).
    direction : {"both", "up", "down"}
    t_settle, t_max, window : float
        Transient before the first window, cap on the time per point
        (``t_settle + 2 window <= t_max``), window length (>= the largest delay).
    tol, amp_tol : float
        Relative convergence tolerance on the peak-to-peak amplitude, and the
        amplitude below which the motion counts as an equilibrium.
    perturb : mapping, optional
        Offsets from the equilibrium at the start of each direction, by state
        (default ``{first state: 0.05}``).
    rtol, atol, method
        Integrator settings (see :func:`codegen.integrate`).
    dt_eval : float
        Sample spacing over the measured window and of the history samples.
    parallel : bool
        Run on ``workers`` threads (else one after the other).
    segments : int, optional
        Segments per direction (>= 1, at most the number of values).  Default
        one: the up and down chains (on two threads when ``parallel``), identical
        to the sequential sweep.
    workers : int
        Threads when ``parallel`` (>= 1).
    progress : bool
        Show a progress bar (tqdm, one step per point and direction) on
        stderr; it is only drawn when stderr is a terminal.
    progress_leave : bool
        Keep the finished bar on screen (False when the sweep runs inside a
        longer job with a bar of its own).

    Returns
    -------
    xarray.Dataset
        Dims ``("direction", vary)``, coordinates ``direction`` (``"up"``,
        ``"down"``, as requested) and ``vary`` (ascending).  Variables:
        ``ptp_x`` (peak-to-peak of the first state), ``max_abs_v`` (max ``|x'|``
        of the first state, from the dense output), ``stick_fraction``
        (fraction of samples with ``v_b - x' <= 0``; NaN without a parameter
        ``v_b``), ``period`` (upward crossings of the mean; NaN for an
        equilibrium), ``capped`` (bool), ``t_used`` (time integrated at the
        point), ``status`` (int32, 0 on success); ``unstable_roots`` (dim ``vary``
        only, int32: the equilibrium's characteristic roots in the right half-plane,
        :func:`codegen.count_unstable`, -1 where not computable).  Attributes: ``model``,
        ``vary``, ``param_<name>`` of the fixed parameters, ``settings``
        (JSON), ``codegen_version``.
    """
    xr = import_xarray()
    m = as_model(model)
    base = check_mapping(params, "params")
    if vary not in m.param_names:
        raise ValueError(f"unknown parameter {vary!r} for vary; known: {', '.join(m.param_names)}")
    try:
        vs = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise ValueError("values must be an array of real numbers") from None
    if vs.ndim != 1 or vs.size == 0:
        raise ValueError(f"values must be a non-empty 1-D array, got shape {vs.shape}")
    if not np.all(np.isfinite(vs)) or len(np.unique(vs)) != vs.size:
        raise ValueError("values must be finite and distinct")
    vs = np.sort(vs)
    if direction not in ("both", "up", "down"):
        raise ValueError(f"direction must be 'both', 'up' or 'down', got {direction!r}")
    dirs = ["up", "down"] if direction == "both" else [direction]
    t_settle = float(t_settle)
    if not (math.isfinite(t_settle) and t_settle >= 0):
        raise ValueError(f"t_settle must be >= 0, got {t_settle!r}")
    window = positive(window, "window")
    t_max = positive(t_max, "t_max")
    if t_settle + 2 * window > t_max * (1 + 1e-12):
        raise ValueError(f"t_max must be >= t_settle + 2 window = {t_settle + 2 * window:g}, got {t_max:g}")
    tol = positive(tol, "tol")
    amp_tol = positive(amp_tol, "amp_tol")
    dt_eval = positive(dt_eval, "dt_eval")
    pert = state_offsets(m, perturb if perturb is not None else {m.states[0]: 0.05}, "perturb")
    all_vals = [m.resolve({**base, vary: float(q)}, scope="equilibrium") for q in vs]
    for vals in all_vals:
        tau = max((vals[d] for d in m.delays), default=0.0)
        if window < tau:
            raise ValueError(f"window must be >= the largest delay ({tau:g}), got {window:g}")
    check_grid(window, dt_eval, "dt_eval", 2 * m.n, "window samples")
    opts = dict(t_settle=t_settle, t_max=t_max, window=window, tol=tol, amp_tol=amp_tol,
                rtol=positive(rtol, "rtol"), atol=positive(atol, "atol"), method=method, dt_eval=dt_eval,
                dt_hist=dt_eval)

    if not isinstance(workers, int) or isinstance(workers, bool) or workers < 1:
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    if not isinstance(progress, (bool, np.bool_)):
        raise ValueError(f"progress must be True or False, got {progress!r}")
    nseg = _segment_count(segments, len(vs), bool(parallel))
    bar = Progress(len(dirs) * len(vs), 0, bool(progress), desc=f"bifurcation sweep in {vary}",
                   leave=progress_leave)
    unstable = [unstable_count(m, vals) for vals in all_vals]
    try:
        rows = _run_segments(m, all_vals, pert, dirs, nseg, workers if parallel else 1, opts,
                             tick=bar.update, unstable=unstable)
    finally:
        bar.close()
    names = ["ptp_x", "max_abs_v", "stick_fraction", "period", "capped", "t_used", "status"]
    data = {}
    for k in names:
        a = np.array([[r[k] for r in row] for row in rows])
        a = a.astype(bool) if k == "capped" else a.astype(np.int32) if k == "status" else a.astype(float)
        data[k] = (("direction", vary), a)
    data["unstable_roots"] = ((vary,), np.array(unstable, dtype=np.int32))
    fixed = {k: float(v) for k, v in m.resolve(base).items() if k != vary}
    attrs: dict[str, Any] = {"model": m.name, "vary": vary}
    attrs.update({f"param_{k}": fixed[k] for k in sorted(fixed)})
    attrs["settings"] = canonical({**opts, "perturb": dict(zip(m.states, pert.tolist())),
                                    "direction": direction})
    attrs["codegen_version"] = package_version()
    ds = xr.Dataset(data, coords={"direction": ("direction", np.array(dirs)), vary: (vary, vs)},
                    attrs=attrs)
    ds["direction"].attrs["long_name"] = "continuation direction (up: from the lowest value)"
    return annotate(ds, m)
