"""Friction laws: the friction per unit normal load and its internal states.

A law provides, in terms of the relative velocity ``v_r = v_b - x'``:

* its internal states (e.g. the LuGre bristle deflection ``z``) and their
  right-hand sides,
* the friction force per unit normal load ``f(v_r, z)``,
* its parameters with defaults (P0 of the project's SPEC).

Adding a law takes a few lines: subclass :class:`FrictionLaw` (or build one from
functions) and register it with :func:`register_friction_law`.

References
----------
C. Canudas de Wit, H. Olsson, K. J. Åström, P. Lischinsky, "A new model for
control of systems with friction", IEEE TAC 40 (1995) 419-425.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import sympy as sp

from ..model import Constraint, Param, param_symbol, state_symbol

__all__ = [
    "FrictionLaw",
    "FRICTION_LAWS",
    "friction_law",
    "register_friction_law",
    "stribeck_curve",
]

# Stribeck parameters shared by all laws of the library (P0).
_STRIBECK_PARAMS = (
    Param("mu_s", 0.4, doc="static friction coefficient"),
    Param("mu_k", 0.25, doc="kinetic (Coulomb) friction coefficient"),
    Param("v_s", 0.5, doc="Stribeck velocity"),
)


def _p(name: str) -> sp.Symbol:
    return param_symbol(name)


def stribeck_curve(v: sp.Expr) -> sp.Expr:
    """``g(v) = mu_k + (mu_s - mu_k) exp(-(v/v_s)^2)``, the Stribeck curve."""
    return _p("mu_k") + (_p("mu_s") - _p("mu_k")) * sp.exp(-((v / _p("v_s")) ** 2))


@dataclass(frozen=True)
class FrictionLaw:
    """A friction law with optional internal states.

    Parameters
    ----------
    name : str
        Registry name (``lugre``, ``lugre_vdamp``, ``stribeck``, ...).
    states : sequence of str
        Internal state names (appended after ``x, v`` in the oscillator).
    params : sequence of Param
        The law's parameters with defaults.
    force : callable
        ``force(v_r, z, dz) -> expr``: friction per unit normal load, given the
        relative velocity, the internal states ``z`` (tuple of symbols) and
        their derivatives ``dz`` (tuple of expressions).
    state_rhs : callable
        ``state_rhs(v_r, z) -> tuple of expr``: ``z'``.
    constraints : sequence of Constraint
        Validity checks on the law's parameters.
    doc : str
        One line, used in generated files.
    """

    name: str
    states: Sequence[str]
    params: Sequence[Param]
    force: Callable[[sp.Expr, tuple, tuple], sp.Expr]
    state_rhs: Callable[[sp.Expr, tuple], tuple]
    constraints: Sequence[Constraint] = ()
    doc: str = ""

    def build(self, v_r: sp.Expr) -> tuple[sp.Expr, tuple[sp.Expr, ...]]:
        """Return ``(f, z')`` as expressions of ``v_r`` and the internal states."""
        z = tuple(state_symbol(s) for s in self.states)
        dz = tuple(self.state_rhs(v_r, z))
        if len(dz) != len(z):
            raise ValueError(f"friction law {self.name}: state_rhs must return {len(z)} expressions")
        return sp.sympify(self.force(v_r, z, dz)), dz


_STRIBECK_CONSTRAINTS = (
    Constraint("v_s", lambda p: p["v_s"] > 0, "v_s must be > 0, got {v_s:g}"),
)
_LUGRE_CONSTRAINTS = _STRIBECK_CONSTRAINTS + (
    Constraint("sigma0", lambda p: p["sigma0"] >= 0, "sigma0 must be >= 0, got {sigma0:g}"),
    Constraint("sigma0", lambda p: p["sigma0"] > 0,
               "sigma0 must be > 0 for the sliding equilibrium (z* = g(v_b)/sigma0), got {sigma0:g}",
               scope="equilibrium"),
    Constraint("mu_k", lambda p: p["mu_k"] > 0 and p["mu_s"] > 0,
               "mu_k and mu_s must be > 0 (g(v_r) divides the bristle law), got "
               "mu_k={mu_k:g}, mu_s={mu_s:g}"),
)


def _lugre_state(v_r, z):
    (zz,) = z
    # |v_r| keeps the law valid through stick-slip (v_r changes sign).
    return (v_r - _p("sigma0") * sp.Abs(v_r) * zz / stribeck_curve(v_r),)


def _lugre_force(sigma1: Callable[[sp.Expr], sp.Expr]):
    def force(v_r, z, dz):
        (zz,) = z
        (dzz,) = dz
        return _p("sigma0") * zz + sigma1(v_r) * dzz + _p("sigma2") * v_r
    return force


_LUGRE_PARAMS = _STRIBECK_PARAMS + (
    Param("sigma0", 1000.0, doc="bristle stiffness"),
    Param("sigma1", 31.6, doc="bristle (micro-)damping"),
    Param("sigma2", 0.0, doc="viscous friction"),
)

LUGRE = FrictionLaw(
    name="lugre",
    states=("z",),
    params=_LUGRE_PARAMS,
    force=_lugre_force(lambda v: _p("sigma1")),
    state_rhs=_lugre_state,
    constraints=_LUGRE_CONSTRAINTS,
    doc="LuGre law with constant micro-damping sigma1",
)

LUGRE_VDAMP = FrictionLaw(
    name="lugre_vdamp",
    states=("z",),
    params=_LUGRE_PARAMS + (Param("v_d", 0.1, doc="micro-damping decay velocity"),),
    force=_lugre_force(lambda v: _p("sigma1") * sp.exp(-((v / _p("v_d")) ** 2))),
    state_rhs=_lugre_state,
    constraints=_LUGRE_CONSTRAINTS
    + (Constraint("v_d", lambda p: p["v_d"] > 0, "v_d must be > 0, got {v_d:g}"),),
    doc="LuGre law with velocity-dependent micro-damping sigma1*exp(-(v_r/v_d)^2)",
)

STRIBECK = FrictionLaw(
    name="stribeck",
    states=(),
    params=_STRIBECK_PARAMS + (Param("sigma2", 0.0, doc="viscous friction"),),
    # sign(v_r) g(v_r): the steady state of LuGre (sigma0 -> infinity limit).
    force=lambda v_r, z, dz: sp.sign(v_r) * stribeck_curve(v_r) + _p("sigma2") * v_r,
    state_rhs=lambda v_r, z: (),
    constraints=_STRIBECK_CONSTRAINTS,
    doc="static Stribeck law sign(v_r) g(v_r) + sigma2 v_r (the sigma0 -> infinity limit of LuGre)",
)

FRICTION_LAWS: dict[str, FrictionLaw] = {}


def register_friction_law(law: FrictionLaw) -> FrictionLaw:
    """Make ``law`` available by name to :func:`codegen.models.friction_oscillator`."""
    if not law.name.isidentifier():
        raise ValueError(f"friction law name must be an identifier, got {law.name!r}")
    FRICTION_LAWS[law.name] = law
    return law


for _law in (LUGRE, LUGRE_VDAMP, STRIBECK):
    register_friction_law(_law)


def friction_law(name: str | FrictionLaw) -> FrictionLaw:
    """Look a law up by name (or pass a :class:`FrictionLaw` through)."""
    if isinstance(name, FrictionLaw):
        return name
    try:
        return FRICTION_LAWS[name]
    except KeyError:
        raise ValueError(
            f"unknown friction law {name!r}; known: {', '.join(sorted(FRICTION_LAWS))}"
        ) from None


def law_param_values(law: FrictionLaw) -> Mapping[str, float]:
    return {p.name: p.default for p in law.params}
