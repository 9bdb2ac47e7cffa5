"""The set of derived formulas of a model, by name (what goes into ``generated/``)."""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from ..model import DDEModel
from .linear import KIDX, LAM, OMEGA, LinearAnalysis, derive_linear, eq_symbol

__all__ = ["Formula", "linear_formulas"]


@dataclass(frozen=True)
class Formula:
    """One derived formula: a name (file stem), a description and the expression."""

    name: str
    description: str
    expr: sp.Basic


def linear_formulas(model: DDEModel, la: LinearAnalysis | None = None) -> list[Formula]:
    """Every formula of the linear analysis of ``model`` (``la``: a derivation to reuse)."""
    if la is None:
        la = derive_linear(model, gain=model.control_gain)
    out = [Formula("rhs", "right-hand side f(u(t), u(t - T_k); p), one row per state "
                   f"({', '.join(model.states)})", sp.ImmutableMatrix(model.rhs))]
    notes = "".join(f"; {t}" for t in la.equilibrium.notes)
    if la.equilibrium.values is not None:
        out.append(Formula("equilibrium", f"equilibrium u* ({la.equilibrium.method}), "
                           f"states {', '.join(model.states)}{notes}",
                           sp.ImmutableMatrix([la.equilibrium.values[s] for s in model.states])))
    else:
        out.append(Formula("equilibrium", "equilibrium u*: no closed form, Newton on the compiled "
                           "right-hand side at run time; the formulas below hold its symbols, states "
                           f"{', '.join(model.states)}{notes}",
                           sp.ImmutableMatrix([eq_symbol(s) for s in model.states])))
    out.append(Formula("jacobian_u", "A_0 = df/du(t) at the equilibrium", la.A0))
    for d in model.delays:
        out.append(Formula(f"jacobian_ud_{d}", f"A_{d} = df/du(t - {d}) at the equilibrium", la.A[d]))
    out.append(Formula("char_matrix",
                       "characteristic matrix Delta(lam) = lam I - A_0 - sum_k A_k exp(-lam T_k)",
                       la.char_matrix))
    out.append(Formula("char_function", "characteristic function D(lam) = det Delta(lam)",
                       la.char_function_exp()))
    for m, c in sorted(la.terms.items()):
        tag = "P" if not any(m) else "Q_" + "_".join(
            f"{d}{'' if k == 1 else k}" for d, k in zip(model.delays, m) if k)
        what = "exp(-lam*(" + " + ".join(f"{k}*{d}" for d, k in zip(model.delays, m) if k) + "))"
        desc = "P(lam): delay-free part of D" if tag == "P" else f"{tag}(lam): coefficient of {what} in D"
        out.append(Formula(f"char_{tag}", desc, c))
    if la.crossing_polynomial is not None:
        out.append(Formula("crossing_polynomial",
                           "|P(i omega)|^2 - |Q(i omega)|^2 (even in omega); its positive roots are "
                           "the crossing frequencies", la.crossing_polynomial))
        out.append(Formula("delay_formula",
                           "delays of the crossings T_k(omega) = (arg(-Q(i omega)/P(i omega)) + 2 pi k)"
                           "/omega, the solutions of exp(-i omega T) = -P/Q; atan2 taken in [0, 2 pi)",
                           la.delay_formula))
    if la.gain_delay is not None:
        g, d = model.control_gain, model.delays[0]
        gd = la.gain_delay
        out.append(Formula(f"hopf_{g}_{d}",
                           f"closed-form Hopf curves in the ({g}, {d}) plane: [{g}(omega), {d}_k(omega)] "
                           f"with W = -P0(i omega)/R(i omega), {g} = |W|^2/(2 Re W), "
                           f"{d}_k = (2 atan2(Re W, Im W) mod 2 pi + 2 pi k)/omega",
                           sp.ImmutableMatrix([gd["gain"], gd["delay"]])))
        out.append(Formula(f"hopf_{g}_{d}_W", f"W(omega) = -P0(i omega)/R(i omega) as [Re W, Im W], "
                           f"where D = P0 + {g} R (1 - exp(-lam {d}))",
                           sp.ImmutableMatrix([gd["W_re"], gd["W_im"]])))
    return out


