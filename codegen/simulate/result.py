"""Result types of :func:`codegen.simulate.integrate`: status codes, the result and the dense solution."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["STATUS", "DDEResult", "DenseSolution"]

#: Status codes of the core (``dde_solver.h``) and their names.
STATUS = {
    1: "accuracy_not_met",
    0: "success",
    -1: "max_steps",
    -2: "step_underflow",
    -3: "nonfinite",
    -4: "kernel_error",
    -5: "memory",
    -6: "history_error",
    -7: "bad_input",
    -8: "singular_matrix",
    -9: "interrupted",
    -10: "output_full",
    -11: "tangent_dependent",
}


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

