"""CasADi graphs of the MMS coefficients and of the normal-form derivative kernels.

CasADi has no complex type, so complex quantities are carried as pairs of real
SX expressions (:class:`CX`).  The MMS kernel ``mms(p, omega)`` evaluates, at a
Hopf point, ``phi`` and ``psi`` (first column / row of ``adj Delta(i omega)``,
``phi_1 = 1``), ``h20`` and ``h11`` (Cramer's rule), the secular coefficient
``N`` derived in :mod:`codegen.derive.mms`, and returns
``[Re alpha_l, Im alpha_l for every parameter l] + [Re beta, Im beta]``.

The derivative kernels ``d2(u, ud, p, q1, q2)`` and ``d3(u, ud, p, q1, q2, q3)``
are the second and third directional derivatives of the right-hand side in
the stacked variable ``X = (u, u(t - T_1), ...)``, by CasADi's algorithmic
differentiation: the independent path used by the normal-form check.
"""

from __future__ import annotations

import casadi as ca
import sympy as sp

from ..derive.linear import OMEGA
from ..derive.mms import MMSResult
from ..model import DDEModel

__all__ = ["CX", "mms_functions", "derivative_functions"]


class CX:
    """A complex number as two CasADi SX expressions."""

    def __init__(self, re, im=0.0):
        self.re = re if isinstance(re, ca.SX) else ca.SX(float(re))
        self.im = im if isinstance(im, ca.SX) else ca.SX(float(im))

    def __add__(self, o):
        o = _cx(o)
        return CX(self.re + o.re, self.im + o.im)

    __radd__ = __add__

    def __sub__(self, o):
        o = _cx(o)
        return CX(self.re - o.re, self.im - o.im)

    def __rsub__(self, o):
        return _cx(o) - self

    def __neg__(self):
        return CX(-self.re, -self.im)

    def __mul__(self, o):
        o = _cx(o)
        return CX(self.re * o.re - self.im * o.im, self.re * o.im + self.im * o.re)

    __rmul__ = __mul__

    def __truediv__(self, o):
        o = _cx(o)
        den = o.re * o.re + o.im * o.im
        return CX((self.re * o.re + self.im * o.im) / den, (self.im * o.re - self.re * o.im) / den)

    def __rtruediv__(self, o):
        return _cx(o) / self

    def conj(self):
        return CX(self.re, -self.im)


def _cx(x) -> CX:
    return x if isinstance(x, CX) else CX(x, 0.0)


def _det(M: list[list[CX]]) -> CX:
    n = len(M)
    if n == 1:
        return M[0][0]
    if n == 2:
        return M[0][0] * M[1][1] - M[0][1] * M[1][0]
    out = CX(0.0)
    for j in range(n):
        minor = [row[:j] + row[j + 1:] for row in M[1:]]
        term = M[0][j] * _det(minor)
        out = out + term if j % 2 == 0 else out - term
    return out


def _cofactor(M: list[list[CX]], i: int, j: int) -> CX:
    minor = [row[:j] + row[j + 1:] for k, row in enumerate(M) if k != i]
    c = _det(minor) if minor else CX(1.0)
    return c if (i + j) % 2 == 0 else -c


def _solve(M: list[list[CX]], b: list[CX]) -> list[CX]:
    """Cramer's rule (small n)."""
    d = _det(M)
    out = []
    for j in range(len(M)):
        Mj = [row[:j] + [b[i]] + row[j + 1:] for i, row in enumerate(M)]
        out.append(_det(Mj) / d)
    return out


