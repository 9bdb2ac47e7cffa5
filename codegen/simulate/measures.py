"""Measures of a simulated motion: peak-to-peak, period, stick fraction, dense evaluation."""

from __future__ import annotations

import math

import numpy as np

from ..build.extension import load_extension

__all__ = ["dense_eval", "dense_eval_python", "late_peak_to_peak", "upward_period", "window_measures",
           "window_times"]


def upward_period(t: np.ndarray, x: np.ndarray) -> float:
    """Mean period from the upward zero crossings of ``x - mean(x)`` (NaN if fewer than two)."""
    if len(x) < 3:
        return math.nan
    mean = float(np.mean(x))
    if float(np.ptp(x)) <= 1e-9 * max(1.0, abs(mean)):
        return math.nan
    d = x - mean
    k = np.nonzero((d[:-1] < 0) & (d[1:] >= 0))[0]
    if len(k) < 2:
        return math.nan
    tc = t[k] - d[k] * (t[k + 1] - t[k]) / (d[k + 1] - d[k])
    return float((tc[-1] - tc[0]) / (len(tc) - 1))


def window_measures(t: np.ndarray, x: np.ndarray, dx: np.ndarray | None,
                     v_b: float | None) -> dict[str, float]:
    """Peak-to-peak of x, max |x'|, stick fraction (``v_b - x' <= 0``) and period over samples."""
    if len(t) == 0:
        return {"ptp_x": math.nan, "max_abs_v": math.nan, "stick_fraction": math.nan,
                "period": math.nan}
    ok = dx is not None
    return {
        "ptp_x": float(np.ptp(x)),
        "max_abs_v": float(np.max(np.abs(dx))) if ok else math.nan,
        "stick_fraction": float(np.mean(v_b - dx <= 0.0)) if ok and v_b is not None else math.nan,
        "period": upward_period(t, x),
    }


def window_times(t0: float, t1: float, dt: float) -> np.ndarray:
    n = max(2, int(math.ceil((t1 - t0) / dt - 1e-9)) + 1)
    return np.linspace(t0, t1, n)


def dense_eval(sol, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Values and time derivatives (each shape (n, len(t))) of a dense solution.

    Evaluated in C (``csrc/dde_dense.c``, without the GIL) by the same
    arithmetic as :func:`dense_eval_python`, the reference.
    """
    tt = np.ascontiguousarray(t, dtype=float).ravel()
    if len(sol.t) == 0:
        raise ValueError("the dense solution is empty")
    _, ncoef, n = sol.c.shape
    y, dy = load_extension().dense_eval(n, ncoef, np.ascontiguousarray(sol.t, dtype=float),
                                        np.ascontiguousarray(sol.h, dtype=float),
                                        np.ascontiguousarray(sol.c, dtype=float), tt)
    return np.frombuffer(y).reshape(n, len(tt)), np.frombuffer(dy).reshape(n, len(tt))


def dense_eval_python(sol, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Values and time derivatives (each shape (n, len(t))) of a dense solution, in NumPy."""
    tt = np.clip(np.asarray(t, dtype=float), sol.t_min, sol.t_max)
    i = np.clip(np.searchsorted(sol.t, tt, side="right") - 1, 0, len(sol.t) - 1)
    theta = (tt - sol.t[i]) / sol.h[i]
    c = sol.c[i]
    y = c[:, -1, :].copy()
    dy = np.zeros_like(y)
    for j in range(c.shape[1] - 2, -1, -1):       # Horner for the value and its derivative
        dy = dy * theta[:, None] + y
        y = y * theta[:, None] + c[:, j, :]
    dy /= sol.h[i][:, None]
    return y.T, dy.T

def late_peak_to_peak(sol, t_end: float, window: float, states: tuple[str, ...]) -> dict[str, float]:
    """Peak-to-peak of each state over ``[t_end - window, t_end]`` from the dense output."""
    t0 = max(sol.t_min, t_end - window)
    npts = int(min(200_000, max(2_000, 50 * (t_end - t0))))
    y = sol(np.linspace(t0, t_end, npts))
    return {s: float(y[i].max() - y[i].min()) for i, s in enumerate(states)}
