"""One point of a continuation by simulation: a transient, then windows until the amplitude converges.

:func:`settle` runs the whole point in one compiled call (``csrc/dde_settle.c``,
without the GIL, so points on several threads run in parallel);
:func:`settle_python` is its reference, the same loop over :func:`integrate`
and :func:`dense_eval` in Python, with the same arithmetic.
"""

from __future__ import annotations

import threading
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..model import DDEModel
from .integrate import DEFAULT_MAX_OUTPUT_BYTES, DEFAULT_MAX_STEPS, integrate, parse_atol, solver_setup
from .measures import dense_eval, window_measures, window_times
from .validate import positive

__all__ = ["settle", "settle_python"]

def _failed(t_used: float, status: int) -> dict[str, Any]:
    res = window_measures(np.zeros(0), np.zeros(0), None, None)
    res.update(capped=False, t_used=t_used, status=int(status))
    return res


def _setup(m: DDEModel, vals: Mapping[str, float], history, rtol: float, atol, method: str):
    p = np.ascontiguousarray(m.param_vector(vals), dtype=float)
    hist, ext, atol_arr, method, _ = solver_setup(m, vals, p, history, 0.0, positive(rtol, "rtol"),
                                                  parse_atol(atol, m.n), method)
    return p, hist, ext, atol_arr, method


def settle(m: DDEModel, vals: Mapping[str, float], history, *, t_settle: float, t_max: float,
           window: float, tol: float, amp_tol: float, rtol: float, atol, method: str,
           dt_eval: float, dt_hist: float) -> tuple[dict[str, Any], Any]:
    """Settle the motion at one parameter point and measure its last window.

    Integrates ``t_settle`` from ``history``, then windows of ``window``
    time units, each from the last largest-delay time units of the one
    before (samples every ``dt_hist`` with exact derivatives); stops when the
    peak-to-peak of the first state over two successive windows differs by at
    most ``tol`` relative (or both are at most ``amp_tol``), or when the next
    window would pass ``t_max`` (``capped``).  ``method="auto"`` is resolved
    once, from the initial state.

    Parameters
    ----------
    m : DDEModel
    vals : mapping
        Every parameter value (``m.resolve``).
    history : array (n,) or tuple
        Constant past, or samples ``(ts, ys, dys)`` ending at 0.
    t_settle, t_max, window, tol, amp_tol, dt_eval, dt_hist : float
        As in :func:`codegen.sweep.bifurcation_sweep`.
    rtol, atol, method
        Integrator settings (see :func:`integrate`).

    Returns
    -------
    measures : dict
        ``ptp_x``, ``max_abs_v``, ``stick_fraction``, ``period`` over the last
        window (:func:`~codegen.simulate.measures.window_measures`), ``capped``,
        ``t_used``, ``status`` (0, or the failed integration's status with NaN measures).
    history : tuple or array or None
        The past to continue from: samples ``(ts, ys, dys)`` (ys, dys of shape
        ``(n, len(ts))``, ts ending at 0), the final state without delays, None
        after a failure.
    """
    p, hist, ext, atol_arr, method = _setup(m, vals, history, rtol, atol, method)
    r = ext.settle(m.name, p, hist, float(rtol), atol_arr, method, DEFAULT_MAX_STEPS,
                   float(DEFAULT_MAX_OUTPUT_BYTES), float(t_settle), float(window), float(t_max),
                   float(tol), float(amp_tol), float(dt_eval), float(dt_hist), 0,
                   threading.current_thread() is threading.main_thread())
    if r["status"] != 0:
        return _failed(r["t_used"], r["status"]), None
    ts, x, dx = (np.frombuffer(r[k], dtype=float) for k in ("t", "x", "dx"))
    meas = window_measures(ts, x, dx, vals.get("v_b"))
    meas.update(capped=bool(r["capped"]), t_used=r["t_used"], status=0)
    th = np.frombuffer(r["hist_t"], dtype=float).copy()
    uh = np.frombuffer(r["hist_u"], dtype=float).reshape(len(th), m.n)
    if m.delays and max(vals[d] for d in m.delays) > 0:
        duh = np.frombuffer(r["hist_du"], dtype=float).reshape(len(th), m.n)
        return meas, (th, uh.T.copy(), duh.T.copy())
    return meas, uh[-1].copy()


def settle_python(m: DDEModel, vals: Mapping[str, float], history, *, t_settle: float, t_max: float,
                  window: float, tol: float, amp_tol: float, rtol: float, atol, method: str,
                  dt_eval: float, dt_hist: float) -> tuple[dict[str, Any], Any]:
    """The reference of :func:`settle`: the same loop, one :func:`integrate` call per window."""
    tau = max((vals[d] for d in m.delays), default=0.0)
    method = _setup(m, vals, history, rtol, atol, method)[4]
    t_used = 0.0
    hist = history

    def run(length: float):
        nonlocal hist, t_used
        r = integrate(m, vals, (0.0, length), hist, method=method, rtol=rtol, atol=atol,
                      dense_output=True, check_accuracy=False)
        t_used += length
        if r.status != 0 or r.sol is None or not len(r.sol.t):
            return r, None
        if tau > 0:
            ts = window_times(-tau, 0.0, dt_hist)
            y, dy = dense_eval(r.sol, ts + length)
            hist = (ts, y, dy)
        else:
            hist = r.y_final.copy()
        return r, r.sol

    if t_settle > 0:
        r, _ = run(t_settle)
        if r.status != 0:
            return _failed(t_used, r.status), None
    prev = None
    while True:
        r, sol = run(window)
        if r.status != 0:
            return _failed(t_used, r.status), None
        ts = window_times(0.0, window, dt_eval)
        y, dy = dense_eval(sol, ts)
        meas = window_measures(ts, y[0], dy[0], vals.get("v_b"))
        a = meas["ptp_x"]
        converged = prev is not None and (max(a, prev) <= amp_tol or abs(a - prev) <= tol * max(a, prev))
        capped = not converged and t_used + window > t_max * (1 + 1e-12)
        if converged or capped:
            meas.update(capped=bool(capped), t_used=t_used, status=0)
            return meas, hist
        prev = a

