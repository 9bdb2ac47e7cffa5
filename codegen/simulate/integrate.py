"""``integrate``: compiled DDE integration with a ``solve_ivp``-like interface.

The step loop, history, delayed lookups and both methods run in C
(``csrc/``); this module validates arguments, converts the history and wraps
the result.  The GIL is released during the integration, so calls from
several threads run in parallel and give results identical to serial calls.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from ..build.extension import extension_for_model
from ..model import DDEModel
from ..models import as_model
from .equilibrium import state_scales
from .history import convert_history
from .result import STATUS, DDEResult, DenseSolution
from .validate import check_span, finite_array, positive

__all__ = ["CHECK_STIFFNESS", "DDEResult", "DenseSolution", "DEFAULT_MAX_OUTPUT_BYTES", "STATUS", "integrate",
           "METHODS"]

#: Default work limit of :func:`integrate` (accepted steps).
DEFAULT_MAX_STEPS = 10_000_000

#: Default cap on the stored output of :func:`integrate` (bytes).
DEFAULT_MAX_OUTPUT_BYTES = float(2**30)
#: Largest ``max_steps`` (a C ``long`` of 64 bits holds it with room to spare).
MAX_STEPS_LIMIT = 2**62


def _owned(buf) -> np.ndarray:
    """The doubles of a result buffer of the extension, without a copy when it hands them over."""
    a = np.frombuffer(buf, dtype=float)
    return a if a.flags.writeable else a.copy()     # bytes (an extension built before): copied


def physical_memory() -> float | None:
    """Bytes of physical memory of this machine (None where the OS does not say)."""
    import os
    try:
        return float(os.sysconf("SC_PAGE_SIZE")) * float(os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return None


#: Methods: explicit Dormand–Prince 5(4) and the L-stable Rosenbrock RODAS4.
METHODS = ("auto", "dopri5", "rodas4")


#: Stiffness ratio of the initial Jacobian above which ``check_accuracy="auto"`` checks.
CHECK_STIFFNESS = 1e6


def stiffness_ratio(ext, name: str, p: np.ndarray, u0: np.ndarray, nd: int, n: int) -> float:
    """Fastest decay rate of the Jacobian at the start over the slower modes' rates (inf if not finite)."""
    J = np.frombuffer(ext.kernel(name, "jac_u", 0.0, u0, np.ascontiguousarray(np.tile(u0, nd)), p),
                      dtype=float).reshape(n, n)
    if not np.all(np.isfinite(J)):
        return math.inf
    ev = np.linalg.eigvals(J)
    fast = -ev.real.min() if len(ev) else 0.0
    slow = max(1.0, float(np.abs(ev[np.abs(ev.real) < 0.5 * fast]).max(initial=0.0)))
    return float(fast / slow)


#: Stiffness ratio above which ``method="auto"`` picks ``rodas4``.
AUTO_STIFFNESS = 50.0


def parse_atol(atol, n: int) -> np.ndarray | None:
    """``atol`` as a contiguous array (n,) of positive values (None stays None: the default)."""
    if atol is None:
        return None
    arr = finite_array(np.broadcast_to(np.asarray(atol, dtype=float), (n,))
                       if np.ndim(atol) == 0 else atol, "atol", (n,))
    if np.any(arr <= 0):
        raise ValueError(f"atol must be > 0, got {atol}")
    return np.ascontiguousarray(arr, dtype=float)


def solver_setup(m: DDEModel, vals: Mapping[str, float], p: np.ndarray, history, t0: float,
                 rtol: float, atol_arr: np.ndarray | None, method: str, want_stiffness: bool = False):
    """The history in the extension's form, the extension, the absolute tolerances, the method
    and the stiffness ratio at the initial state.

    ``atol_arr`` None: the per-state default ``1e-3 rtol`` times the state scales;
    ``method`` ``"auto"``: chosen from the stiffness ratio (:func:`stiffness_ratio`), which is
    returned when it was computed for that or ``want_stiffness`` asked for it (else None).
    """
    n = m.n
    max_delay = max((vals[d] for d in m.delays), default=0.0)
    hist = convert_history(history, n, t0, max_delay)
    ext = extension_for_model(m)
    ratio = None
    if method == "auto" or atol_arr is None or want_stiffness:
        u0 = hist[1] if hist[0] == "constant" else (
            hist[2][-1] if hist[0] == "samples" else np.asarray(history(t0), float))
        u0 = np.ascontiguousarray(np.broadcast_to(np.asarray(u0, dtype=float).ravel(), (n,))
                                  if np.size(u0) in (1, n) else np.zeros(n), dtype=float)
        if atol_arr is None:
            atol_arr = np.ascontiguousarray(1e-3 * rtol * state_scales(m, vals, u0), dtype=float)
            atol_arr = np.maximum(atol_arr, 1e-300)
        if method == "auto" or want_stiffness:
            ratio = stiffness_ratio(ext, m.name, p, u0, len(m.delays), n)
        if method == "auto":
            method = "rodas4" if ratio > AUTO_STIFFNESS else "dopri5"
    return hist, ext, atol_arr, method, ratio


