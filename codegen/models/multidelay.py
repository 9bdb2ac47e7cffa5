"""Check models with several delays, or for Lyapunov exponents, with known results.

* ``two_delay_oscillator``: ``x'' + 2 zeta x' + x = -kp x(t - tau1) - kd x'(t - tau2)
  - gamma x^3``.  Characteristic function ``D = A(lam) + kp e^{-lam tau1}`` with
  ``A = lam^2 + 2 zeta lam + 1 + kd lam e^{-lam tau2}``: for fixed ``tau2`` the
  crossing frequencies solve ``|A(i w)| = kp`` and the delays follow,
  ``tau1 = (-arg(-A(i w)/kp) mod 2 pi + 2 pi k)/w``; ``gamma`` sets the criticality.
* ``mackey_glass``: ``y' = beta y(t - tau)/(1 + y(t - tau)^nexp) - gamma y``
  (Mackey & Glass, Science 197 (1977) 287); chaotic at ``beta = 0.2, gamma = 0.1,
  nexp = 10, tau = 17`` (Farmer, Physica D 4 (1982) 366: one positive exponent).
"""

from __future__ import annotations

from ..model import Constraint, DDEModel, Param, delayed_symbol, param_symbol, state_symbol

__all__ = ["mackey_glass", "two_delay_oscillator"]


def two_delay_oscillator() -> DDEModel:
    """Oscillator with delayed position (``tau1``) and delayed velocity (``tau2``) feedback."""
    x, v = state_symbol("x"), state_symbol("v")
    zeta, kp, kd, gamma = (param_symbol(s) for s in ("zeta", "kp", "kd", "gamma"))
    return DDEModel(
        name="two_delay_oscillator",
        states=("x", "v"),
        params=(
            Param("zeta", 0.05, doc="damping ratio"),
            Param("kp", 0.6, doc="delayed position gain"),
            Param("kd", 0.3, doc="delayed velocity gain"),
            Param("gamma", 1.0, doc="cubic stiffness"),
            Param("tau1", 1.0, doc="delay of the position feedback"),
            Param("tau2", 0.5, doc="delay of the velocity feedback"),
        ),
        delays=("tau1", "tau2"),
        rhs=[v, -2 * zeta * v - x - kp * delayed_symbol("x", "tau1") - kd * delayed_symbol("v", "tau2")
             - gamma * x**3],
        description="x'' + 2 zeta x' + x = -kp x(t-tau1) - kd x'(t-tau2) - gamma x^3.",
        equilibrium={"x": 0, "v": 0},
        equilibrium_guess={"x": 0.0, "v": 0.0},
        latex_names={"zeta": r"\zeta", "gamma": r"\gamma", "tau1": r"\tau_1", "tau2": r"\tau_2"},
    )


def mackey_glass() -> DDEModel:
    """The Mackey–Glass equation (defaults: the chaotic case ``tau = 17``)."""
    y = state_symbol("y")
    yd = delayed_symbol("y", "tau")
    beta, gamma, nexp = param_symbol("beta"), param_symbol("gamma"), param_symbol("nexp")
    return DDEModel(
        name="mackey_glass",
        states=("y",),
        params=(Param("beta", 0.2, doc="production rate"), Param("gamma", 0.1, doc="decay rate"),
                Param("nexp", 10.0, doc="Hill exponent"), Param("tau", 17.0, doc="delay")),
        delays=("tau",),
        rhs=[beta * yd / (1 + yd**nexp) - gamma * y],
        description="Mackey-Glass equation y' = beta y(t-tau)/(1 + y(t-tau)^nexp) - gamma y.",
        equilibrium_guess={"y": 1.0},
        constraints=(Constraint("beta", lambda p: p["beta"] > p["gamma"] > 0,
                                "the equilibrium (beta/gamma - 1)^(1/nexp) needs beta > gamma > 0, "
                                "got beta={beta:g}, gamma={gamma:g}", scope="equilibrium"),),
        latex_names={"beta": r"\beta", "gamma": r"\gamma", "tau": r"\tau"},
    )
