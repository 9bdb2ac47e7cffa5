"""One run of a danger-zone check: simulate from a constant past and say how the motion ended."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...simulate.result import STATUS
from ...simulate.settle import settle

__all__ = ["RunCheck", "run_check"]


@dataclass
class RunCheck:
    """One simulation: the constant past ``u* + perturbation`` and how the motion ended."""

    kind: str                  # "small" or "large"
    amplitude: float           # signed offset of the first state
    outcome: str               # decays | decaying | cycle | unsettled | elsewhere | failed
    ptp: float = math.nan      # peak-to-peak of the first state over the last window
    period: float = math.nan
    t_used: float = 0.0
    status: int = 0
    message: str = ""



def _slow_decay(m, vals, hist, ptp: float, opt: dict, kw: dict):
    """``(ptp, time)`` after four more windows if the motion decays geometrically (a slow focus), else None.

    Near a Hopf curve the equilibrium attracts slowly: the run is capped below
    its offset.  It counts as decaying when the peak-to-peak falls over each of
    two further pairs of windows by the same factor (to 10 % of the decrement), clearly
    more than the settling tolerance: the linear regime of a stable focus.
    """
    amps, used = [ptp], 0.0
    try:
        for _ in range(2):
            meas, hist = settle(m, vals, hist, t_settle=0.0, t_max=2 * opt["window"], **kw)
            if meas["status"] != 0 or hist is None:
                return None
            amps.append(float(meas["ptp_x"]))
            used += float(meas["t_used"])
    except Exception:                   # the capped run stands as it is
        return None
    r1, r2 = amps[1] / amps[0], amps[2] / max(amps[1], 1e-300)
    if r1 < 1 - 10 * opt["tol"] and r2 < 1 - 10 * opt["tol"] and abs(r1 - r2) <= 0.1 * (1 - r1):
        return amps[2], used
    return None


def run_check(m, vals, u0, ueq, a: float, kind: str, opt: dict) -> RunCheck:
    """Simulate from the constant past ``u0`` and classify the end of the motion.

    Parameters
    ----------
    m : DDEModel
    vals : mapping
        Every parameter value.
    u0, ueq : ndarray, shape (n,)
        The constant past and the equilibrium.
    a : float
        The offset of the first state (``u0 - ueq``); a run decays when its
        peak-to-peak falls to ``opt["decay"] * |a|``.
    kind : str
        ``"small"`` or ``"large"``, kept in the result.
    opt : dict
        ``t_max, window, tol, decay, rtol, atol, method, dt_eval``.

    Returns
    -------
    RunCheck
        Never raises for a failed run: its outcome is ``"failed"`` with the message.
    """
    amp_tol = opt["decay"] * abs(a)
    kw = dict(window=opt["window"], tol=opt["tol"], amp_tol=amp_tol, rtol=opt["rtol"], atol=opt["atol"],
              method=opt["method"], dt_eval=opt["dt_eval"], dt_hist=opt["dt_eval"])
    try:
        meas, hist = settle(m, vals, u0, t_settle=0.0, t_max=opt["t_max"], **kw)
    except Exception as exc:      # one failed run is an outcome, never an escaping error
        return RunCheck(kind, a, "failed", message=f"{type(exc).__name__}: {exc}")
    ptp, per, used = meas["ptp_x"], meas["period"], float(meas["t_used"])
    if meas["status"] != 0 or hist is None:
        return RunCheck(kind, a, "failed", ptp, per, used, int(meas["status"]),
                        STATUS.get(int(meas["status"]), "integration failed"))
    end = np.asarray(hist[1][:, -1] if isinstance(hist, tuple) else hist, float)
    if meas["capped"]:
        below = ptp < abs(a) and abs(end[0] - ueq[0]) <= ptp
        slow = _slow_decay(m, vals, hist, ptp, opt, kw) if below else None
        if slow is not None:
            return RunCheck(kind, a, "decaying", slow[0], per, used + slow[1])
        return RunCheck(kind, a, "unsettled", ptp, per, used)
    if ptp <= amp_tol:
        near = abs(end[0] - ueq[0]) <= max(amp_tol, 1e-9 * (1 + abs(ueq[0])))
        return RunCheck(kind, a, "decays" if near else "elsewhere", ptp, per, used)
    # a cycle: confirm over two more windows continued from the end of the first settle
    try:
        m2, _ = settle(m, vals, hist, t_settle=0.0, t_max=2 * opt["window"], **kw)
    except Exception as exc:
        return RunCheck(kind, a, "failed", ptp, per, used, message=f"{type(exc).__name__}: {exc}")
    same = (m2["status"] == 0 and np.isfinite(per) and np.isfinite(m2["period"])
            and abs(m2["ptp_x"] - ptp) <= 2 * opt["tol"] * ptp and abs(m2["period"] - per) <= 1e-2 * per)
    return RunCheck(kind, a, "cycle" if same else "unsettled", float(m2["ptp_x"]), float(m2["period"]),
                    used + float(m2["t_used"]))