class _Converter:
    """SymPy (complex, with I) -> CX, given CX values of the complex symbols."""

    def __init__(self, real_conv, cvals: dict[sp.Symbol, CX]):
        self.real_conv = real_conv      # sympy real expr -> SX
        self.cvals = cvals
        self.memo: dict = {}

    def __call__(self, e) -> CX:
        e = sp.sympify(e)
        if e in self.memo:
            return self.memo[e]
        r = self._conv(e)
        self.memo[e] = r
        return r

    def _complex_free(self, e) -> bool:
        return not (e.has(sp.I) or any(s in self.cvals for s in e.free_symbols))

    def _conv(self, e) -> CX:
        if self._complex_free(e):
            return CX(self.real_conv(e))
        if e is sp.I:
            return CX(0.0, 1.0)
        if e.is_Symbol:
            return self.cvals[e]
        if e.is_Add:
            out = self(e.args[0])
            for a in e.args[1:]:
                out = out + self(a)
            return out
        if e.is_Mul:
            out = self(e.args[0])
            for a in e.args[1:]:
                out = out * self(a)
            return out
        if e.is_Pow and e.args[1].is_Integer:
            b, k = self(e.args[0]), int(e.args[1])
            out = CX(1.0)
            for _ in range(abs(k)):
                out = out * b
            return out if k >= 0 else CX(1.0) / out
        if isinstance(e, sp.exp):
            re, im = e.args[0].as_real_imag()
            mag = ca.exp(self.real_conv(re))
            ang = self.real_conv(im)
            return CX(mag * ca.cos(ang), mag * ca.sin(ang))
        raise ValueError(f"cannot translate complex expression {type(e).__name__}: {e}")


def mms_functions(model: DDEModel, mms: MMSResult, real_conv, p: ca.SX, omega: ca.SX) -> ca.SX:
    """The output vector of the MMS kernel, as SX in ``p`` and ``omega``."""
    n = mms.n
    taus = [real_conv(model.param(d)) for d in model.delays]
    zeta = [CX(ca.cos(omega * t), -ca.sin(omega * t)) for t in taus]
    base = {OMEGA: CX(omega)}
    base.update({z: v for z, v in zip(mms.zeta, zeta)})

    lin = _Converter(real_conv, base)   # the linear operators hold omega, zeta and parameters only

    def mat(M):
        return [[lin(M[i, j]) for j in range(n)] for i in range(n)]

    D1 = mat(mms.Delta_iw)
    # phi: first column of adj(Delta) = cofactors of its first row; psi: first row of adj
    phi = [_cofactor(D1, 0, i) for i in range(n)]
    phi = [c / phi[0] for c in phi]
    psi = [_cofactor(D1, j, 0) for j in range(n)]
    vals = {s: v for s, v in zip(mms.phi, phi)}
    vals.update({s: v.conj() for s, v in zip(mms.phib, phi)})
    tens = {mms.Bsym[k]: CX(real_conv(v)) for k, v in mms.B.items()}
    tens.update({mms.Csym[k]: CX(real_conv(v)) for k, v in mms.C.items()})
    conv = _Converter(real_conv, {**base, **vals, **tens})
    F20 = [conv(e) for e in mms.F2_20]
    F11 = [conv(e) for e in mms.F2_11]
    D2 = mat(mms.Delta_2iw)
    D0 = mat(mms.Delta_0)
    h20 = _solve(D2, F20)
    h11 = _solve(D0, F11)
    vals.update({s: v for s, v in zip(mms.h20, h20)})
    vals.update({s: v.conj() for s, v in zip(mms.h20b, h20)})
    vals.update({s: v for s, v in zip(mms.h11, h11)})
    conv = _Converter(real_conv, {**base, **vals, **tens})
    N = [conv(e) for e in mms.N]
    Dp = mat(mms.Dprime)

    def bilinear(M):
        out = CX(0.0)
        for i in range(n):
            for j in range(n):
                out = out + psi[i] * M[i][j] * phi[j]
        return out

    den = bilinear(Dp)
    outs = []
    for prm in model.params:
        Md = mat(mms.dDelta[prm.name])
        a = bilinear(Md) / den
        outs += [a.re, a.im]
    beta = CX(0.0)
    for i in range(n):
        beta = beta + psi[i] * N[i]
    beta = beta / den
    outs += [beta.re, beta.im]
    return ca.vertcat(*outs)


def derivative_functions(f: ca.SX, X: ca.SX, nx: int) -> tuple[ca.SX, ca.SX, list[ca.SX]]:
    """Second and third directional derivatives of ``f`` in ``X`` along ``q1, q2, q3``."""
    q = [ca.SX.sym(f"q{k}", nx) for k in range(3)]
    d1 = ca.jtimes(f, X, q[0])
    d2 = ca.jtimes(d1, X, q[1])
    d3 = ca.jtimes(d2, X, q[2])
    return d2, d3, q
