"""SymPy -> CasADi -> C: the model kernels (rhs and its Jacobians).

The right-hand side is translated into a CasADi SX graph once; CasADi's
algorithmic differentiation gives the Jacobians with respect to the current and
to each delayed state, and its code generator emits allocation-free C.  The
emitted text is made deterministic (the CasADi version stamp is removed).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import casadi as ca
import sympy as sp

from ..model import TIME, DDEModel

__all__ = ["CharInfo", "Kernel", "char_coefficients", "sympy_to_casadi", "model_kernels"]


def sympy_to_casadi(expr: sp.Expr, symbols: dict[sp.Symbol, ca.SX], memo: dict | None = None) -> ca.SX:
    """Translate a SymPy expression into CasADi SX (symbols given by ``symbols``)."""
    memo = {} if memo is None else memo

    def conv(e):
        if e in memo:
            return memo[e]
        r = _conv(e)
        memo[e] = r
        return r

    def _conv(e):
        if e in (sp.zoo, sp.nan, sp.oo, -sp.oo):
            raise ValueError(f"an emitted expression holds {e} (not finite): a derivative of the "
                             "right-hand side is undefined at the equilibrium the derivation chose; "
                             "give the model an `equilibrium` (closed form) or an `equilibrium_guess` "
                             "away from that point, or rewrite the term")
        if e.is_Symbol:
            if e not in symbols:
                raise ValueError(f"symbol {e} has no CasADi counterpart")
            return symbols[e]
        if e.is_Number or e in (sp.pi, sp.E):
            return ca.SX(float(e))
        if e.is_Add:
            out = conv(e.args[0])
            for a in e.args[1:]:
                out = out + conv(a)
            return out
        if e.is_Mul:
            out = conv(e.args[0])
            for a in e.args[1:]:
                out = out * conv(a)
            return out
        if e.is_Pow:
            b, x = e.args
            if x == sp.Rational(1, 2):
                return ca.sqrt(conv(b))
            if x.is_Integer:
                xi = int(x)
                if xi == 2:
                    base = conv(b)
                    return base * base
                if xi == -1:
                    return 1 / conv(b)
                if 0 < xi <= 4:
                    base = conv(b)
                    out = base
                    for _ in range(xi - 1):
                        out = out * base
                    return out
                return ca.constpow(conv(b), float(xi))
            return ca.power(conv(b), conv(x))
        unary = {sp.exp: ca.exp, sp.log: ca.log, sp.sin: ca.sin, sp.cos: ca.cos, sp.tan: ca.tan,
                 sp.sinh: ca.sinh, sp.cosh: ca.cosh, sp.tanh: ca.tanh, sp.atan: ca.atan,
                 sp.asin: ca.asin, sp.acos: ca.acos, sp.Abs: ca.fabs, sp.sign: ca.sign,
                 sp.erf: ca.erf, sp.floor: ca.floor, sp.ceiling: ca.ceil}
        for f, g in unary.items():
            if isinstance(e, f):
                return g(conv(e.args[0]))
        if isinstance(e, sp.atan2):
            return ca.atan2(conv(e.args[0]), conv(e.args[1]))
        if isinstance(e, sp.Max):
            out = conv(e.args[0])
            for a in e.args[1:]:
                out = ca.fmax(out, conv(a))
            return out
        if isinstance(e, sp.Min):
            out = conv(e.args[0])
            for a in e.args[1:]:
                out = ca.fmin(out, conv(a))
            return out
        if isinstance(e, sp.Heaviside):
            return ca.if_else(conv(e.args[0]) >= 0, 1, 0)
        if isinstance(e, sp.DiracDelta):
            return ca.SX(0.0)  # a measure: zero almost everywhere
        if isinstance(e, sp.Piecewise):
            out = None
            for val, cond in reversed(e.args):
                v = conv(val)
                out = v if out is None or cond is sp.true else ca.if_else(_cond(cond), v, out)
            return out
        raise ValueError(f"cannot translate {type(e).__name__} ({e}) to CasADi")

    def _cond(c):
        if isinstance(c, sp.And):
            out = _cond(c.args[0])
            for a in c.args[1:]:
                out = ca.logic_and(out, _cond(a))
            return out
        if isinstance(c, sp.Or):
            out = _cond(c.args[0])
            for a in c.args[1:]:
                out = ca.logic_or(out, _cond(a))
            return out
        ops = {sp.StrictLessThan: lambda a, b: a < b, sp.LessThan: lambda a, b: a <= b,
               sp.StrictGreaterThan: lambda a, b: a > b, sp.GreaterThan: lambda a, b: a >= b}
        for k, f in ops.items():
            if isinstance(c, k):
                return f(conv(c.args[0]), conv(c.args[1]))
        raise ValueError(f"cannot translate condition {c}")

    return conv(sp.sympify(expr))


@dataclass(frozen=True)
class Kernel:
    """One emitted kernel: its C function name and CasADi work sizes."""

    role: str          # rhs, jac_u, jac_ud
    cname: str
    size_out: int
    sz_iw: int
    sz_w: int


def _row_major(J: ca.SX) -> ca.SX:
    # vec() stacks columns; the columns of J^T are the rows of J
    return ca.vec(ca.densify(J.T))


@dataclass(frozen=True)
class CharInfo:
    """Layout of the characteristic-function coefficient kernels."""

    nterms: int
    degree: int
    powers: list[int]   # nterms*nd multi-indices


def char_coefficients(model: DDEModel, la) -> tuple[CharInfo, list[sp.Expr]]:
    """Coefficients ``c_{m,j}`` of ``D(lam) = sum_m (sum_j c_{m,j} lam^j) e^{-lam m.T}``, flattened."""
    from ..derive.linear import LAM

    terms = sorted(la.terms.items())
    degree = max(sp.Poly(c, LAM).degree() for _, c in terms)
    flat: list[sp.Expr] = []
    powers: list[int] = []
    for m, c in terms:
        cs = list(reversed(sp.Poly(c, LAM).all_coeffs()))
        cs += [sp.Integer(0)] * (degree + 1 - len(cs))
        flat += cs
        powers += list(m)
    return CharInfo(len(terms), degree, powers), flat


def model_kernels(model: DDEModel, prefix: str, la=None, mms=None
                  ) -> tuple[str, list[Kernel], CharInfo | None]:
    """C source of the CasADi kernels of ``model`` and their descriptions.

    Kernel signature (CasADi): inputs ``(t, u[n], ud[nd*n], p[np])``; outputs
    ``rhs[n]``, ``jac_u[n*n]``, ``jac_ud[nd*n*n]`` and ``jac_p[n*np]`` (with the
    delayed states held fixed), row-major, dense.  With a linear analysis
    ``la``, also the characteristic-function coefficients and their parameter
    Jacobian (see ``csrc/dde_kernel.h``): with a closed-form equilibrium
    ``char_coef(p)``, ``char_coef_dp(p)`` and the equilibrium ``equilibrium(p)``,
    ``equilibrium_dp(p)``; without one, the linearisation at a generic point,
    ``char_coef(ueq[n], p)`` and ``char_coef_dp(ueq, dueq[n*np], p)`` (total
    derivative ``dc/dp + dc/du* du*/dp``), and likewise ``mms(ueq, dueq, p,
    omega)``; the C glue of the model table then solves for ``u*`` by Newton.
    """
    n, nd = model.n, len(model.delays)
    t = ca.SX.sym("t")
    u = ca.SX.sym("u", n)
    ud = ca.SX.sym("ud", nd * n)
    p = ca.SX.sym("p", len(model.params))
    symbols: dict[sp.Symbol, ca.SX] = {TIME: t}
    for i, s in enumerate(model.state_symbols):
        symbols[s] = u[i]
    for k, d in enumerate(model.delays):
        for i, s in enumerate(model.delayed_symbols(d)):
            symbols[s] = ud[k * n + i]
    for j, s in enumerate(model.param_symbols):
        symbols[s] = p[j]
    numeric_eq = la is not None and la.equilibrium.values is None
    ueq = ca.SX.sym("ueq", n)
    dueq = ca.SX.sym("dueq", n * len(model.params))
    if numeric_eq:
        from ..derive.linear import eq_dp_symbol, eq_symbol
        for i, st in enumerate(model.states):
            symbols[eq_symbol(st)] = ueq[i]
            for j, prm in enumerate(model.param_names):
                symbols[eq_dp_symbol(st, prm)] = dueq[i * len(model.params) + j]
    memo: dict = {}
    f = ca.vertcat(*[sympy_to_casadi(e, symbols, memo) for e in model.rhs])
    J0 = _row_major(ca.jacobian(f, u))
    Jd = ca.vertcat(*[_row_major(ca.jacobian(f, ud[k * n:(k + 1) * n])) for k in range(nd)]) \
        if nd else ca.SX(0, 1)
    Jp = _row_major(ca.jacobian(f, p)) if len(model.params) else ca.SX(0, 1)
    outs = {"rhs": f, "jac_u": J0, "jac_ud": Jd, "jac_p": Jp}
    cg = ca.CodeGenerator(f"{prefix}casadi.c", {
        "with_header": False, "with_mem": False, "casadi_real": "double", "casadi_int": "int",
        "main": False, "mex": False, "verbose": False, "prefix": prefix})
    kernels = []
    for role, expr in outs.items():
        fn = ca.Function(f"{prefix}{role}", [t, u, ud, p], [expr])
        cg.add(fn)
        kernels.append(Kernel(role, f"{prefix}{role}", int(expr.numel()), int(fn.sz_iw()), int(fn.sz_w())))
    info = None

    def add(role, ins, expr):
        fn = ca.Function(f"{prefix}{role}", ins, [expr])
        cg.add(fn)
        kernels.append(Kernel(role, f"{prefix}{role}", int(expr.numel()), int(fn.sz_iw()), int(fn.sz_w())))

    if la is not None and not numeric_eq:
        info, flat = char_coefficients(model, la)
        c = ca.vertcat(*[sympy_to_casadi(e, symbols, memo) for e in flat])
        add("char_coef", [p], c)
        add("char_coef_dp", [p], _row_major(ca.jacobian(c, p)))
        ue = ca.vertcat(*[sympy_to_casadi(la.equilibrium.values[st], symbols, memo) for st in model.states])
        add("equilibrium", [p], ue)
        add("equilibrium_dp", [p], _row_major(ca.jacobian(ue, p)))
    elif numeric_eq:
        info, flat = char_coefficients(model, la)
        c = ca.vertcat(*[sympy_to_casadi(e, symbols, memo) for e in flat])
        dudp = ca.reshape(dueq, len(model.params), n).T      # row-major n x np
        total = ca.jacobian(c, p) + ca.mtimes(ca.jacobian(c, ueq), dudp) if len(model.params) \
            else ca.SX(0, 1)
        add("char_coef", [ueq, p], c)
        add("char_coef_dp", [ueq, dueq, p], _row_major(total))
    from .mms_emit import derivative_functions, mms_functions
    X = ca.vertcat(u, ud)
    d2, d3, q = derivative_functions(f, X, n * (1 + nd))
    for role, expr, ins in (("d2", d2, [u, ud, p, q[0], q[1]]), ("d3", d3, [u, ud, p, q[0], q[1], q[2]])):
        add(role, ins, expr)
    if mms is not None:
        w = ca.SX.sym("omega")
        out = mms_functions(model, mms, lambda e: sympy_to_casadi(e, symbols, memo), p, w)
        add("mms", [ueq, dueq, p, w] if numeric_eq else [p, w], out)
    return _deterministic(cg.dump()), kernels, info


def _deterministic(src: str) -> str:
    # drop the version stamp so the file does not change with the CasADi release
    src = re.sub(r"/\* Configuration this file was compiled with \*/\n"
                 r"CASADI_SYMBOL_EXPORT void \w+casadi_version\(int\* major, int\* minor, int\* patch\) \{\n"
                 r"(?:  .*\n)*?\}\n", "", src)
    if "casadi_version" in src:
        raise RuntimeError("could not strip the CasADi version stamp from the emitted code")
    return src
