"""One point of a bifurcation sweep: the past handed on, the settled motion, the linear count.

:func:`cover` makes the past handed on from the previous point cover the largest
delay of the next one (a sweep along a delay needs more past at each step up);
:func:`settle_point` runs :func:`codegen.simulate.settle.settle` and refuses to
call a motion settled on an equilibrium that the linear count
(:func:`codegen.count_unstable`) says is unstable: there settle's equilibrium
shortcut (two windows below ``amp_tol``) only means the oscillation has not grown
yet, so the point goes on without the shortcut, until the amplitude stops growing
or the time budget ends (``capped``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, NamedTuple

import numpy as np

from ..analysis.spectrum import count_unstable
from ..model import DDEModel
from ..simulate.settle import settle

__all__ = ["Past", "cover", "settle_point", "unstable_count"]

#: A relative growth of the amplitude per window below this fraction of ``tol`` is not
#: told apart from the error of the measured peak-to-peak (sampled every ``dt_eval``:
#: relative error about ``(omega dt_eval)^2 / 8``, 1e-5 for omega ~ 1, dt_eval = 0.01).
GROWTH_FLOOR = 1e-2


class Past(NamedTuple):
    """The past handed on to the next point: settle's history and the period measured with it."""

    history: Any        # samples (ts, ys, dys) ending at 0, or a state vector
    period: float       # of the last window (NaN: no oscillation measured)


def cover(past: Past, tau: float) -> Any:
    """``past.history`` extended, if needed, to cover ``[-tau, 0]``.

    A periodic motion (a finite measured period no longer than the samples) is
    continued backwards by whole periods, ``y(t) = y(t + k P)``: the cycle's own
    past; otherwise the earliest sample is held constant (exact for an equilibrium).
    Samples are on a uniform grid, kept; the added ones use the same spacing.

    Parameters
    ----------
    past : Past
    tau : float
        The largest delay of the next point.

    Returns
    -------
    history : tuple or array
        ``(ts, ys, dys)`` with ``ts[0] <= -tau``, shapes ``(m,)``, ``(n, m)``, ``(n, m)``;
        a state vector is returned as it is.
    """
    hist = past.history
    if not isinstance(hist, tuple) or tau <= 0:
        return hist
    ts, ys, dys = hist
    if ts[0] <= -tau * (1 - 1e-13):  # the tolerance of the history check, with a margin
        return hist
    dt = float(ts[1] - ts[0]) if len(ts) > 1 else tau / 100
    k = max(1, int(math.ceil((ts[0] + tau) / dt - 1e-9)))
    new_t = ts[0] - dt * np.arange(k, 0, -1)
    new_t[0] = min(new_t[0], -tau)
    span = float(ts[-1] - ts[0])
    P = float(past.period)
    if math.isfinite(P) and 0 < P <= span:
        back = new_t + P * np.ceil((ts[0] - new_t) / P - 1e-12)   # into [ts[0], ts[0] + P]
        back = np.minimum(back, ts[-1])
        y_new = np.array([np.interp(back, ts, row) for row in ys])
        dy_new = np.array([np.interp(back, ts, row) for row in dys])
    else:
        y_new = np.repeat(ys[:, :1], k, axis=1)
        dy_new = np.zeros_like(y_new)
    return (np.concatenate([new_t, ts]), np.concatenate([y_new, ys], axis=1),
            np.concatenate([dy_new, dys], axis=1))


def unstable_count(m: DDEModel, vals: Mapping[str, float]) -> int:
    """Characteristic roots of the equilibrium in the right half-plane; -1 when not computable."""
    try:
        return int(count_unstable(m, dict(vals)))
    except (ValueError, RuntimeError, ArithmeticError, ImportError):
        return -1


def _growing(a: list[float], tol: float) -> bool:
    """The last three window amplitudes grow at a steady rate (not saturating)."""
    if len(a) < 3 or not a[-3] > 0:
        return False
    d1, d2 = a[-2] / a[-3] - 1, a[-1] / a[-2] - 1
    return d2 > GROWTH_FLOOR * tol and d1 > 0 and d2 >= 0.5 * d1


def settle_point(m: DDEModel, vals: Mapping[str, float], history, opts: dict,
                 unstable: int) -> tuple[dict[str, Any], Past | None]:
    """Settle the motion at one point; never on an equilibrium with ``unstable > 0`` roots.

    Parameters
    ----------
    m : DDEModel
    vals : mapping
        Every parameter value.
    history : array or tuple
        The past (see :func:`codegen.simulate.settle.settle`).
    opts : dict
        ``t_settle, t_max, window, tol, amp_tol, rtol, atol, method, dt_eval, dt_hist``.
    unstable : int
        The equilibrium's unstable roots (-1: unknown).

    Returns
    -------
    measures : dict
        As :func:`~codegen.simulate.settle.settle`.  When settle stopped on the
        equilibrium shortcut but the equilibrium is unstable (or, the count unknown,
        the amplitude grew by more than ``tol`` over two more windows), the motion is
        followed two windows at a time without the shortcut: it counts as settled when
        the amplitude is above ``amp_tol``, the two windows agree to ``tol`` relative,
        and the amplitudes at the ends of the last three such pairs do not grow at a
        steady rate (relative increments above ``GROWTH_FLOOR * tol`` that do not
        halve); else it is ``capped`` at ``t_max``.
    past : Past or None
        What the next point continues from (None after a failure).
    """
    res, h = settle(m, vals, history, **opts)
    if res["status"] != 0 or res["capped"] or res["ptp_x"] > opts["amp_tol"] or unstable == 0:
        return res, (None if h is None else Past(h, res["period"]))
    window, tol = opts["window"], opts["tol"]
    # two windows per call (settle's least), compared without the equilibrium shortcut: settle
    # reports them converged (capped False) when they agree to tol
    two = {**opts, "t_settle": 0.0, "t_max": 2 * window, "amp_tol": 1e-300}
    t_used = res["t_used"]
    amps = [res["ptp_x"]]
    if unstable < 0:  # no linear count: only a clear growth over two more windows refuses the shortcut
        nxt, h2 = settle(m, vals, h, **two)
        t_used += nxt["t_used"]
        if nxt["status"] != 0 or not nxt["ptp_x"] > amps[-1] * (1 + tol):
            res["t_used"] = t_used
            return res, (None if h is None else Past(h, res["period"]))
        res, h, amps = nxt, h2, amps + [nxt["ptp_x"]]
    while True:
        if t_used + 2 * window > opts["t_max"] * (1 + 1e-12):
            res.update(capped=True, t_used=t_used)
            return res, Past(h, res["period"])
        res, h2 = settle(m, vals, h, **two)
        t_used += res["t_used"]
        if res["status"] != 0:
            res["t_used"] = t_used
            return res, None
        h = h2
        amps.append(res["ptp_x"])
        if res["ptp_x"] > opts["amp_tol"] and not res["capped"] and not _growing(amps, tol):
            res.update(capped=False, t_used=t_used)
            return res, Past(h, res["period"])
