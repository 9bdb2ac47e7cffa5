"""Method of multiple scales for a DDE system near a Hopf point (SymPy).

For ``u' = f(u(t), u(t - T_1), ..., u(t - T_K); p)`` with equilibrium ``u*`` and
a Hopf point ``lam = i omega`` at ``mu = mu_c`` (``mu`` any parameter), put
``mu = mu_c + eps^2 delta``, ``u = u* + eps x1 + eps^2 x2 + eps^3 x3`` with
``x_j(t0, t2)``, ``t0 = t``, ``t2 = eps^2 t``, and expand the delayed states on
the slow scale, ``x(t - T) = x1(t0 - T, t2) - eps^2 T d_t2 x1(t0 - T, t2) + ...``
(Das & Chatterjee, Nonlinear Dynamics 30 (2002) 323-335).

* ``eps``:   ``Delta(i omega) phi = 0``, ``x1 = A(t2) phi e^{i omega t0} + c.c.``
* ``eps^2``: harmonic balance of ``(1/2) B(X1, X1)`` gives
  ``x2 = A^2 h20 e^{2 i omega t0} + c.c. + |A|^2 h11`` with
  ``Delta(2 i omega) h20 = F2[A^2 E^2]`` and ``Delta(0) h11 = F2[A Abar]``.
* ``eps^3``: the secular (``e^{i omega t0}``) terms must be orthogonal to the
  left null vector ``psi`` of ``Delta(i omega)``; this is the slow flow
  ``A' = (alpha delta + beta |A|^2) A`` with
  ``alpha = psi (-d_mu Delta(i omega)) phi / (psi Delta'(i omega) phi)`` and
  ``beta = psi N / (psi Delta'(i omega) phi)``, ``N = F3[A^2 Abar E]``.

The harmonic balance is carried out symbolically here: the Taylor tensors
of ``f`` in the stacked variable ``X = (u, u(t - T_1), ...)`` are applied to
the order-1 and order-2 solutions written as Laurent polynomials in
``A, Abar, E = e^{i omega t0}``, and the coefficients are read off.

``phi`` and ``psi`` are taken as the first column and row of
``adj Delta(i omega)`` (rank one at a simple root), scaled to ``phi_1 = 1`` so
that the amplitude of the first state is ``2 |A|``; ``h20`` and ``h11`` by the
adjugate (Cramer) solutions.  Everything is then explicit in ``omega`` and the
parameters.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from ..model import DDEModel
from .linear import OMEGA, LinearAnalysis, _equilibrium_subs, eq_dp_symbol, eq_symbol

__all__ = ["MMSResult", "derive_mms"]

A, AB, EX = sp.symbols("A Abar E")


@dataclass
class MMSResult:
    """Symbolic MMS results (see the module docstring for the definitions)."""

    n: int
    nx: int                       # stacked size n (1 + K)
    phi: list[sp.Symbol]          # symbols phi_i, phibar_i, h20_i, h20bar_i, h11_i, psi_i
    phib: list[sp.Symbol]
    h20: list[sp.Symbol]
    h20b: list[sp.Symbol]
    h11: list[sp.Symbol]
    psi: list[sp.Symbol]
    zeta: list[sp.Symbol]         # e^{-i omega T_k}
    F2_20: list[sp.Expr]          # rhs of Delta(2 i omega) h20 = F2_20
    F2_11: list[sp.Expr]          # rhs of Delta(0) h11 = F2_11
    N: list[sp.Expr]              # secular coefficient at eps^3
    Dprime: sp.ImmutableMatrix    # Delta'(i omega) in zeta
    dDelta: dict[str, sp.ImmutableMatrix]   # -d Delta(i omega)/d p_l in zeta (per parameter)
    Delta_iw: sp.ImmutableMatrix  # Delta(i omega) with zeta
    Delta_2iw: sp.ImmutableMatrix  # Delta(2 i omega) with zeta^2
    Delta_0: sp.ImmutableMatrix
    B: dict                       # nonzero second derivatives {(i, j, k): expr}, j <= k
    C: dict                       # nonzero third derivatives {(i, j, k, l): expr}, j <= k <= l
    Bsym: dict                    # the symbols standing for them in F2, N
    Csym: dict


def _stacked(model: DDEModel) -> list[sp.Symbol]:
    xs = list(model.state_symbols)
    for d in model.delays:
        xs += list(model.delayed_symbols(d))
    return xs


def derive_mms(model: DDEModel, la: LinearAnalysis) -> MMSResult:
    """Carry out the MMS to third order for ``model``.

    Without a closed-form equilibrium the results hold the symbols
    :func:`~codegen.derive.linear.eq_symbol` of ``u*`` and, in the parameter
    derivatives ``dDelta``, :func:`~codegen.derive.linear.eq_dp_symbol` of
    ``d u*/d p`` (the equilibrium moves with every parameter); the kernel gets
    both as inputs from a numeric solve.
    """
    n, K = model.n, len(model.delays)
    X = _stacked(model)
    nx = len(X)
    sub = _equilibrium_subs(model, la.equilibrium)
    f = list(model.rhs)

    def at_eq(e):
        return sp.sympify(e).xreplace(sub).doit()

    # Taylor tensors at the equilibrium (sparse; symmetric ones stored once per sorted index)
    B: dict = {}
    C: dict = {}
    for i in range(n):
        d1 = [sp.diff(f[i], xj) for xj in X]
        for j in range(nx):
            if d1[j] == 0:
                continue
            for k in range(j, nx):
                d2 = sp.diff(d1[j], X[k])
                if d2 == 0:
                    continue
                v = at_eq(d2)
                if v != 0:
                    B[(i, j, k)] = v
                for m3 in range(k, nx):
                    d3 = sp.diff(d2, X[m3])
                    if d3 != 0:
                        v3 = at_eq(d3)
                        if v3 != 0:
                            C[(i, j, k, m3)] = v3

    phi = list(sp.symbols(f"phi_1:{n + 1}"))
    phib = list(sp.symbols(f"phibar_1:{n + 1}"))
    h20 = list(sp.symbols(f"h20_1:{n + 1}"))
    h20b = list(sp.symbols(f"h20bar_1:{n + 1}"))
    h11 = list(sp.symbols(f"h11_1:{n + 1}"))
    psi = list(sp.symbols(f"psi_1:{n + 1}"))
    zeta = list(sp.symbols(f"zeta_1:{K + 1}"))

    # x1 and x2 in the stacked variables, as Laurent polynomials in A, Abar, E
    def stack(vec, vecb, power):
        out = []
        for k in range(K + 1):
            z = sp.Integer(1) if k == 0 else zeta[k - 1]
            for s in range(n):
                out.append((vec[s], vecb[s], z**power))
        return out

    X1 = [A * c * z * EX + AB * cb / (z * EX) for c, cb, z in stack(phi, phib, 1)]
    X2 = [A**2 * c * z * EX**2 + AB**2 * cb / (z * EX**2) + A * AB * hh
          for (c, cb, z), hh in zip(stack(h20, h20b, 2), [h11[s] for _ in range(K + 1) for s in range(n)])]

    def sym_factor(idx):
        # multiplicity of a sorted index tuple in the full symmetric sum
        from collections import Counter
        from math import factorial
        cnt = Counter(idx)
        out = factorial(len(idx))
        for c in cnt.values():
            out //= factorial(c)
        return out

    # the tensor entries enter the harmonic balance as named symbols (d2f_i/dX_j dX_k at u*)
    Bs = {key: sp.Symbol("B_" + "_".join(str(q + 1) for q in key)) for key in B}
    Cs = {key: sp.Symbol("C_" + "_".join(str(q + 1) for q in key)) for key in C}
    F2 = [sp.Integer(0)] * n
    F3 = [sp.Integer(0)] * n
    for (i, j, k), v in ((key, Bs[key]) for key in B):
        mult = sym_factor((j, k))
        # (1/2) sum_jk B_ijk X_j X_k; cross term of order 3: sum_jk B_ijk X1_j X2_k
        F2[i] += sp.Rational(1, 2) * mult * v * X1[j] * X1[k]
        F3[i] += v * (X1[j] * X2[k] + (X1[k] * X2[j] if j != k else 0))
    for (i, j, k, m3), v in ((key, Cs[key]) for key in C):
        mult = sym_factor((j, k, m3))
        F3[i] += sp.Rational(1, 6) * mult * v * X1[j] * X1[k] * X1[m3]

    def coeff(e, a, ab, epow):
        e = sp.expand(e)
        return sp.expand(e.coeff(A, a).coeff(AB, ab).coeff(EX, epow))

    F2_20 = [coeff(F2[i], 2, 0, 2) for i in range(n)]
    F2_11 = [coeff(F2[i], 1, 1, 0) for i in range(n)]
    N = [coeff(F3[i], 2, 1, 1) for i in range(n)]

    # linear operators at the Hopf point, with zeta_k = e^{-i omega T_k}
    A0, Ak = la.A0, [la.A[d] for d in model.delays]
    eye = sp.eye(n)
    Delta_iw = sp.I * OMEGA * eye - A0 - sum((Ak[k] * zeta[k] for k in range(K)), sp.zeros(n, n))
    Delta_2iw = 2 * sp.I * OMEGA * eye - A0 - sum((Ak[k] * zeta[k] ** 2 for k in range(K)), sp.zeros(n, n))
    Delta_0 = -A0 - sum(Ak, sp.zeros(n, n))
    taus = [model.param(d) for d in model.delays]
    Dprime = eye + sum((taus[k] * Ak[k] * zeta[k] for k in range(K)), sp.zeros(n, n))
    dDelta = {}
    for prm in model.params:
        s = prm.symbol
        M = A0.diff(s) + sum((Ak[k].diff(s) * zeta[k] for k in range(K)), sp.zeros(n, n))
        if la.equilibrium.values is None:
            # chain rule through u*(p): d/dp = partial + sum_i d/du*_i du*_i/dp
            for st in model.states:
                e = eq_symbol(st)
                M = M + (A0.diff(e) + sum((Ak[k].diff(e) * zeta[k] for k in range(K)),
                                          sp.zeros(n, n))) * eq_dp_symbol(st, prm.name)
        for k, d in enumerate(model.delays):
            if d == prm.name:
                # the delay itself moves: d/dT e^{-i omega T} = -i omega e^{-i omega T}
                M = M - sp.I * OMEGA * Ak[k] * zeta[k]
        dDelta[prm.name] = sp.ImmutableMatrix(M)
    return MMSResult(n, nx, phi, phib, h20, h20b, h11, psi, zeta, F2_20, F2_11, N,
                     sp.ImmutableMatrix(Dprime), dDelta, sp.ImmutableMatrix(Delta_iw),
                     sp.ImmutableMatrix(Delta_2iw), sp.ImmutableMatrix(Delta_0), B, C, Bs, Cs)

