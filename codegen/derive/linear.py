"""Symbolic linear analysis of a DDE model about its equilibrium (SymPy).

For ``u' = f(u(t), u(t - T_1), ..., u(t - T_K); p)`` with equilibrium ``u*``:

* Jacobians ``A_0 = df/du(t)`` and ``A_k = df/du(t - T_k)`` at ``u*``;
* characteristic matrix ``Delta(lam) = lam I - A_0 - sum_k A_k exp(-lam T_k)``;
* characteristic function ``D(lam) = det Delta(lam)``, collected as
  ``P(lam) + sum_m Q_m(lam) exp(-lam (m . T))`` over multi-indices ``m``;
* for one delay entering linearly (``D = P + Q e^{-lam T}``): the crossing
  polynomial ``|P(i w)|^2 - |Q(i w)|^2`` (even in ``w``) and the delays of the
  crossings ``T_k(w) = (arg(-Q(i w)/P(i w)) + 2 pi k)/w`` with ``arg`` in
  ``[0, 2 pi)``, i.e. the solutions of ``e^{-i w T} = -P(i w)/Q(i w)`` (SPEC
  writes ``arg(-P/Q)``, which is the same set with ``arg`` measured clockwise);
* for a gain ``g`` and delay ``T`` with ``D = P_0 + g R (1 - e^{-lam T})`` (the
  flagship's normal control): the closed-form Hopf curves in the ``(g, T)``
  plane, ``g(w) = |W|^2 / (2 Re W)``, ``T_k(w) = (2 atan2(Re W, Im W) + 2 pi k)/w``
  with ``W(w) = -P_0(i w)/R(i w)``.

References
----------
K. L. Cooke, P. van den Driessche, "On zeroes of some transcendental
equations", Funkcialaj Ekvacioj 29 (1986) 77-90 (crossing polynomial and delay
formula); J. K. Hale, S. M. Verduyn Lunel, "Introduction to Functional
Differential Equations", Springer 1993 (characteristic matrix).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import sympy as sp

from ..model import DDEModel, delayed_symbol, state_symbol

__all__ = [
    "LAM",
    "OMEGA",
    "KIDX",
    "Equilibrium",
    "LinearAnalysis",
    "derive_equilibrium",
    "derive_linear",
    "eq_dp_symbol",
    "eq_symbol",
    "exp_symbol",
]

#: The characteristic exponent, the crossing frequency and the branch index.
LAM = sp.Symbol("lam")
OMEGA = sp.Symbol("omega", positive=True)
KIDX = sp.Symbol("branch", integer=True)


def exp_symbol(delay: str) -> sp.Symbol:
    """Placeholder for ``exp(-lam * delay)`` while collecting ``D(lam)``."""
    return sp.Symbol(f"E_{delay}")


def eq_symbol(state: str) -> sp.Symbol:
    """Symbol of the equilibrium value ``u*_i`` of ``state`` when it has no closed form."""
    return sp.Symbol(f"{state}_eq", real=True)


def eq_dp_symbol(state: str, param: str) -> sp.Symbol:
    """Symbol of ``d u*_i / d p`` (numeric equilibrium: from the implicit function theorem)."""
    return sp.Symbol(f"d{state}_eq_d{param}", real=True)


def _tidy(e: sp.Expr) -> sp.Expr:
    # expand merges exp(a)*exp(-a) and gives a canonical, hash-independent form
    return sp.expand(sp.powsimp(sp.expand(e)))


class _Atoms:
    """Replace transcendental atoms by symbols so rational simplification is cheap.

    ``exp(c * b)`` with a rational ``c`` becomes ``X_b**c`` (one symbol per base
    ``b``), any other function application becomes its own symbol.  Everything
    is then a rational function and ``sympy.cancel`` gives a canonical form;
    :meth:`restore` puts the atoms back.
    """

    def __init__(self) -> None:
        self.fwd: dict[sp.Expr, sp.Symbol] = {}

    def _sym(self, key: sp.Expr, positive: bool) -> sp.Symbol:
        if key not in self.fwd:
            name = f"_atom{len(self.fwd)}"
            self.fwd[key] = sp.Symbol(name, positive=True) if positive else sp.Symbol(name, real=True)
        return self.fwd[key]

    def replace(self, e: sp.Expr) -> sp.Expr:
        e = sp.sympify(e)
        funcs = sorted(e.atoms(sp.Function), key=sp.default_sort_key)
        sub = {}
        for fa in funcs:
            if isinstance(fa, sp.exp):
                c, b = fa.args[0].as_coeff_Mul()
                if c.is_Rational:
                    # base exp(-b) (decaying for b = v^2/v_s^2 > 0): the cancelled forms
                    # then hold exp(-v^2/...) and cannot overflow for large velocities
                    sub[fa] = self._sym(sp.exp(-b), bool(b.is_real)) ** (-c)
                    continue
            sub[fa] = self._sym(fa, False)
        return e.xreplace(sub) if sub else e

    def restore(self, e: sp.Expr) -> sp.Expr:
        back = {v: k for k, v in self.fwd.items()}
        return sp.sympify(e).xreplace(back)

    def cancel(self, e: sp.Expr) -> sp.Expr:
        return sp.cancel(self.replace(e))


@dataclass
class Equilibrium:
    """The equilibrium ``u*`` of a model.

    Attributes
    ----------
    values : dict of str to sympy.Expr or None
        Closed form per state, or ``None`` when only a numeric solve is possible.
    method : str
        ``"given"`` (from the model, verified), ``"solve"`` (SymPy) or ``"numeric"``.
    notes : list of str
        Symbolic solutions that were skipped, each naming the term of the
        right-hand side that is not differentiable there (e.g. ``x**n`` at
        ``x = 0`` for a symbolic exponent ``n``).
    """

    values: dict[str, sp.Expr] | None
    method: str
    notes: list[str] = field(default_factory=list)

    def evaluate(self, model: DDEModel, params: Mapping[str, float]) -> list[float]:
        """Numeric ``u*`` (length n) at ``params`` (resolved in the equilibrium scope)."""
        vals = model.resolve(params, scope="equilibrium")
        if self.values is not None:
            sub = model.substitutions(vals)
            out = []
            for s in model.states:
                v = complex(sp.N(self.values[s].subs(sub), 17))
                if abs(v.imag) > 1e-12 * max(1.0, abs(v.real)):
                    raise ValueError(f"equilibrium of {model.name} is not real at these parameters")
                out.append(v.real)
            return out
        return _numeric_equilibrium(model, vals)


def _equilibrium_equations(model: DDEModel) -> list[sp.Expr]:
    sub = {}
    for d in model.delays:
        for s in model.states:
            sub[delayed_symbol(s, d)] = state_symbol(s)
    return [e.subs(sub) for e in model.rhs]


def _numeric_equilibrium(model: DDEModel, vals: Mapping[str, float]) -> list[float]:
    import numpy as np
    from scipy.optimize import fsolve

    eqs = [e.subs(model.substitutions(vals)) for e in _equilibrium_equations(model)]
    fun = sp.lambdify([model.state_symbols], eqs, "numpy")
    guess = model.equilibrium_guess or {}
    x0 = np.array([float(guess.get(s, 0.0)) for s in model.states])
    sol, info, ier, msg = fsolve(lambda u: np.asarray(fun(u), float), x0, full_output=True)
    if ier != 1 or not np.all(np.isfinite(sol)) or np.max(np.abs(info["fvec"])) > 1e-9:
        raise ValueError(f"no equilibrium of model {model.name} found numerically: {msg}")
    return [float(v) for v in sol]


def derive_equilibrium(model: DDEModel) -> Equilibrium:
    """Equilibrium in closed form (given by the model or by ``sympy.solve``), else numeric.

    Among several symbolic solutions the one closest to
    ``model.equilibrium_guess`` at the default parameters is taken.
    """
    eqs = _equilibrium_equations(model)
    syms = list(model.state_symbols)
    if model.equilibrium is not None:
        vals = {s: sp.sympify(model.equilibrium[s]) for s in model.states}
        sub = {state_symbol(s): v for s, v in vals.items()}
        for i, e in enumerate(eqs):
            if sp.simplify(e.subs(sub)) != 0:
                raise ValueError(f"given equilibrium of {model.name} does not zero rhs[{i}]")
        return Equilibrium({s: _tidy(v) for s, v in vals.items()}, "given")
    try:
        sols = sp.solve(eqs, syms, dict=True)
    except NotImplementedError:
        sols = []
    sols = [s for s in sols if all(v in s for v in syms)]
    notes: list[str] = []
    kept = []
    for sol in sols:
        bad = _nondifferentiable_term(model, eqs, sol)
        if bad is None:
            kept.append(sol)
        else:
            at = ", ".join(f"{v} = {sol[v]}" for v in syms)
            notes.append(f"equilibrium {at} skipped: the term {bad} of the right-hand side "
                         "is not differentiable there")
    sols = kept
    if not sols:
        return Equilibrium(None, "numeric", notes)
    if len(sols) > 1:
        guess = model.equilibrium_guess or {}
        sub = model.substitutions(model.defaults)

        def dist(sol):
            try:
                return sum(abs(complex(sol[state_symbol(s)].subs(sub)) - guess.get(s, 0.0)) ** 2
                           for s in model.states)
            except TypeError:
                return float("inf")
        sols = sorted(sols, key=lambda s: (dist(s), sp.default_sort_key(tuple(s[v] for v in syms))))
    best = sols[0]
    return Equilibrium({s: _tidy(best[state_symbol(s)]) for s in model.states}, "solve", notes)


def _bad(e: sp.Expr) -> bool:
    # 0**n with a symbolic exponent: 0, 1 or zoo depending on n (no value to linearise at)
    return e.has(sp.zoo, sp.nan, sp.oo, -sp.oo) or any(
        a.base == 0 and not a.exp.is_number for a in e.atoms(sp.Pow))


def _nondifferentiable_term(model: DDEModel, eqs: list[sp.Expr],
                            sol: Mapping[sp.Symbol, sp.Expr]) -> str | None:
    """The smallest term of the rhs whose Jacobian is not finite at ``sol``, or ``None``.

    A solution such as ``x = 0`` of ``x**n`` terms (symbolic ``n``) has no
    linearisation in general: the derivative ``n x**(n-1)`` is ``zoo`` there.
    """
    sub: dict[sp.Symbol, sp.Expr] = {}
    for s in model.states:
        sub[state_symbol(s)] = sol[state_symbol(s)]
        for d in model.delays:
            sub[delayed_symbol(s, d)] = sol[state_symbol(s)]
    xs = [*model.state_symbols, *(v for d in model.delays for v in model.delayed_symbols(d))]

    def bad_at(e: sp.Expr) -> bool:
        try:
            return any(_bad(sp.sympify(sp.diff(e, x)).xreplace(sub).doit()) for x in xs) \
                or _bad(sp.sympify(e).xreplace(sub))
        except (TypeError, ZeroDivisionError):
            return True

    if not any(bad_at(f) for f in model.rhs):
        return None
    # name the culprit: the smallest subexpression that is itself bad
    cands = sorted({a for f in model.rhs for a in sp.preorder_traversal(f)
                    if isinstance(a, sp.Basic) and a.free_symbols & set(xs)},
                   key=lambda a: (sp.count_ops(a), sp.default_sort_key(a)))
    shown = {delayed_symbol(s, d): sp.Symbol(f"{s}(t - {d})") for s in model.states for d in model.delays}
    for a in cands:
        if bad_at(a):
            return str(a.xreplace(shown))
    return "of the right-hand side"


@dataclass
class LinearAnalysis:
    """Everything the linear analysis derives for one model (all SymPy)."""

    model: DDEModel
    equilibrium: Equilibrium
    A0: sp.ImmutableMatrix
    A: dict[str, sp.ImmutableMatrix]
    char_matrix: sp.ImmutableMatrix
    char_function: sp.Expr
    terms: dict[tuple[int, ...], sp.Expr]
    crossing_polynomial: sp.Expr | None = None
    delay_formula: sp.Expr | None = None
    W_re: sp.Expr | None = None
    W_im: sp.Expr | None = None
    gain_delay: dict[str, sp.Expr] | None = field(default=None)

    @property
    def P(self) -> sp.Expr:
        return self.terms.get((0,) * len(self.model.delays), sp.Integer(0))

    def Q(self, delay: str) -> sp.Expr:
        m = tuple(1 if d == delay else 0 for d in self.model.delays)
        return self.terms.get(m, sp.Integer(0))

    def char_function_exp(self) -> sp.Expr:
        """``D(lam)`` with the exponentials written out."""
        out = sp.Integer(0)
        for m, c in sorted(self.terms.items()):
            arg = sum(mi * self.model.param(d) for mi, d in zip(m, self.model.delays))
            out += c * sp.exp(-LAM * arg)
        return out


def _equilibrium_subs(model: DDEModel, eq: Equilibrium) -> dict[sp.Symbol, sp.Expr]:
    sub: dict[sp.Symbol, sp.Expr] = {}
    for s in model.states:
        # numeric equilibrium: keep symbols u*_i (states at equilibrium)
        val = eq.values[s] if eq.values is not None else eq_symbol(s)
        sub[state_symbol(s)] = val
        for d in model.delays:
            sub[delayed_symbol(s, d)] = val
    return sub


def _poly_coeffs(e: sp.Expr, x: sp.Symbol, atoms: _Atoms) -> list[sp.Expr]:
    """Coefficients ``[c_0, c_1, ...]`` of ``e`` as a polynomial in ``x`` (cancelled)."""
    num, den = sp.fraction(sp.cancel(e))
    if x in den.free_symbols:
        raise ValueError(f"expression is not polynomial in {x}")
    pn = sp.Poly(num, x)
    cs = list(reversed(pn.all_coeffs()))
    return [sp.cancel(c / den) for c in cs]


def _poly_from(cs: list[sp.Expr], x: sp.Symbol) -> sp.Expr:
    return sp.Add(*[c * x**j for j, c in enumerate(cs) if c != 0])


def _at_i_omega(cs: list[sp.Expr]) -> tuple[list[sp.Expr], list[sp.Expr]]:
    """Real and imaginary coefficient lists (in omega) of ``sum c_j (i omega)^j``, c_j real."""
    re = [sp.Integer(0)] * len(cs)
    im = [sp.Integer(0)] * len(cs)
    for j, c in enumerate(cs):
        unit = (0, 1, 0, -1)[j % 4], (1, 0, -1, 0)[j % 4]
        re[j] = unit[1] * c
        im[j] = unit[0] * c
    return re, im


def _mul(a: list[sp.Expr], b: list[sp.Expr]) -> list[sp.Expr]:
    out = [sp.Integer(0)] * (len(a) + len(b) - 1)
    for i, x in enumerate(a):
        for j, y in enumerate(b):
            out[i + j] += x * y
    return out


def _add(*ps: list[sp.Expr]) -> list[sp.Expr]:
    n = max(len(p) for p in ps)
    out = [sp.Integer(0)] * n
    for p in ps:
        for i, c in enumerate(p):
            out[i] += c
    return out


def _neg(p: list[sp.Expr]) -> list[sp.Expr]:
    return [-c for c in p]


def _clean(p: list[sp.Expr]) -> list[sp.Expr]:
    p = [sp.cancel(c) for c in p]
    while len(p) > 1 and p[-1] == 0:
        p.pop()
    return p


def derive_linear(model: DDEModel, gain: str | None = None) -> LinearAnalysis:
    """Run the linear analysis of ``model``.

    Parameters
    ----------
    model : DDEModel
    gain : str, optional
        Name of a gain parameter for the closed-form ``(gain, delay)``-plane Hopf
        curves; applies when the model has one delay and
        ``D = P_0 + gain R (1 - e^{-lam T})`` holds (checked).

    Returns
    -------
    LinearAnalysis
    """
    atoms = _Atoms()
    eq = derive_equilibrium(model)
    sub = _equilibrium_subs(model, eq)
    f = sp.Matrix(model.rhs)
    u = sp.Matrix(model.state_symbols)

    def at_eq(J: sp.Matrix) -> sp.Matrix:
        # DiracDelta/sign derivatives vanish at a sliding equilibrium with v_b > 0
        return J.applyfunc(lambda e: atoms.cancel(sp.sympify(e).xreplace(sub).doit()))

    A0r = at_eq(f.jacobian(u))
    Ar = {d: at_eq(f.jacobian(sp.Matrix(model.delayed_symbols(d)))) for d in model.delays}
    n = model.n
    Es = [exp_symbol(d) for d in model.delays]
    Delta_E = LAM * sp.eye(n) - A0r - sum((Ar[d] * E for d, E in zip(model.delays, Es)), sp.zeros(n, n))
    num, den = sp.fraction(sp.cancel(Delta_E.det(method="berkowitz")))
    gens = [*Es, LAM]
    pnum = sp.Poly(num, *gens)
    grouped: dict[tuple[int, ...], list[sp.Expr]] = {}
    for mono, coeff in pnum.terms():
        m, j = tuple(mono[:-1]), mono[-1]
        cs = grouped.setdefault(m, [])
        cs.extend([sp.Integer(0)] * (j + 1 - len(cs)))
        cs[j] += coeff
    coeffs_r = {m: _clean([c / den for c in cs]) for m, cs in sorted(grouped.items())}

    restore = atoms.restore
    terms = {m: sp.collect(restore(_poly_from(cs, LAM)), LAM) for m, cs in coeffs_r.items()}
    char_function = sp.Add(*[c * sp.Mul(*[E**mi for E, mi in zip(Es, m)]) for m, c in terms.items()])
    A0 = sp.ImmutableMatrix(A0r.applyfunc(restore))
    A = {d: sp.ImmutableMatrix(M.applyfunc(restore)) for d, M in Ar.items()}
    char_matrix = sp.ImmutableMatrix(LAM * sp.eye(n) - A0 - sum(
        (A[d] * sp.exp(-LAM * model.param(d)) for d in model.delays), sp.zeros(n, n)))
    la = LinearAnalysis(model, eq, A0, A, char_matrix, char_function, terms)

    one = (1,)
    if len(model.delays) == 1 and set(coeffs_r) <= {(0,), one} and one in coeffs_r:
        Pc, Qc = coeffs_r.get((0,), [sp.Integer(0)]), coeffs_r[one]
        Pr, Pi = _at_i_omega(Pc)
        Qr, Qi = _at_i_omega(Qc)
        cross = _clean(_add(_mul(Pr, Pr), _mul(Pi, Pi), _neg(_mul(Qr, Qr)), _neg(_mul(Qi, Qi))))
        la.crossing_polynomial = restore(_poly_from(cross, OMEGA))
        # e^{-i w T} = -P/Q  <=>  w T = arg(-Q/P) (mod 2 pi); -Q/P has the argument
        # of -Q conj(P) (|P|^2 > 0), so no division appears; atan2 taken in [0, 2 pi)
        wre = _clean(_neg(_add(_mul(Qr, Pr), _mul(Qi, Pi))))
        wim = _clean(_neg(_add(_mul(Qi, Pr), _neg(_mul(Qr, Pi)))))
        la.W_re = restore(_poly_from(wre, OMEGA))
        la.W_im = restore(_poly_from(wim, OMEGA))
        la.delay_formula = (sp.atan2(la.W_im, la.W_re) + 2 * sp.pi * KIDX) / OMEGA
        if gain is not None:
            la.gain_delay = _gain_delay(model, Pc, Qc, gain, atoms)
    return la


def _gain_delay(model: DDEModel, Pc: list[sp.Expr], Qc: list[sp.Expr], gain: str,
                atoms: _Atoms) -> dict[str, sp.Expr]:
    g = model.param(gain)
    P0c = _clean([c.subs(g, 0) for c in Pc])
    Rc = _clean([-c / g for c in Qc])
    resid = _clean(_add(Pc, _neg(P0c), _neg([g * c for c in Rc])))
    if any(g in c.free_symbols for c in Rc) or any(c != 0 for c in resid):
        raise ValueError(f"D is not of the form P0 + {gain} R (1 - exp(-lam T)); "
                         "no closed-form gain-delay curves")
    P0r, P0i = _at_i_omega(P0c)
    Rr, Ri = _at_i_omega(Rc)
    den = _clean(_add(_mul(Rr, Rr), _mul(Ri, Ri)))
    # W = -P0/R = -(P0 conj R)/|R|^2 = (Wn_re + i Wn_im)/den, den > 0
    wn_re = _clean(_neg(_add(_mul(P0r, Rr), _mul(P0i, Ri))))
    wn_im = _clean(_neg(_add(_mul(P0i, Rr), _neg(_mul(P0r, Ri)))))
    r = atoms.restore
    Wn_re, Wn_im, Den = (r(_poly_from(p, OMEGA)) for p in (wn_re, wn_im, den))
    gain_w = (Wn_re**2 + Wn_im**2) / (2 * Wn_re * Den)
    # 2 atan2 is taken modulo 2 pi into [0, 2 pi); Den > 0 does not change the angle
    T_w = (2 * sp.atan2(Wn_re, Wn_im) + 2 * sp.pi * KIDX) / OMEGA
    return {"P0": sp.collect(r(_poly_from(P0c, LAM)), LAM), "R": sp.collect(r(_poly_from(Rc, LAM)), LAM),
            "W_re": Wn_re / Den, "W_im": Wn_im / Den, "gain": gain_w, "delay": T_w}
