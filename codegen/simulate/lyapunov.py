"""``lyapunov_exponents``: the leading Lyapunov exponents of a DDE, compiled and stiff.

The variational equations ``w' = J(t) w + sum_k Jd_k(t) w(t - T_k)`` of ``n``
tangent vectors are integrated beside the solution in C (``csrc/dde_tangent.c``)
with the compiled ``jac_u``/``jac_ud`` kernels and the same method as the
solution (RODAS4 by default: the tangent system is as stiff as the system;
its Jacobian uses the emitted second-derivative kernel).  The tangent
histories are carried in the integrator's history; every ``interval`` the
tangent segments on ``[t - T_max, t]`` are orthonormalised by modified
Gram–Schmidt in ``L2(t - T_max, t)`` and the log-norms recorded.  This module
discards the transient and turns the records into exponents with a
block-average error estimate.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

from ..build.extension import extension_for_model
from ..model import DDEModel
from ..models import as_model
from .equilibrium import state_scales
from .history import convert_history
from .integrate import parse_atol
from .result import STATUS
from .validate import C_INT_MAX, check_int, check_memory, check_real, check_span, positive

__all__ = ["LyapunovResult", "lyapunov_exponents", "MAX_EXPONENTS_PER_STATE"]

#: The tangent vectors start from ``e_i cos(k pi (t0 - s)/T_max)``, ``k < 32``:
#: more than 32 exponents per state are not asked of the history discretisation.
MAX_EXPONENTS_PER_STATE = 32


@dataclass(frozen=True)
class LyapunovResult:
    """Lyapunov exponents and their error estimate.

    Attributes
    ----------
    exponents : ndarray, shape (n,)
        The ``n`` leading exponents, in decreasing order of the Gram–Schmidt
        (so in decreasing order up to their errors).
    stderr : ndarray, shape (n,)
        Standard error of each exponent from ``blocks`` block averages
        (standard deviation of the block means over ``sqrt(blocks)``).
    t_averaged : float
        Length of the averaging window (after the transient).
    blocks : int
        Number of blocks of the error estimate.
    t_renorm : ndarray, shape (r,)
        Times of all renormalisations (transient included).
    log_norms : ndarray, shape (r, n)
        Log-norms of the tangent vectors at each renormalisation.
    status : int
        0 on success; < 0 when the integration failed (the exponents are then
        those of the part computed, ``nan`` if none).
    message : str
        Status message of the integration.
    nsteps, nfev, njev : int
        Work counters of the augmented integration.
    rtol : float
        Relative tolerance of the run.
    accuracy : str
        ``"not checked"``; with ``check_accuracy``: ``"met"`` (the change under a ten
        times tighter tolerance is within 3 standard errors of the difference),
        ``"not met"`` (``status = 1``), or ``"failed"`` (the tighter run failed: its
        message is in ``accuracy_message``).
    exponents_tight, stderr_tight : ndarray, shape (n,) or None
        The exponents of the tighter run (``rtol/10``, ``atol/10``) and their errors.
    tolerance_change : ndarray, shape (n,) or None
        ``exponents - exponents_tight``: what the tolerance alone moves (beside
        ``stderr``, what the finite average leaves).
    accuracy_message : str
        How the check came out, in words.
    """

    exponents: np.ndarray
    stderr: np.ndarray
    t_averaged: float
    blocks: int
    t_renorm: np.ndarray
    log_norms: np.ndarray
    status: int
    message: str
    nsteps: int
    nfev: int
    njev: int
    rtol: float = math.nan
    accuracy: str = "not checked"
    exponents_tight: np.ndarray | None = None
    stderr_tight: np.ndarray | None = None
    tolerance_change: np.ndarray | None = None
    accuracy_message: str = ""

    @property
    def success(self) -> bool:
        """True when the integration reached the end of the span (``status`` 0 or 1)."""
        return self.status in (0, 1)

    def to_dict(self) -> dict:
        """JSON-ready summary (strict JSON: a value that could not be computed is ``None``).

        Keys: ``exponents``, ``stderr``, ``t_averaged``, ``blocks``, ``status``, ``status_name``,
        ``message``, ``nsteps``, ``rtol``, ``accuracy``, ``accuracy_message``, ``exponents_tight``,
        ``stderr_tight``, ``tolerance_change`` (None when not checked), and ``notes`` saying why
        an entry is None.
        """
        def num(x):
            return float(x) if math.isfinite(x) else None

        def vec(a):
            return None if a is None else [num(float(x)) for x in a]

        notes = []
        if not np.all(np.isfinite(self.exponents)):
            notes.append("exponents None: fewer than two renormalisations after the transient "
                         f"({self.message})")
        if not np.all(np.isfinite(self.stderr)):
            notes.append("stderr None: fewer than two blocks to estimate it from")
        return {"exponents": vec(self.exponents), "stderr": vec(self.stderr),
                "t_averaged": num(float(self.t_averaged)), "blocks": self.blocks, "status": self.status,
                "status_name": STATUS.get(self.status, "unknown"), "message": self.message,
                "nsteps": self.nsteps, "rtol": num(float(self.rtol)), "accuracy": self.accuracy,
                "accuracy_message": self.accuracy_message, "exponents_tight": vec(self.exponents_tight),
                "stderr_tight": vec(self.stderr_tight), "tolerance_change": vec(self.tolerance_change),
                "notes": notes}


def _sample_callable(history: Callable, n: int, t0: float, max_delay: float) -> tuple:
    ts = np.linspace(t0 - max_delay, t0, 401)
    ys = np.array([np.asarray(history(t), dtype=float).ravel() for t in ts])
    if ys.shape != (len(ts), n) or not np.all(np.isfinite(ys)):
        raise ValueError(f"history(t) must return {n} finite values on [t0 - max delay, t0]")
    return ("samples", ts, np.ascontiguousarray(ys), None)


def block_exponents(t_renorm: np.ndarray, log_norms: np.ndarray, t_start: float,
                    blocks: int) -> tuple[np.ndarray, np.ndarray, float, int]:
    """Exponents and block-average standard errors from renormalisation records.

    Parameters
    ----------
    t_renorm : ndarray, shape (r,)
        Renormalisation times (increasing).
    log_norms : ndarray, shape (r, n)
        Log growth of each vector over the interval ending at ``t_renorm[i]``.
    t_start : float
        Start of the averaging: the records whose interval begins at or after
        the first renormalisation at or after ``t_start`` are used.
    blocks : int
        Number of consecutive blocks for the error estimate (reduced to the
        number of usable records when there are fewer).

    Returns
    -------
    exponents, stderr : ndarray, shape (n,)
    t_averaged : float
    blocks : int
        The number of blocks used (``stderr`` is ``nan`` below 2).
    """
    nvec = log_norms.shape[1]
    starts = np.flatnonzero(t_renorm >= t_start)
    if len(starts) < 2:
        nan = np.full(nvec, np.nan)
        return nan, nan.copy(), 0.0, 0
    i0 = starts[0]
    tt = t_renorm[i0:]
    ll = log_norms[i0 + 1:]
    total = float(tt[-1] - tt[0])
    exps = ll.sum(axis=0) / total
    nb = min(blocks, len(ll))
    if nb < 2:
        return exps, np.full(nvec, np.nan), total, nb
    edges = np.linspace(0, len(ll), nb + 1).round().astype(int)
    means = np.array([ll[a:b].sum(axis=0) / (tt[b] - tt[a]) for a, b in zip(edges[:-1], edges[1:])])
    w = np.diff(tt[edges]) / total
    var = np.sum(w[:, None] * (means - exps) ** 2, axis=0) * nb / (nb - 1)
    return exps, np.sqrt(var / nb), total, nb


def lyapunov_exponents(model: str | DDEModel, params: Mapping[str, float] | None = None,
                       history: np.ndarray | Sequence[float] | tuple | Callable | None = None,
                       t_span: Sequence[float] = (0.0, 1000.0), *, n: int = 1,
                       transient: float | None = None, interval: float | None = None,
                       blocks: int = 10, method: str = "rodas4", rtol: float = 1e-8,
                       atol: float | Sequence[float] | None = None, max_step: float = math.inf,
                       max_steps: int = 50_000_000, check_accuracy: bool = False) -> LyapunovResult:
    """The ``n`` leading Lyapunov exponents of a DDE with constant delays.

    Parameters
    ----------
    model : str or DDEModel
        A compiled model with at least one delay.
    params : mapping, optional
        Overrides of the default parameters.
    history : array (n_states,), tuple or callable
        The past of the solution, as for :func:`codegen.integrate` (a callable
        is sampled at 401 points on ``[t0 - T_max, t0]``).
    t_span : (t0, t1)
        Integration interval.
    n : int
        Number of exponents, ``1 <= n <= 32 * n_states``.
    transient : float, optional
        Time discarded at the start (default: a tenth of the span).  Must be
        shorter than the span, leaving room for two renormalisations.
    interval : float, optional
        Time between renormalisations (default ``T_max``, the largest delay).
    blocks : int
        Blocks of the error estimate (>= 2).
    method : {"rodas4", "dopri5"}
        Integration method of the augmented system.
    rtol : float
        Relative tolerance (default ``1e-8``: see Notes).
    atol : float or array (n_states,), optional
        Absolute tolerance of the states; the tangent vectors, kept at unit
        norm, get its smallest value.  Default (None): as :func:`codegen.integrate`,
        ``1e-3 rtol s_i`` per state with ``s_i`` its scale (the LuGre bristle
        deflection ``z ~ g/sigma0`` is then controlled to ``1e-3 rtol`` of itself),
        and ``1e-3 rtol`` for the tangent vectors.
    max_step, max_steps : float, int
        As for :func:`codegen.integrate`.
    check_accuracy : bool
        Run again with ``rtol/10`` and ``atol/10`` and report the change
        (``tolerance_change``) beside the statistical error: ``status = 1``
        (``accuracy_not_met``) when some exponent moves by more than 3 standard
        errors of the difference ``sqrt(stderr**2 + stderr_tight**2)`` (and by more
        than 1e-4, below which a block average cannot tell).  On a chaotic
        attractor the two runs follow different trajectories, so the difference
        also carries their statistical error; on a periodic one both are tiny.

    Returns
    -------
    LyapunovResult

    Raises
    ------
    ValueError
        Naming the argument: a model without delays, ``n`` out of range, a
        transient not shorter than the span, bad tolerances or history, sizes
        beyond their bounds (``max_steps``, ``blocks``), or a renormalisation
        record (one per ``interval`` over ``t_span``) above the memory budget
        (``codegen.simulate.validate.memory_budget``: 4 GiB, ``CODEGEN_MEMORY_BUDGET``).
    KeyboardInterrupt
        On Ctrl-C: the tangent loop polls for signals as the integrator does.

    Notes
    -----
    Tolerance.  The tangent equations of a stick-slip motion see the kink of
    ``|v_r|`` at every change of sign of ``v_r`` and the stick phase's boundary
    layer (the bristle state ``z`` of LuGre, of size ``g/sigma0``): there the error
    of a step acts on the tangent vectors like noise, and a weakly stable periodic
    orbit can come out with a positive largest exponent (spurious chaos).  On P0
    at ``Kc = 0``, inside the period-doubling window of the stick-slip cycle,
    ``rtol = 1e-6, atol = 1e-9`` (the former default) gives ``+0.017`` at
    ``v_b = 0.7962`` and ``+0.012`` at ``0.7948``, stable cycles whose exponent is 0
    at ``rtol = 1e-9`` and for JiTCDDE; a uniform ``atol = 1e-11`` (``1e-8`` of
    ``z``) at ``rtol = 1e-8`` still gives ``+0.010 +- 0.001`` at ``0.7950`` (a cycle:
    0 at ``rtol = 1e-10``).  The default (``rtol = 1e-8``, each state to ``1e-3 rtol``
    of its scale) gives 0 within the error on those cycles and ``+0.016 +- 0.001``
    on the chaotic attractor at ``0.7956`` (JiTCDDE: ``+0.016 +- 0.002``).  The
    smallest step does not grow with ``|t|`` (compensated time in the step loop),
    so such tolerances hold on long runs.  Use ``check_accuracy=True`` wherever the
    sign of the largest exponent matters.

    References
    ----------
    J. D. Farmer, Chaotic attractors of an infinite-dimensional dynamical
    system, Physica D 4 (1982) 366–393.  G. Benettin, L. Galgani, A. Giorgilli,
    J.-M. Strelcyn, Lyapunov characteristic exponents for smooth dynamical
    systems, Meccanica 15 (1980) 9–20.
    """
    m = as_model(model)
    if not m.delays:
        raise ValueError(f"model {m.name} has no delays: Lyapunov exponents here are those of a DDE "
                         "(the tangent norm lives on the history segment)")
    vals = m.resolve(params)
    p = np.ascontiguousarray(m.param_vector(vals), dtype=float)
    t0, t1 = check_span(t_span)
    nmax = MAX_EXPONENTS_PER_STATE * m.n
    nvec = check_int(n, "n", 1)
    if nvec > nmax:
        raise ValueError(f"n={nvec} exceeds what the discretisation supports for {m.n} state(s): "
                         f"at most {nmax}")
    taumax = max(vals[d] for d in m.delays)
    iv = taumax if interval is None else positive(interval, "interval")
    tr = 0.1 * (t1 - t0) if transient is None else check_real(transient, "transient", 0.0)
    if not tr < t1 - t0:
        raise ValueError(f"transient={tr} must be shorter than the span t1 - t0 = {t1 - t0}")
    first = max(iv, taumax, tr)
    if t1 - t0 < first + 2 * iv:
        raise ValueError(f"t_span leaves no room to average: after the transient/first renormalisation at "
                         f"t0 + {first} it needs at least 2 intervals of {iv} (t1 - t0 = {t1 - t0})")
    nb = check_int(blocks, "blocks", 2, C_INT_MAX)
    # one time and n log-norms per renormalisation, plus the copies made here
    check_memory(3 * 8.0 * (1 + nvec) * ((t1 - t0) / iv + 2), "t_span / interval",
                 "the renormalisation record (one per interval)")
    if method not in ("rodas4", "dopri5"):
        raise ValueError(f"method must be rodas4 or dopri5, got {method!r}")
    rtol = positive(rtol, "rtol")
    at = parse_atol(atol, m.n)
    max_step = positive(max_step, "max_step", allow_inf=True)
    ms = check_int(max_steps, "max_steps", 1)
    if callable(history) and not isinstance(history, np.ndarray):
        hist = _sample_callable(history, m.n, t0, taumax)
    else:
        hist = convert_history(history, m.n, t0, taumax)
    if at is None:
        # as integrate: each state to about 1e-3 rtol of its own scale (the LuGre bristle state
        # z ~ g/sigma0 included); the tangent vectors, kept at unit norm, to 1e-3 rtol
        u_start = np.asarray(hist[1] if hist[0] == "constant" else hist[2][-1], dtype=float)
        at = np.maximum(1e-3 * rtol * state_scales(m, vals, u_start), 1e-300)
        at_tangent = 1e-3 * rtol
    else:
        at_tangent = float(at.min())
    atol_all = np.ascontiguousarray(np.concatenate([at, np.full(m.n * nvec, at_tangent)]))
    if not isinstance(check_accuracy, bool | np.bool_):
        raise ValueError(f"check_accuracy must be True or False, got {check_accuracy!r}")
    ext = extension_for_model(m)

    def run(rt: float, at_all: np.ndarray) -> LyapunovResult:
        r = ext.lyapunov(m.name, p, t0, t1, hist, rt, at_all, 0.0, max_step, ms, method, -1, nvec, float(iv))
        t_ren = np.frombuffer(r["t_renorm"], dtype=float).copy()
        logn = np.frombuffer(r["log_norms"], dtype=float).reshape(len(t_ren), nvec).copy()
        exps, err, tav, used = block_exponents(t_ren, logn, t0 + tr, nb)
        return LyapunovResult(exponents=exps, stderr=err, t_averaged=tav, blocks=used, t_renorm=t_ren,
                              log_norms=logn, status=r["status"], message=r["message"], nsteps=r["nsteps"],
                              nfev=r["nfev"], njev=r["njev"], rtol=rt)

    res = run(rtol, atol_all)
    if not check_accuracy or res.status != 0:
        if check_accuracy:
            return replace(res, accuracy="failed", accuracy_message="not checked: the run itself failed")
        return res
    tight = run(rtol / 10, np.ascontiguousarray(atol_all / 10))
    if tight.status != 0 or not np.all(np.isfinite(tight.exponents)):
        return replace(res, accuracy="failed", exponents_tight=tight.exponents, stderr_tight=tight.stderr,
                       accuracy_message=f"the run at rtol={rtol / 10:.1e} failed: {tight.message}")
    change = res.exponents - tight.exponents
    noise = np.sqrt(np.nan_to_num(res.stderr) ** 2 + np.nan_to_num(tight.stderr) ** 2)
    bad = np.abs(change) > np.maximum(3 * noise, 1e-4)
    words = "; ".join(f"lambda_{i + 1}: {c:+.2e} (3 s.e. {3 * e:.1e})"
                      for i, (c, e) in enumerate(zip(change, noise)))
    if np.any(bad):
        return replace(res, status=1, accuracy="not met", exponents_tight=tight.exponents,
                       stderr_tight=tight.stderr, tolerance_change=change,
                       message=f"{res.message}; accuracy not met at rtol={rtol:.1e}: the exponents move "
                               f"under rtol/10 by more than their error ({words})",
                       accuracy_message=f"not met: change under rtol/10 {words}")
    return replace(res, accuracy="met", exponents_tight=tight.exponents, stderr_tight=tight.stderr,
                   tolerance_change=change, accuracy_message=f"met: change under rtol/10 {words}")