#: Symbols that appear in formulas besides the model's own.
EXTRA_SYMBOLS = {LAM: r"\lambda", OMEGA: r"\omega", KIDX: "k"}


def mms_formulas(model: DDEModel, mms) -> list[Formula]:
    """Formula files of the method of multiple scales (codegen.derive.mms)."""
    n = mms.n
    phi, psi = sp.Matrix(mms.phi), sp.Matrix(mms.psi)
    den = (psi.T * mms.Dprime * phi)[0, 0]
    A, r, th, delta = sp.symbols("A r theta delta")
    alpha_s, beta_s = sp.symbols("alpha beta")
    out = [
        Formula("mms_tensor_B", "nonzero second derivatives B_i_j_k = d2 f_i / dX_j dX_k at u* "
                "(X = u, then u(t - T_k); j <= k)",
                sp.Tuple(*[sp.Eq(mms.Bsym[k], v) for k, v in mms.B.items()])),
        Formula("mms_tensor_C", "nonzero third derivatives C_i_j_k_l at u* (j <= k <= l)",
                sp.Tuple(*[sp.Eq(mms.Csym[k], v) for k, v in mms.C.items()])),
        Formula("mms_order1", "order eps: Delta(i omega) phi = 0, x1 = A phi e^{i omega t} + c.c.; "
                "zeta_k = exp(-i omega T_k)", mms.Delta_iw),
        Formula("mms_phi_psi", "phi = first column, psi = first row of adj Delta(i omega); "
                "phi scaled to phi_1 = 1 (columns: phi, psi)",
                sp.ImmutableMatrix([[_cofactor(mms.Delta_iw, 0, i), _cofactor(mms.Delta_iw, i, 0)]
                                    for i in range(n)])),
        Formula("mms_order2_h20", "order eps^2, second harmonic: Delta(2 i omega) h20 = F (this F)",
                sp.ImmutableMatrix(mms.F2_20)),
        Formula("mms_order2_h11", "order eps^2, mean: Delta(0) h11 = F (this F)",
                sp.ImmutableMatrix(mms.F2_11)),
        Formula("mms_order3_N", "order eps^3: coefficient N of A^2 conj(A) e^{i omega t} (secular)",
                sp.ImmutableMatrix(mms.N)),
        Formula("mms_Dprime", "Delta'(i omega) = I + sum_k T_k A_k zeta_k (slow-time derivative terms)",
                mms.Dprime),
        Formula("mms_alpha", "alpha for each parameter mu (rows in parameter order): "
                "psi (-d Delta/d mu) phi / (psi Delta' phi)",
                sp.ImmutableMatrix([(psi.T * mms.dDelta[p.name] * phi)[0, 0] / den for p in model.params])),
        Formula("mms_beta", "beta = psi N / (psi Delta'(i omega) phi)",
                (psi.T * sp.Matrix(mms.N))[0, 0] / den),
        Formula("mms_slow_flow", "slow flow: A' = (alpha delta + beta |A|^2) A; polar form",
                sp.Tuple(sp.Eq(sp.Symbol("dA/dt2"), (alpha_s * delta + beta_s * A * sp.conjugate(A)) * A),
                         sp.Eq(sp.Symbol("dr/dt2"), sp.re(alpha_s) * delta * r + sp.re(beta_s) * r**3),
                         sp.Eq(sp.Symbol("dtheta/dt2"), sp.im(alpha_s) * delta + sp.im(beta_s) * r**2))),
    ]
    return out


def _det(M: sp.Matrix) -> sp.Expr:
    """Laplace expansion without any simplification (SymPy's det tests entries for zero,
    which is very slow on these exponential-laden entries)."""
    if M.rows == 0:
        return sp.Integer(1)
    if M.rows == 1:
        return M[0, 0]
    return sp.Add(*[(-1) ** j * M[0, j] * _det(M.minor_submatrix(0, j)) for j in range(M.cols)
                    if M[0, j] != 0])


def _cofactor(M: sp.Matrix, i: int, j: int) -> sp.Expr:
    return (-1) ** (i + j) * _det(M.minor_submatrix(i, j))