def integrate(model: str | DDEModel, params: Mapping[str, float] | None = None,
              t_span: Sequence[float] = (0.0, 100.0),
              history: np.ndarray | Sequence[float] | tuple | Callable | None = None, *,
              method: str = "auto", rtol: float = 1e-6, atol: float | Sequence[float] | None = None,
              t_eval: Sequence[float] | None = None, max_step: float = math.inf,
              first_step: float | None = None, max_steps: int = DEFAULT_MAX_STEPS,
              dense_output: bool = False, disc_order: int | None = None,
              max_output_bytes: float = DEFAULT_MAX_OUTPUT_BYTES,
              check_accuracy: bool | str = "auto", shortcuts: bool = True) -> DDEResult:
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
        for stiff problems such as LuGre friction; a step over which a real
        eigenvalue of the Jacobian crosses ``1/(h gamma)`` (a fast mode turning
        unstable: the break-away that ends a stick phase) is rejected and halved.
        ``auto`` picks ``rodas4`` when the Jacobian at the start has modes 50x
        faster than the others.
    rtol, atol : float or array (n,)
        Tolerances, as in SciPy (error norm: RMS of ``err / (atol + rtol |y|)``).
        Default ``atol`` (None): per component, ``1e-3 rtol s_i`` with ``s_i`` the
        scale of state ``i`` (:func:`~codegen.simulate.equilibrium.state_scales`:
        ``|u*_i|`` at the equilibrium, else ``|u0_i|``, else 1), so that every state
        is controlled to about ``1e-3 rtol`` of its own size -- the LuGre bristle
        deflection ``z ~ g(v_b)/sigma0`` (3e-6 at sigma0 = 1e5, 3e-9 at 1e8) included.
        A fixed ``atol`` above a state's scale leaves that state without error control.
        Measured (``tests/test_integrate.py::test_default_tolerances_converge_for_stiff_lugre``):
        with the defaults, ``x(20)`` of stick-slip LuGre is within ``10 rtol`` of the
        converged value at sigma0 = 1e5, 1e8 and 1e10 (rtol 1e-5 and 1e-6).
    t_eval : array, optional
        Output times in ``[t0, t1]``, increasing; default: every accepted step.
    max_step : float
        Largest step. Steps are also capped at the smallest delay, so that
        delayed arguments always lie in accepted history.
    first_step : float, optional
        Initial step; default automatic.
    max_steps : int
        Work limit, in ``[1, 2**62]``; exceeding it returns ``status=-1`` with the
        partial result.
    dense_output : bool
        Keep every step's polynomial and return ``sol`` (``8 (2 + 6 n)`` bytes per
        step, 160 B for the friction oscillator, besides ``8 (1 + n)`` per output sample).
    max_output_bytes : float
        Cap on the stored output (samples at every step or at ``t_eval``, plus the
        dense pieces); default :data:`DEFAULT_MAX_OUTPUT_BYTES` (1 GiB).  When a step
        would exceed it, the integration stops with ``status=-10`` (``output_full``)
        and the partial result.  ``t_eval`` that cannot fit, or a cap larger than the
        machine's memory, is refused up front.  ``math.inf``: no cap.  The arrays
        are handed from the C core to NumPy without a copy, so the peak memory is
        about one cap (plus one copy of the output samples ``y``, transposed to
        rows per state).
    disc_order : int, optional
        Track the initial discontinuity at ``t0 + sum m_k T_k`` for
        ``sum m_k <= disc_order`` (default: the method's order).
    check_accuracy : bool or "auto"
        Integrate again with tolerances ten times tighter and compare at the output
        times; when the difference exceeds ``10 (atol + rtol |y|)`` (the requested
        accuracy is not met), the result has ``status=1`` (``accuracy_not_met``) and the
        message gives the estimated error.  Doubles (or more) the cost.  ``"auto"``
        (default): only for very stiff runs, where the Jacobian at the start has a mode
        ``CHECK_STIFFNESS`` (1e6) times faster than the others (LuGre with sigma0
        above about 1e6), where the error estimate of a linearly implicit method is
        least reliable.  The automatic check compares at ``t_eval``,
        or at ``t_span[1]`` when the output is every step (the times of fast fronts
        shift by rounding-level amounts between runs); ``True`` compares at every
        output time.
    shortcuts : bool
        ``True`` (default): a retry after a rejected ``rodas4`` attempt reuses
        the Jacobian (and ``f_t``) of the same ``(t, y)``, and the delayed
        states are not looked up when ``df/dud`` vanishes identically: when
        the gate parameter of every delay, found symbolically at build time
        (:mod:`codegen.derive.gates`; the feedback gain ``Kc`` of the
        flagship), is exactly 0.  ``False``: the reference path (a Jacobian per
        attempt, every lookup).  Results are the same; only ``njev``, ``nlu``
        and the time differ.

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
    m = as_model(model)
    vals = m.resolve(params)
    p = np.ascontiguousarray(m.param_vector(vals), dtype=float)
    t0, t1 = check_span(t_span)
    rtol = positive(rtol, "rtol")
    n = m.n
    atol_arr = parse_atol(atol, n)
    max_step = positive(max_step, "max_step", allow_inf=True)
    fs = 0.0 if first_step is None else positive(first_step, "first_step")
    if isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer)) \
            or not 1 <= max_steps <= MAX_STEPS_LIMIT:
        raise ValueError(f"max_steps must be a positive integer <= 2**62, got {max_steps!r}")
    cap = positive(max_output_bytes, "max_output_bytes", allow_inf=True)
    mem = physical_memory()
    if math.isfinite(cap) and mem is not None and cap > mem:
        raise ValueError(f"max_output_bytes={cap:.3g} exceeds the machine's memory ({mem:.3g} bytes)")
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    if not (isinstance(check_accuracy, bool | np.bool_) or check_accuracy == "auto"):
        raise ValueError(f"check_accuracy must be True, False or 'auto', got {check_accuracy!r}")
    if not isinstance(shortcuts, bool | np.bool_):
        raise ValueError(f"shortcuts must be True or False, got {shortcuts!r}")
    if disc_order is None:
        disc = -1
    elif isinstance(disc_order, (int, np.integer)) and 0 <= disc_order <= 64:
        disc = int(disc_order)
    else:
        raise ValueError(f"disc_order must be an integer in [0, 64], got {disc_order!r}")
    te = None
    if t_eval is not None:
        te = finite_array(t_eval, "t_eval")
        if te.ndim != 1 or len(te) == 0:
            raise ValueError("t_eval must be a non-empty 1-D array")
        if np.any(np.diff(te) <= 0):
            raise ValueError("t_eval must be strictly increasing")
        if te[0] < t0 or te[-1] > t1:
            raise ValueError(f"t_eval must lie in t_span [{t0}, {t1}]")
        need = 8.0 * (1 + n) * len(te)
        if need > cap:
            raise ValueError(f"t_eval needs {need:.3g} bytes of output, above max_output_bytes={cap:.3g}")
    auto_check = check_accuracy == "auto"
    hist, ext, atol_arr, method, ratio = solver_setup(m, vals, p, history, t0, rtol, atol_arr, method,
                                                      want_stiffness=auto_check)
    every_output = check_accuracy is not True and te is None
    if auto_check:
        check_accuracy = ratio > CHECK_STIFFNESS
    r = ext.solve(m.name, p, t0, t1, hist, rtol, atol_arr, fs, max_step, int(max_steps), method,
                  int(bool(dense_output)), disc, te, not shortcuts, 0.0 if math.isinf(cap) else cap)
    # the extension hands over its arrays (no copy): a copy here would double the peak memory
    tout = _owned(r["t"])
    yout = np.frombuffer(r["y"], dtype=float).reshape(len(tout), n).T.copy()   # rows per state
    sol = None
    if dense_output:
        pt = _owned(r["piece_t"])
        ph = _owned(r["piece_h"])
        pc = _owned(r["piece_c"]).reshape(len(pt), r["ncoef"], n)
        sol = DenseSolution(pt, ph, pc)
    yf = np.frombuffer(r["y_final"], dtype=float).copy()
    status, message = r["status"], r["message"]
    if check_accuracy and status == 0:
        # "auto" compares at t_eval, or at the end of an every-step output: the times of
        # fast fronts (a bristle state flipping sign) move by rounding-level amounts
        # between the two runs, so comparing every step would flag them at any rtol
        at, yat = (tout[-1:], yout[:, -1:]) if every_output else (tout, yout)
        fine = ext.solve(m.name, p, t0, t1, hist, rtol / 10, atol_arr / 10, fs, max_step, int(max_steps),
                         method, 0, disc, np.ascontiguousarray(at), not shortcuts,
                         0.0 if math.isinf(cap) else cap)
        if fine["status"] != 0:
            status, message = 1, f"{message}; accuracy check at rtol/10 failed: {fine['message']}"
        else:
            yref = np.frombuffer(fine["y"], dtype=float).reshape(len(at), n).T
            dev = np.abs(yat - yref) / (atol_arr[:, None] + rtol * np.abs(yref))
            ratio = float(np.max(dev, initial=0.0))
            if not ratio <= 10.0:
                k = int(np.argmax(np.max(dev, axis=1)))
                status = 1
                message = (f"{message}; accuracy not met: the solution differs from one at rtol/10 by "
                           f"{ratio:.3g} times the tolerance (state {m.states[k]}); lower rtol")
    return DDEResult(t=tout, y=yout, status=status, message=message, nfev=r["nfev"],
                     njev=r["njev"], nlu=r["nlu"], nsteps=r["nsteps"], nreject=r["nreject"],
                     t_final=r["t_final"], y_final=yf, method=method, hist_peak=r["hist_peak"],
                     states=tuple(m.states), sol=sol)
