"""Ready sweep tasks: a simulation measured over a late window, Hopf points along a parameter."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence

import numpy as np

from ..analysis.hopf import hopf_points
from ..model import DDEModel
from ..models import as_model
from ..simulate.equilibrium import equilibrium, state_offsets
from ..simulate.integrate import METHODS, integrate
from ..simulate.measures import window_measures, window_times
from ..simulate.validate import check_grid, check_mapping, check_pair, check_real, positive

__all__ = ["HopfTask", "SimulationTask"]


@dataclasses.dataclass
class SimulationTask:
    """Simulate from the equilibrium plus a perturbation; measure the late oscillation.

    ``task(point)`` integrates ``model`` at ``params`` overridden by ``point`` over
    ``(0, t_end)`` from the constant past ``u* + perturb`` (``u*`` the
    equilibrium) and samples the last ``window`` time units every ``dt_eval``.

    Parameters
    ----------
    model : str or DDEModel
        Model name (``friction_lugre`` by default).
    params : mapping
        Fixed parameter overrides; each point overrides them in turn.
    t_end : float
        Integration time.
    perturb : mapping, optional
        Offsets added to the equilibrium, by state name (default: 1 on the first
        state).
    window : float
        Length of the measured window ``[t_end - window, t_end]``.
    rtol, atol : float
        Integrator tolerances.
    method : str
        Integrator method (see :func:`codegen.integrate`).
    dt_eval : float
        Sample spacing over the window.

    Notes
    -----
    A call returns a dict over the window: ``ptp_<state>`` (peak-to-peak of
    each state, e.g. ``ptp_x``), ``period`` (mean spacing of the upward
    crossings of the mean of the first state; NaN with fewer than two, so make
    the window a few periods long), ``status`` (integrator status, 0 on
    success; on failure the measures use the samples reached, NaN if none).
    Friction models (a state ``v`` and a parameter ``v_b``) add ``max_abs_v``
    (max ``|v|``) and ``stick_fraction`` (fraction of samples with relative
    velocity ``v_b - v <= 0``).
    """

    model: str | DDEModel = "friction_lugre"
    params: Mapping[str, float] = dataclasses.field(default_factory=dict)
    t_end: float = 100.0
    perturb: Mapping[str, float] | None = None
    window: float = 50.0
    rtol: float = 1e-6
    atol: float = 1e-9
    method: str = "auto"
    dt_eval: float = 0.01

    def __post_init__(self):
        m = as_model(self.model)
        self.params = check_mapping(self.params, "params")
        m.resolve(self.params)
        self.t_end = positive(self.t_end, "t_end")
        self.window = positive(self.window, "window")
        if self.window > self.t_end:
            raise ValueError(f"window must be <= t_end, got window={self.window}, t_end={self.t_end}")
        self.dt_eval = positive(self.dt_eval, "dt_eval")
        check_grid(self.window, self.dt_eval, "dt_eval", 2 * m.n, "window samples")
        self.rtol = positive(self.rtol, "rtol")
        self.atol = positive(self.atol, "atol")
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {', '.join(METHODS)}, got {self.method!r}")
        self.perturb = {m.states[0]: 1.0} if self.perturb is None else check_mapping(self.perturb, "perturb")
        state_offsets(m, self.perturb, "perturb")

    @property
    def model_name(self) -> str:
        return self.model.name if isinstance(self.model, DDEModel) else str(self.model)

    def describe(self) -> dict:
        """JSON-serialisable description (identifies the sweep)."""
        return {"task": "SimulationTask", "model": self.model_name,
                "params": {k: float(v) for k, v in sorted(self.params.items())},
                "t_end": self.t_end, "perturb": {k: float(v) for k, v in sorted(self.perturb.items())},
                "window": self.window, "rtol": float(self.rtol), "atol": float(self.atol),
                "method": self.method, "dt_eval": self.dt_eval}

    def __call__(self, point: Mapping[str, float]) -> dict[str, float]:
        m = as_model(self.model)
        vals = m.resolve({**self.params, **point})
        u0 = equilibrium(m, vals) + state_offsets(m, self.perturb, "perturb")
        te = window_times(self.t_end - self.window, self.t_end, self.dt_eval)
        r = integrate(m, vals, (0.0, self.t_end), u0, method=self.method, rtol=self.rtol,
                      atol=self.atol, t_eval=te)
        friction = "v" in m.states and "v_b" in vals
        v = r.y[m.states.index("v")] if friction else None
        meas = window_measures(r.t, r.y[0], v, vals.get("v_b"))
        out = {f"ptp_{s}": (float(np.ptp(r.y[i])) if len(r.t) else math.nan) for i, s in enumerate(m.states)}
        out["period"] = meas["period"]
        if friction:
            out["max_abs_v"], out["stick_fraction"] = meas["max_abs_v"], meas["stick_fraction"]
        out["status"] = int(r.status)
        return out


@dataclasses.dataclass
class HopfTask:
    """Hopf points of the equilibrium along one parameter, at each sweep point.

    Parameters
    ----------
    model : str or DDEModel
    vary : str
        The parameter searched (must not be swept).
    bounds : (lo, hi)
        Search interval of ``vary``.
    params : mapping
        Fixed parameter overrides; each point overrides them in turn.
    grid : int
        Initial grid of the search (see :func:`codegen.analysis.hopf_points`).

    Notes
    -----
    A call returns a dict: ``n_hopf`` (number of Hopf points in ``bounds``),
    ``first_value`` and ``first_omega`` (the lowest one's parameter value and
    frequency, NaN if none), ``first_crossing`` (+1 when the pair enters the
    right half-plane as ``vary`` increases, -1 otherwise, 0 if none).
    """

    model: str | DDEModel
    vary: str
    bounds: Sequence[float]
    params: Mapping[str, float] = dataclasses.field(default_factory=dict)
    grid: int = 400

    def __post_init__(self):
        m = as_model(self.model)
        if self.vary not in m.param_names:
            raise ValueError(f"unknown parameter {self.vary!r} for vary; known: {', '.join(m.param_names)}")
        self.bounds = tuple(check_real(b, "bounds") for b in check_pair(self.bounds, "bounds"))
        if len(self.bounds) != 2 or not self.bounds[0] < self.bounds[1]:
            raise ValueError(f"bounds must be (lo, hi) with lo < hi, got {self.bounds}")
        self.params = check_mapping(self.params, "params")
        m.resolve(self.params)

    @property
    def model_name(self) -> str:
        return self.model.name if isinstance(self.model, DDEModel) else str(self.model)

    def describe(self) -> dict:
        """JSON-serialisable description (identifies the sweep)."""
        return {"task": "HopfTask", "model": self.model_name, "vary": self.vary,
                "bounds": list(self.bounds), "grid": int(self.grid),
                "params": {k: float(v) for k, v in sorted(self.params.items())}}

    def validate(self, point: Mapping[str, float]) -> None:
        """A sweep point may not set the searched parameter."""
        if self.vary in point:
            raise ValueError(f"parameter {self.vary!r} is searched by HopfTask and cannot be swept")

    def __call__(self, point: Mapping[str, float]) -> dict[str, float]:
        self.validate(point)
        pts = hopf_points(as_model(self.model), {**self.params, **point}, self.vary, self.bounds,
                          grid=self.grid)
        first = pts[0] if pts else None
        return {"n_hopf": len(pts),
                "first_value": float(first.value) if first else math.nan,
                "first_omega": float(first.omega) if first else math.nan,
                "first_crossing": (1 if first.crossing == "+" else -1) if first else 0}
