"""``integrate``: compiled DDE integration with a ``solve_ivp``-like interface.

The step loop, history, delayed lookups and both methods run in C
(``csrc/``); this module validates arguments, converts the history and wraps
the result.  The GIL is released during the integration, so calls from
several threads run in parallel and give results identical to serial calls.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from ..extension import extension_for_model
from ..model import DDEModel

__all__ = ["DDEResult", "DenseSolution", "STATUS", "integrate", "METHODS"]

#: Status codes of the core (``dde_solver.h``) and their names.
STATUS = {
    0: "success",
    -1: "max_steps",
    -2: "step_underflow",
    -3: "nonfinite",
    -4: "kernel_error",
    -5: "memory",
    -6: "history_error",
    -7: "bad_input",
    -8: "singular_matrix",
}

#: Methods: explicit Dormand–Prince 5(4) and the L-stable Rosenbrock RODAS4.
METHODS = ("auto", "dopri5", "rodas4")

_model_lock = threading.Lock()


@lru_cache(maxsize=64)
def _named_model(name: str) -> DDEModel:
    from ..models import get_model
    return get_model(name)


def _as_model(model: str | DDEModel) -> DDEModel:
    if isinstance(model, DDEModel):
        return model
    if not isinstance(model, str):
        raise ValueError(f"model must be a DDEModel or a model name, got {type(model).__name__}")
    with _model_lock:
        return _named_model(model)


class DenseSolution:
    """Piecewise-polynomial solution ``sol(t)`` over the integration interval.

    Each accepted step ``[t_a, t_a + h]`` stores monomial coefficients ``c_j``:
    ``u(t_a + theta h) = sum_j c_j theta^j`` (the method's continuous extension).

    Parameters
    ----------
    t : ndarray, shape (m,)
        Piece start times.
    h : ndarray, shape (m,)
        Piece lengths.
    c : ndarray, shape (m, ncoef, n)
        Coefficients.
    """

    def __init__(self, t: np.ndarray, h: np.ndarray, c: np.ndarray):
        self.t, self.h, self.c = t, h, c
        self.t_min = float(t[0]) if len(t) else math.nan
        self.t_max = float(t[-1] + h[-1]) if len(t) else math.nan

    def __call__(self, t: float | np.ndarray) -> np.ndarray:
        """Solution at ``t``: shape (n,) for a scalar, (n, len(t)) for an array."""
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        if len(self.t) == 0:
            raise ValueError("the dense solution is empty")
        if np.any(~np.isfinite(tt)) or tt.min() < self.t_min - 1e-12 * max(1, abs(self.t_min)) \
                or tt.max() > self.t_max + 1e-12 * max(1, abs(self.t_max)):
            raise ValueError(f"t must lie in [{self.t_min}, {self.t_max}]")
        i = np.clip(np.searchsorted(self.t, tt, side="right") - 1, 0, len(self.t) - 1)
        theta = (tt - self.t[i]) / self.h[i]
        c = self.c[i]                      # (m, ncoef, n)
        out = c[:, -1, :].copy()
        for j in range(c.shape[1] - 2, -1, -1):
            out = out * theta[:, None] + c[:, j, :]
        out = out.T
        return out[:, 0] if np.ndim(t) == 0 else out


@dataclass
class DDEResult:
    """Result of :func:`integrate` (fields as in ``scipy.integrate.solve_ivp``).

    Attributes
    ----------
    t : ndarray, shape (m,)
        Output times (``t_eval``, or every accepted step).
    y : ndarray, shape (n, m)
        States at ``t``.
    status : int
        0 on success, < 0 on failure (see :data:`STATUS`); the partial solution
        up to the last accepted step is kept.
    message : str
    success : bool
    nfev, njev, nlu, nsteps, nreject : int
        Right-hand side and Jacobian evaluations, LU factorisations, accepted
        and rejected steps.
    sol : DenseSolution or None
        Dense output when ``dense_output=True``.
    t_final : float
        Last accepted time (``t_span[1]`` on success).
    y_final : ndarray, shape (n,)
    method : str
        The method used (``auto`` resolved).
    hist_peak : int
        Largest number of history pieces held (memory is bounded by it).
    """

    t: np.ndarray
    y: np.ndarray
    status: int
    message: str
    nfev: int
    njev: int
    nlu: int
    nsteps: int
    nreject: int
    t_final: float
    y_final: np.ndarray
    method: str
    hist_peak: int
    states: tuple[str, ...] = field(default=())
    sol: DenseSolution | None = None

    @property
    def success(self) -> bool:
        return self.status == 0

    @property
    def status_name(self) -> str:
        return STATUS.get(self.status, "unknown")


def _finite_array(x, name: str, shape: tuple | None = None) -> np.ndarray:
    try:
        a = np.ascontiguousarray(np.asarray(x, dtype=float))
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an array of real numbers") from None
    if shape is not None and a.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite")
    return a


def _positive(x, name: str, allow_inf: bool = False) -> float:
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {x!r}") from None
    if math.isnan(v) or v <= 0 or (math.isinf(v) and not allow_inf):
        raise ValueError(f"{name} must be > 0{'' if allow_inf else ' and finite'}, got {x!r}")
    return v


def _history(history, n: int, t0: float, max_delay: float):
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
        ts = _finite_array(history[0], "history times")
        if ts.ndim != 1 or len(ts) < 2:
            raise ValueError("history times must be a 1-D array of at least 2 samples")
        if np.any(np.diff(ts) <= 0):
            raise ValueError("history times must be strictly increasing")
        if abs(ts[-1] - t0) > 1e-12 * max(1.0, abs(t0)):
            raise ValueError(f"the last history time must equal t_span[0]={t0}, got {ts[-1]}")
        if ts[0] > t0 - max_delay * (1 - 1e-12):
            raise ValueError(f"history samples must cover [t0 - max delay, t0] = "
                             f"[{t0 - max_delay}, {t0}], start at {ts[0]}")
        ys = _finite_array(history[1], "history values")
        if ys.shape == (n, len(ts)):
            ys = ys.T
        if ys.shape != (len(ts), n):
            raise ValueError(f"history values must have shape ({n}, {len(ts)}), got {ys.shape}")
        dys = None
        if len(history) == 3 and history[2] is not None:
            dys = _finite_array(history[2], "history derivatives")
            if dys.shape == (n, len(ts)):
                dys = dys.T
            if dys.shape != (len(ts), n):
                raise ValueError(f"history derivatives must have shape ({n}, {len(ts)})")
            dys = np.ascontiguousarray(dys)
        return ("samples", ts, np.ascontiguousarray(ys), dys)
    u0 = _finite_array(history, "history")
    if u0.shape != (n,):
        raise ValueError(f"history must be a state vector of shape ({n},), samples (t, y) or a "
                         f"callable; got shape {u0.shape}")
    return ("constant", u0)


def _auto_method(ext, name: str, p: np.ndarray, u0: np.ndarray, nd: int, n: int) -> str:
    """rodas4 when the Jacobian at the start is stiff (fast decaying modes), else dopri5."""
    J = np.frombuffer(ext.kernel(name, "jac_u", 0.0, u0, np.ascontiguousarray(np.tile(u0, nd)), p),
                      dtype=float).reshape(n, n)
    if not np.all(np.isfinite(J)):
        return "rodas4"
    ev = np.linalg.eigvals(J)
    fast = -ev.real.min() if len(ev) else 0.0
    slow = max(1.0, float(np.abs(ev[np.abs(ev.real) < 0.5 * fast]).max(initial=0.0)))
    return "rodas4" if fast > 50.0 * slow else "dopri5"


def integrate(model: str | DDEModel, params: Mapping[str, float] | None = None,
              t_span: Sequence[float] = (0.0, 100.0),
              history: np.ndarray | Sequence[float] | tuple | Callable | None = None, *,
              method: str = "auto", rtol: float = 1e-6, atol: float | Sequence[float] = 1e-9,
              t_eval: Sequence[float] | None = None, max_step: float = math.inf,
              first_step: float | None = None, max_steps: int = 10_000_000,
              dense_output: bool = False, disc_order: int | None = None) -> DDEResult:
    """Integrate a compiled DDE model.

    Parameters
    ----------
    model : str or DDEModel
        A built-in model name (``friction_lugre``, ...) or a model compiled with
        ``python -m codegen build --model FILE``.
    params : mapping, optional
        Overrides of the model's default parameters, by name.
    t_span : (t0, t1)
        Integration interval, ``t1 > t0``.
    history : array (n,), tuple or callable
        The past ``u(t), t <= t0``: a state vector (constant past), samples
        ``(ts, ys)`` or ``(ts, ys, dys)`` with ``ts`` increasing, ending at
        ``t0`` and covering the largest delay (cubic Hermite between samples;
        slopes estimated when ``dys`` is omitted), or a callable ``phi(t)``.
    method : {"auto", "dopri5", "rodas4"}
        ``dopri5``: explicit Dormand–Prince 5(4) (Hairer, Nørsett & Wanner I).
        ``rodas4``: L-stable Rosenbrock method of order 4 (Hairer & Wanner II),
        for stiff problems such as LuGre friction.  ``auto`` picks ``rodas4``
        when the Jacobian at the start has modes 50x faster than the others.
    rtol, atol : float or array (n,)
        Tolerances, as in SciPy (error norm RMS of err/(atol + rtol |y|)).
        Keep ``atol`` well below the scale of the smallest state: the LuGre
        bristle deflection is ``z ~ g(v_b)/sigma0`` (3e-6 at sigma0 = 1e5), and
        an ``atol`` above it leaves ``z`` without error control.
    t_eval : array, optional
        Output times in ``[t0, t1]``, increasing; default: every accepted step.
    max_step : float
        Largest step. Steps are also capped at the smallest delay, so that
        delayed arguments always lie in accepted history.
    first_step : float, optional
        Initial step; default automatic.
    max_steps : int
        Work limit; exceeding it returns ``status=-1`` with the partial result.
    dense_output : bool
        Keep every step's polynomial and return ``sol``.
    disc_order : int, optional
        Track the initial discontinuity at ``t0 + sum m_k T_k`` for
        ``sum m_k <= disc_order`` (default: the method's order).

    Returns
    -------
    DDEResult

    Raises
    ------
    ValueError
        Naming the argument, for unknown parameters or methods, non-finite or
        wrongly shaped inputs, ``t1 <= t0``, non-positive tolerances or steps.

    References
    ----------
    A. Bellen, M. Zennaro, Numerical Methods for Delay Differential Equations,
    Oxford 2003 (continuous extensions, breakpoints, constrained steps).
    """
    m = _as_model(model)
    vals = m.resolve(params)
    p = np.ascontiguousarray(m.param_vector(vals), dtype=float)
    ts = _finite_array(t_span, "t_span")
    if ts.shape != (2,):
        raise ValueError(f"t_span must be (t0, t1), got shape {ts.shape}")
    t0, t1 = float(ts[0]), float(ts[1])
    if not t1 > t0:
        raise ValueError(f"t_span must have t1 > t0, got t0={t0}, t1={t1}")
    rtol = _positive(rtol, "rtol")
    n = m.n
    atol_arr = _finite_array(np.broadcast_to(np.asarray(atol, dtype=float), (n,))
                             if np.ndim(atol) == 0 else atol, "atol", (n,))
    if np.any(atol_arr <= 0):
        raise ValueError(f"atol must be > 0, got {atol}")
    max_step = _positive(max_step, "max_step", allow_inf=True)
    fs = 0.0 if first_step is None else _positive(first_step, "first_step")
    if isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer)) or max_steps < 1:
        raise ValueError(f"max_steps must be a positive integer, got {max_steps!r}")
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    if disc_order is None:
        disc = -1
    elif isinstance(disc_order, (int, np.integer)) and 0 <= disc_order <= 64:
        disc = int(disc_order)
    else:
        raise ValueError(f"disc_order must be an integer in [0, 64], got {disc_order!r}")
    te = None
    if t_eval is not None:
        te = _finite_array(t_eval, "t_eval")
        if te.ndim != 1 or len(te) == 0:
            raise ValueError("t_eval must be a non-empty 1-D array")
        if np.any(np.diff(te) <= 0):
            raise ValueError("t_eval must be strictly increasing")
        if te[0] < t0 or te[-1] > t1:
            raise ValueError(f"t_eval must lie in t_span [{t0}, {t1}]")
    max_delay = max((vals[d] for d in m.delays), default=0.0)
    hist = _history(history, n, t0, max_delay)
    ext = extension_for_model(m.name)
    if method == "auto":
        u0 = hist[1] if hist[0] == "constant" else (
            hist[2][-1] if hist[0] == "samples" else np.asarray(history(t0), float))
        method = _auto_method(ext, m.name, p, np.ascontiguousarray(u0, dtype=float), len(m.delays), n)
    r = ext.solve(m.name, p, t0, t1, hist, rtol, atol_arr, fs, max_step, int(max_steps), method,
                  int(bool(dense_output)), disc, te)
    tout = np.frombuffer(r["t"], dtype=float).copy()
    yout = np.frombuffer(r["y"], dtype=float).reshape(len(tout), n).T.copy()
    sol = None
    if dense_output:
        pt = np.frombuffer(r["piece_t"], dtype=float).copy()
        ph = np.frombuffer(r["piece_h"], dtype=float).copy()
        pc = np.frombuffer(r["piece_c"], dtype=float).reshape(len(pt), r["ncoef"], n).copy()
        sol = DenseSolution(pt, ph, pc)
    yf = np.frombuffer(r["y_final"], dtype=float).copy()
    return DDEResult(t=tout, y=yout, status=r["status"], message=r["message"], nfev=r["nfev"],
                     njev=r["njev"], nlu=r["nlu"], nsteps=r["nsteps"], nreject=r["nreject"],
                     t_final=r["t_final"], y_final=yf, method=method, hist_peak=r["hist_peak"],
                     states=tuple(m.states), sol=sol)
