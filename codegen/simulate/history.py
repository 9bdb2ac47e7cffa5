"""History (initial function) conversion for the integrator: a state vector, samples or a callable."""

from __future__ import annotations

import numpy as np

from .validate import finite_array

__all__ = ["convert_history"]

def convert_history(history, n: int, t0: float, max_delay: float):
    if history is None:
        raise ValueError("history must be given: a state vector (constant past), "
                         "samples (t, y[, dy]) or a callable phi(t)")
    if callable(history):
        def safe(t, _h=history):
            return np.asarray(_h(t), dtype=float).ravel().tolist()
        v0 = np.asarray(history(t0), dtype=float).ravel()
        if v0.shape != (n,):
            raise ValueError(f"history(t0) must return {n} values, got shape {v0.shape}")
        if not np.all(np.isfinite(v0)):
            raise ValueError("history(t0) must be finite")
        return ("callback", safe)
    if isinstance(history, tuple) and len(history) in (2, 3):
        ts = finite_array(history[0], "history times")
        if ts.ndim != 1 or len(ts) < 2:
            raise ValueError("history times must be a 1-D array of at least 2 samples")
        if np.any(np.diff(ts) <= 0):
            raise ValueError("history times must be strictly increasing")
        if abs(ts[-1] - t0) > 1e-12 * max(1.0, abs(t0)):
            raise ValueError(f"the last history time must equal t_span[0]={t0}, got {ts[-1]}")
        if ts[0] > t0 - max_delay * (1 - 1e-12):
            raise ValueError(f"history samples must cover [t0 - max delay, t0] = "
                             f"[{t0 - max_delay}, {t0}], start at {ts[0]}")
        ys = finite_array(history[1], "history values")
        if ys.shape == (n, len(ts)):
            ys = ys.T
        if ys.shape != (len(ts), n):
            raise ValueError(f"history values must have shape ({n}, {len(ts)}), got {ys.shape}")
        dys = None
        if len(history) == 3 and history[2] is not None:
            dys = finite_array(history[2], "history derivatives")
            if dys.shape == (n, len(ts)):
                dys = dys.T
            if dys.shape != (len(ts), n):
                raise ValueError(f"history derivatives must have shape ({n}, {len(ts)})")
            dys = np.ascontiguousarray(dys)
        return ("samples", ts, np.ascontiguousarray(ys), dys)
    u0 = finite_array(history, "history")
    if u0.shape != (n,):
        raise ValueError(f"history must be a state vector of shape ({n},), samples (t, y) or a "
                         f"callable; got shape {u0.shape}")
    return ("constant", u0)

