"""The DDE model abstraction: states, parameters, constant delays, right-hand side.

A model is the input of the whole pipeline (derive -> emit -> compile -> drive).
It is described by SymPy expressions in the current states ``u_i(t)`` and the
delayed states ``u_i(t - T_k)``, where each delay ``T_k`` is one of the model's
parameters::

    u'(t) = f(t, u(t), u(t - T_1), ..., u(t - T_K); p)

Symbols are canonical: :func:`state_symbol`, :func:`param_symbol` and
:func:`delayed_symbol` always return the same SymPy symbol for the same name,
so models, derivations and emitted code agree on them.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import sympy as sp

__all__ = [
    "Constraint",
    "DDEModel",
    "Param",
    "TIME",
    "delayed_symbol",
    "param_symbol",
    "state_symbol",
]

#: The independent variable (non-dimensional time).
TIME = sp.Symbol("t", real=True)

_RESERVED = {"t", "lam", "omega", "branch", "E", "I", "pi"}


def state_symbol(name: str) -> sp.Symbol:
    """Canonical symbol of the current state ``name(t)``."""
    return sp.Symbol(name, real=True)


def param_symbol(name: str, positive: bool = False) -> sp.Symbol:
    """Canonical symbol of parameter ``name`` (``positive=True`` for sign-constrained ones)."""
    if positive:
        return sp.Symbol(name, positive=True)
    return sp.Symbol(name, real=True)


def delayed_symbol(state: str, delay: str) -> sp.Symbol:
    """Canonical symbol of the delayed state ``state(t - delay)``."""
    return sp.Symbol(f"{state}_dly_{delay}", real=True)


@dataclass(frozen=True)
class Param:
    """A model parameter.

    Parameters
    ----------
    name : str
        Identifier used in the API, the CLI (``--set NAME=VALUE``) and files.
    default : float
        Default value (must be finite).
    positive : bool
        Whether the symbol carries SymPy's ``positive`` assumption. Set it for
        parameters whose sign the analysis relies on (e.g. the belt velocity in
        the sliding equilibrium); values are then checked to be > 0.
    doc : str
        One-line description.
    bounds : (lo, hi), optional
        The declared range of the parameter: the default bounds of analyses that
        vary it (Hopf points, charts, branches) when none are given; without it
        those analyses require bounds.
    units : str, optional
        The parameter's units (``"1"`` for a pure number), written on sweep datasets
        beside ``doc``; empty when not declared.
    """

    name: str
    default: float
    positive: bool = False
    doc: str = ""
    bounds: tuple[float, float] | None = None
    units: str = ""

    @property
    def symbol(self) -> sp.Symbol:
        return param_symbol(self.name, self.positive)


@dataclass(frozen=True)
class Constraint:
    """A check on parameter values; ``test(values)`` must be true.

    ``scope`` is ``"always"`` (checked whenever parameters are resolved) or
    ``"equilibrium"`` (checked only by analyses about the equilibrium, e.g. the
    pure-sliding assumption ``v_b > 0`` of the friction oscillator).
    """

    param: str
    test: Callable[[Mapping[str, float]], bool]
    message: str
    scope: str = "always"


@dataclass
class DDEModel:
    """A system of DDEs with constant delays.

    Parameters
    ----------
    name : str
        Identifier (a valid C identifier); names the generated files.
    states : sequence of str
        State names, in order; the state vector is ``u = (states...)``.
    params : sequence of Param
        Parameters with defaults, in order; this is the order of ``p`` in C.
    delays : sequence of str
        Names of the parameters that are delays ``T_k`` (constant, > 0).
    rhs : sequence of sympy.Expr
        ``f_i`` for each state, in the symbols of :func:`state_symbol`,
        :func:`delayed_symbol` and :attr:`Param.symbol` (and optionally
        :data:`TIME`).
    description : str
        One paragraph, used in generated files.
    equilibrium : mapping of str to sympy.Expr, optional
        A closed-form equilibrium to use instead of ``sympy.solve`` (it is
        verified to zero the right-hand side).
    equilibrium_guess : mapping of str to float, optional
        Starting point (at default parameters) used to pick among several
        symbolic solutions, or for the numeric fallback.
    constraints : sequence of Constraint
        Extra validity checks beyond finiteness, delays > 0 and positivity.
    latex_names : mapping of str to str
        LaTeX for symbol names in the formula files (e.g. ``{"xi": r"\\xi"}``).
    control_gain : str, optional
        A gain parameter ``g`` with ``D = P_0 + g R (1 - e^{-lam T})`` (delayed
        feedback of a difference ``u(t-T) - u(t)``): its ``(g, T)``-plane Hopf
        curves are derived in closed form.
    default_vary : str, optional
        The parameter analyses along one parameter vary when none is named (the
        friction oscillator: ``v_b``); without it they require ``vary``.
    default_plane : (str, str), optional
        The parameter plane of charts when none is given (the friction oscillator:
        ``("Kc", "T")``); ranges from the parameters' ``bounds``.
    """

    name: str
    states: Sequence[str]
    params: Sequence[Param]
    delays: Sequence[str]
    rhs: Sequence[sp.Expr]
    description: str = ""
    equilibrium: Mapping[str, sp.Expr] | None = None
    equilibrium_guess: Mapping[str, float] | None = None
    constraints: Sequence[Constraint] = field(default_factory=tuple)
    latex_names: Mapping[str, str] = field(default_factory=dict)
    control_gain: str | None = None
    default_vary: str | None = None
    default_plane: tuple[str, str] | None = None

    def __post_init__(self) -> None:
        for nm in ("states", "params", "delays", "rhs", "constraints"):  # ValueError, not a TypeError below
            v = getattr(self, nm)
            if isinstance(v, (str, bytes)) or not isinstance(v, Iterable):
                raise ValueError(f"DDEModel {nm} must be a sequence, got {type(v).__name__}")
        if not isinstance(self.name, str):
            raise ValueError(f"model name must be a string, got {type(self.name).__name__}")
        self.states = tuple(self.states)
        self.params = tuple(self.params)
        self.delays = tuple(self.delays)
        self.rhs = tuple(sp.sympify(e) for e in self.rhs)
        self.constraints = tuple(self.constraints)
        for nm, kind in (("states", str), ("params", Param), ("delays", str), ("constraints", Constraint)):
            bad = [x for x in getattr(self, nm) if not isinstance(x, kind)]
            if bad:
                raise ValueError(f"DDEModel {nm} must hold {kind.__name__} items, "
                                 f"got {type(bad[0]).__name__}")
        if not self.name.isidentifier():
            raise ValueError(f"model name must be an identifier, got {self.name!r}")
        names = list(self.states) + [p.name for p in self.params]
        for nm in names:
            if not nm.isidentifier() or nm in _RESERVED or "_dly_" in nm:
                raise ValueError(f"invalid or reserved symbol name {nm!r} in model {self.name}")
        if len(set(names)) != len(names):
            raise ValueError(f"duplicate state/parameter names in model {self.name}: {names}")
        if not self.states:
            raise ValueError("states must not be empty")
        if len(self.rhs) != len(self.states):
            raise ValueError(
                f"rhs must have one expression per state ({len(self.states)}), got {len(self.rhs)}"
            )
        pnames = {p.name for p in self.params}
        for d in self.delays:
            if d not in pnames:
                raise ValueError(f"delay {d!r} is not a parameter of model {self.name}")
        if self.control_gain is not None and self.control_gain not in pnames:
            raise ValueError(f"control_gain {self.control_gain!r} is not a parameter of {self.name}")
        named = [self.default_vary] if self.default_vary is not None else []
        for nm in named + list(self.default_plane or []):
            if nm not in pnames:
                raise ValueError(f"default_vary/default_plane: {nm!r} is not a parameter of {self.name}")
        for p in self.params:
            if p.bounds is not None:
                lo, hi = (float(b) for b in p.bounds)
                if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                    raise ValueError(f"bounds of parameter {p.name} must be finite with lo < hi, "
                                     f"got {p.bounds}")
        for p in self.params:
            if not math.isfinite(p.default):
                raise ValueError(f"default of parameter {p.name} must be finite, got {p.default}")
        allowed = set(self.state_symbols) | set(self.param_symbols) | {TIME}
        for d in self.delays:
            allowed |= set(self.delayed_symbols(d))
        for i, e in enumerate(self.rhs):
            extra = e.free_symbols - allowed
            if extra:
                raise ValueError(
                    f"rhs of {self.states[i]!r} uses unknown symbols "
                    f"{sorted(map(str, extra))}; use state_symbol/param_symbol/delayed_symbol"
                )

    # -- symbols -------------------------------------------------------------
    @property
    def n(self) -> int:
        return len(self.states)

    @property
    def param_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.params)

    @property
    def defaults(self) -> dict[str, float]:
        return {p.name: float(p.default) for p in self.params}

    @property
    def state_symbols(self) -> tuple[sp.Symbol, ...]:
        return tuple(state_symbol(s) for s in self.states)

    @property
    def param_symbols(self) -> tuple[sp.Symbol, ...]:
        return tuple(p.symbol for p in self.params)

    def param(self, name: str) -> sp.Symbol:
        for p in self.params:
            if p.name == name:
                return p.symbol
        raise ValueError(f"model {self.name} has no parameter {name!r}; it has {list(self.param_names)}")

    def delayed_symbols(self, delay: str) -> tuple[sp.Symbol, ...]:
        return tuple(delayed_symbol(s, delay) for s in self.states)

    @property
    def autonomous(self) -> bool:
        return not any(TIME in e.free_symbols for e in self.rhs)

    def latex_symbol_names(self) -> dict[sp.Symbol, str]:
        """LaTeX names for every symbol of the model (delayed states as ``x(t - T)``)."""
        out: dict[sp.Symbol, str] = {}
        for s in self.states:
            base = self.latex_names.get(s, sp.latex(sp.Symbol(s)))
            out[state_symbol(s)] = base
            for d in self.delays:
                dl = self.latex_names.get(d, sp.latex(sp.Symbol(d)))
                out[delayed_symbol(s, d)] = f"{base}(t - {dl})"
        for p in self.params:
            if p.name in self.latex_names:
                out[p.symbol] = self.latex_names[p.name]
        return out

    # -- parameter values ----------------------------------------------------
    def resolve(self, params: Mapping[str, float] | None = None, *, scope: str = "always",
                argname: str = "params") -> dict[str, float]:
        """Defaults overridden by ``params``, validated.

        Raises
        ------
        ValueError
            Naming the parameter, for unknown names, non-numeric or non-finite
            values, non-positive delays or positive-declared parameters, and
            failed model constraints (``scope="equilibrium"`` adds the checks
            that only the equilibrium analysis needs).
        """
        values = self.defaults
        if params is not None:
            if not isinstance(params, Mapping):
                raise ValueError(f"{argname} must be a mapping of parameter names to values")
            for k, v in params.items():
                if k not in values:
                    raise ValueError(
                        f"unknown parameter {k!r} for model {self.name}; "
                        f"known: {', '.join(self.param_names)}"
                    )
                try:
                    fv = float(v)
                except (TypeError, ValueError):
                    raise ValueError(f"parameter {k} must be a real number, got {v!r}") from None
                values[k] = fv
        for k, v in values.items():
            if not math.isfinite(v):
                raise ValueError(f"parameter {k} must be finite, got {v}")
        for d in self.delays:
            if values[d] <= 0:
                raise ValueError(f"delay {d} must be > 0, got {values[d]:g}")
        for c in self.constraints:
            if c.scope == "always" or c.scope == scope:
                if not c.test(values):
                    raise ValueError(c.message.format(**values))
        for p in self.params:
            # the positive assumption is used by the symbolic equilibrium analysis
            if p.positive and scope == "equilibrium" and values[p.name] <= 0:
                raise ValueError(f"parameter {p.name} must be > 0, got {values[p.name]:g}")
        return values

    def param_vector(self, values: Mapping[str, float]) -> list[float]:
        """Values in the model's parameter order (the ``p`` of the C kernels)."""
        return [float(values[p.name]) for p in self.params]

    # -- convenience ---------------------------------------------------------
    def substitutions(self, values: Mapping[str, float]) -> dict[sp.Symbol, float]:
        return {p.symbol: float(values[p.name]) for p in self.params}

    def switching_functions(self) -> list[tuple[str, Callable]]:
        """Where the right-hand side is not smooth: ``(text, fn(u, ud, p) -> (M,) array)`` per function.

        The arguments of ``Abs``, ``sign`` and ``Heaviside``, the differences of
        two-argument ``Max``/``Min`` and the relations of ``Piecewise``
        conditions (for LuGre friction: ``v - v_b``).  ``u``: shape (M, n),
        ``ud``: shape (M, nd, n), ``p``: the parameter vector.  Numeric
        (``lambdify`` to NumPy), so run-time code needs no SymPy.
        """
        found: list[sp.Expr] = []
        for e in self.rhs:
            for a in sp.preorder_traversal(e):
                if isinstance(a, (sp.Abs, sp.sign, sp.Heaviside)):
                    found.append(a.args[0])
                elif isinstance(a, (sp.Max, sp.Min)) and len(a.args) == 2:
                    found.append(a.args[0] - a.args[1])
                elif isinstance(a, sp.Piecewise):
                    for _, c in a.args:
                        if isinstance(c, sp.core.relational.Relational):
                            found.append(c.lhs - c.rhs)
        uniq: list[sp.Expr] = []
        for g in found:
            if g.free_symbols and not any(sp.expand(g - h) == 0 or sp.expand(g + h) == 0 for h in uniq):
                uniq.append(g)
        syms = list(self.state_symbols)
        for d in self.delays:
            syms += list(self.delayed_symbols(d))
        syms += list(self.param_symbols)
        n, nd = self.n, len(self.delays)
        out = []
        for g in uniq:
            f = sp.lambdify(syms, g, "numpy")

            def fn(u, ud, p, f=f):
                args = [u[:, i] for i in range(n)]
                args += [ud[:, k, i] for k in range(nd) for i in range(n)]
                args += list(p)
                return np.broadcast_to(np.asarray(f(*args), float), (u.shape[0],))
            out.append((str(g), fn))
        return out

    def __repr__(self) -> str:
        return (f"DDEModel({self.name!r}, states={list(self.states)}, "
                f"delays={list(self.delays)}, params={list(self.param_names)})")


def check_names(names: Iterable[str], known: Sequence[str], what: str) -> None:
    """Raise ``ValueError`` naming the first of ``names`` not in ``known``."""
    for nm in names:
        if nm not in known:
            raise ValueError(f"unknown {what} {nm!r}; known: {', '.join(known)}")
