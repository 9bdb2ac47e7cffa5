"""The flagship model: a block on a moving belt with delayed normal feedback.

Non-dimensional equations (seed paper, eq. (3); SPEC section 1)::

    x'' + 2 xi x' + x = (N0 + Kc (x(t - T) - x(t))) f(v_r),   v_r = v_b - x'

with the friction per unit normal load ``f`` from a :class:`FrictionLaw`
(LuGre by default).  States ``x, v (= x'), z...`` in this order.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from ..model import Constraint, DDEModel, Param, delayed_symbol, state_symbol
from .friction import FrictionLaw, friction_law

__all__ = ["friction_oscillator", "nondimensionalize", "dimensionalize", "DIMENSIONAL_NAMES"]

_OSC_PARAMS = (
    Param("xi", 0.05, doc="damping ratio C/(2 M omega0)"),
    Param("N0", 1.0, doc="normal load without control"),
)
_CONTROL_PARAMS = (
    # v_b > 0 is the pure-sliding assumption of the equilibrium analysis.
    Param("v_b", 0.5, positive=True, doc="belt velocity", bounds=(0.05, 3.0)),
    Param("Kc", 0.0, doc="control gain", bounds=(0.0, 3.0)),
    Param("T", 1.0, doc="control delay", bounds=(0.05, 10.0)),
)

_LATEX = {
    "xi": r"\xi", "N0": "N_0", "mu_s": r"\mu_s", "mu_k": r"\mu_k", "v_s": "v_s",
    "sigma0": r"\sigma_0", "sigma1": r"\sigma_1", "sigma2": r"\sigma_2", "v_d": "v_d",
    "v_b": "v_b", "Kc": "K_c", "T": "T",
}


def friction_oscillator(friction: str | FrictionLaw = "lugre") -> DDEModel:
    """The belt–friction oscillator with delayed normal control (the flagship).

    Parameters
    ----------
    friction : str or FrictionLaw
        ``"lugre"`` (default), ``"lugre_vdamp"``, ``"stribeck"`` or a user law.

    Returns
    -------
    DDEModel
        States ``(x, v, *law.states)``, parameters
        ``xi, N0, <law params>, v_b, Kc, T`` with the P0 defaults, one delay ``T``.
        Its name is ``friction_<law>``.
    """
    law = friction_law(friction)
    x, v = state_symbol("x"), state_symbol("v")
    p = {q.name: q.symbol for q in _OSC_PARAMS + tuple(law.params) + _CONTROL_PARAMS}
    v_r = p["v_b"] - v
    f, dz = law.build(v_r)
    normal = p["N0"] + p["Kc"] * (delayed_symbol("x", "T") - x)
    rhs = [v, -2 * p["xi"] * v - x + normal * f, *dz]
    params = _OSC_PARAMS + tuple(law.params) + _CONTROL_PARAMS
    states = ("x", "v", *law.states)
    return DDEModel(
        name=f"friction_{law.name}",
        states=states,
        params=params,
        delays=("T",),
        rhs=rhs,
        description=(
            "Block on a moving belt, x'' + 2 xi x' + x = (N0 + Kc (x(t-T) - x)) f(v_b - x'), "
            f"with friction: {law.doc}."
        ),
        equilibrium_guess={"x": 0.25, "v": 0.0, **{s: 0.0 for s in law.states}},
        constraints=tuple(law.constraints)
        + (Constraint("v_b", lambda q: q["v_b"] > 0,
                      "v_b must be > 0: the sliding equilibrium assumes pure sliding "
                      "(v_r = v_b > 0), got v_b={v_b:g}", scope="equilibrium"),),
        latex_names=_LATEX,
        control_gain="Kc",
        default_vary="v_b",
        default_plane=("Kc", "T"),
    )


# -- dimensional <-> non-dimensional (SPEC section 1 scalings) ----------------

#: Dimensional inputs: mass M, stiffness K, damping C, gravity g, normal load
#: N0_star, control gain Kc_star, delay T_star, belt velocity V_b, Stribeck
#: velocity V_s, LuGre sigma0_star [1/m], sigma1_star [s/m], sigma2_star [s/m],
#: decay velocity V_d; mu_s and mu_k are dimensionless already.
DIMENSIONAL_NAMES = ("M", "K", "C", "g", "N0_star", "Kc_star", "T_star", "V_b", "V_s",
                     "V_d", "sigma0_star", "sigma1_star", "sigma2_star", "mu_s", "mu_k")


@dataclass(frozen=True)
class Scales:
    """Characteristic scales: ``omega0 = sqrt(K/M)``, ``x0 = g/omega0^2``."""

    omega0: float
    x0: float

    @property
    def v0(self) -> float:
        return self.omega0 * self.x0


def _scales(M: float, K: float, g: float) -> Scales:
    for name, val in (("M", M), ("K", K), ("g", g)):
        if not (isinstance(val, (int, float)) and math.isfinite(val) and val > 0):
            raise ValueError(f"{name} must be a finite number > 0, got {val!r}")
    omega0 = math.sqrt(K / M)
    return Scales(omega0, g / omega0**2)


def nondimensionalize(dim: Mapping[str, float]) -> dict[str, float]:
    """Dimensional data (SI) to the model's non-dimensional parameters.

    ``omega0 = sqrt(K/M)``, ``x0 = g/omega0^2``, ``xi = C/(2 M omega0)``,
    ``N0 = N0*/(M omega0^2 x0)``, ``Kc = Kc*/(M omega0^2)``, ``T = omega0 T*``,
    ``v = V/(omega0 x0)`` for every velocity, ``sigma0 = sigma0* x0``,
    ``sigma1 = sigma1* omega0 x0``, ``sigma2 = sigma2* omega0 x0``.

    Parameters
    ----------
    dim : mapping
        Keys among :data:`DIMENSIONAL_NAMES`; ``M``, ``K`` and ``g`` are required,
        the others are converted when present.

    Returns
    -------
    dict
        Non-dimensional parameters by their model names.
    """
    unknown = set(dim) - set(DIMENSIONAL_NAMES)
    if unknown:
        raise ValueError(f"unknown dimensional parameter(s) {sorted(unknown)}; "
                         f"known: {', '.join(DIMENSIONAL_NAMES)}")
    for k in ("M", "K", "g"):
        if k not in dim:
            raise ValueError(f"dimensional parameter {k} is required")
    for k, val in dim.items():
        if not math.isfinite(float(val)):
            raise ValueError(f"{k} must be finite, got {val}")
    M, K, g = float(dim["M"]), float(dim["K"]), float(dim["g"])
    s = _scales(M, K, g)
    out: dict[str, float] = {}
    conv = {
        "C": ("xi", lambda c: c / (2 * M * s.omega0)),
        "N0_star": ("N0", lambda n: n / (M * s.omega0**2 * s.x0)),
        "Kc_star": ("Kc", lambda k: k / (M * s.omega0**2)),
        "T_star": ("T", lambda t: s.omega0 * t),
        "V_b": ("v_b", lambda v: v / s.v0),
        "V_s": ("v_s", lambda v: v / s.v0),
        "V_d": ("v_d", lambda v: v / s.v0),
        "sigma0_star": ("sigma0", lambda a: a * s.x0),
        "sigma1_star": ("sigma1", lambda a: a * s.v0),
        "sigma2_star": ("sigma2", lambda a: a * s.v0),
        "mu_s": ("mu_s", float),
        "mu_k": ("mu_k", float),
    }
    for k, (name, fn) in conv.items():
        if k in dim:
            out[name] = float(fn(float(dim[k])))
    return out


def dimensionalize(nondim: Mapping[str, float], M: float, K: float, g: float = 9.81) -> dict[str, float]:
    """Inverse of :func:`nondimensionalize` for the given mass, stiffness and gravity."""
    s = _scales(M, K, g)
    conv = {
        "xi": ("C", lambda v: v * 2 * M * s.omega0),
        "N0": ("N0_star", lambda v: v * M * s.omega0**2 * s.x0),
        "Kc": ("Kc_star", lambda v: v * M * s.omega0**2),
        "T": ("T_star", lambda v: v / s.omega0),
        "v_b": ("V_b", lambda v: v * s.v0),
        "v_s": ("V_s", lambda v: v * s.v0),
        "v_d": ("V_d", lambda v: v * s.v0),
        "sigma0": ("sigma0_star", lambda v: v / s.x0),
        "sigma1": ("sigma1_star", lambda v: v / s.v0),
        "sigma2": ("sigma2_star", lambda v: v / s.v0),
        "mu_s": ("mu_s", float),
        "mu_k": ("mu_k", float),
    }
    out: dict[str, float] = {"M": float(M), "K": float(K), "g": float(g)}
    for k, val in nondim.items():
        if k not in conv:
            raise ValueError(f"unknown non-dimensional parameter {k!r}; known: {', '.join(conv)}")
        if not math.isfinite(float(val)):
            raise ValueError(f"{k} must be finite, got {val}")
        name, fn = conv[k]
        out[name] = float(fn(float(val)))
    return out


