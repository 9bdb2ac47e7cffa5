"""The set of derived formulas of a model, by name (what goes into ``generated/``)."""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from ..model import DDEModel
from .linear import KIDX, LAM, OMEGA, LinearAnalysis, derive_linear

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
    if la.equilibrium.values is not None:
        out.append(Formula("equilibrium", f"equilibrium u* ({la.equilibrium.method}), "
                           f"states {', '.join(model.states)}",
                           sp.ImmutableMatrix([la.equilibrium.values[s] for s in model.states])))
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
