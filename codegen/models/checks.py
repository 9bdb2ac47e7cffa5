"""Small models with known results, used to check the pipeline.

* Wright's equation ``y'(t) = -a y(t-1) (1 + y(t))``: characteristic equation
  ``lambda + a e^{-lambda} = 0``, supercritical Hopf at ``a = pi/2`` with
  ``omega = pi/2`` (Wright 1955; Chow & Mallet-Paret 1977).
* A delayed-feedback Duffing oscillator
  ``x'' + 2 zeta x' + x + k x(t-T) + gamma x^3 = 0``: Hopf points in closed form,
  ``k(omega) = |omega^2 - 1 - 2 i zeta omega|``,
  ``T(omega) = arg(omega^2 - 1 - 2 i zeta omega)^- / omega`` (the phase that makes
  ``k e^{-i omega T}`` equal ``omega^2 - 1 - 2 i zeta omega``); the sign of
  ``gamma`` sets the criticality.
"""

from __future__ import annotations

from ..model import DDEModel, Param, delayed_symbol, param_symbol, state_symbol

__all__ = ["wright", "delayed_duffing", "linear_dde"]


def wright() -> DDEModel:
    """Wright's equation ``y'(t) = -a y(t - T) (1 + y(t))`` with ``T = 1`` by default."""
    y = state_symbol("y")
    a = param_symbol("a")
    return DDEModel(
        name="wright",
        states=("y",),
        params=(Param("a", 1.5, doc="feedback strength"), Param("T", 1.0, doc="delay")),
        delays=("T",),
        rhs=[-a * delayed_symbol("y", "T") * (1 + y)],
        description="Wright's equation y' = -a y(t-T) (1 + y).",
        equilibrium_guess={"y": 0.0},
    )


def delayed_duffing() -> DDEModel:
    """Damped Duffing oscillator with delayed position feedback.

    ``x' = v``, ``v' = -2 zeta v - x - k x(t - T) - gamma x^3``; equilibrium at the
    origin; Hopf points in closed form (module docstring).
    """
    x, v = state_symbol("x"), state_symbol("v")
    zeta, k, gamma = param_symbol("zeta"), param_symbol("k"), param_symbol("gamma")
    return DDEModel(
        name="delayed_duffing",
        states=("x", "v"),
        params=(
            Param("zeta", 0.05, doc="damping ratio"),
            Param("k", 0.5, doc="delayed feedback gain"),
            Param("gamma", 1.0, doc="cubic stiffness"),
            Param("T", 1.0, doc="delay"),
        ),
        delays=("T",),
        rhs=[v, -2 * zeta * v - x - k * delayed_symbol("x", "T") - gamma * x**3],
        description="x'' + 2 zeta x' + x + k x(t-T) + gamma x^3 = 0.",
        equilibrium_guess={"x": 0.0, "v": 0.0},
        latex_names={"zeta": r"\zeta", "gamma": r"\gamma"},
    )


def linear_dde() -> DDEModel:
    """The linear scalar DDE ``y'(t) = b y(t) - a y(t - T)`` (defaults ``a = 1, b = 0``).

    With ``b = 0`` and constant history 1 its solution is the piecewise
    polynomial ``y(t) = sum_{k=0}^{m} (-a)^k (t - (k - 1) T)^k / k!`` on
    ``[(m-1) T, m T]``; the integrator's validation problem.
    """
    y = state_symbol("y")
    a, b = param_symbol("a"), param_symbol("b")
    return DDEModel(
        name="linear_dde",
        states=("y",),
        params=(Param("a", 1.0, doc="delayed feedback"), Param("b", 0.0, doc="instantaneous rate"),
                Param("T", 1.0, doc="delay")),
        delays=("T",),
        rhs=[b * y - a * delayed_symbol("y", "T")],
        description="Linear scalar DDE y' = b y - a y(t-T).",
        equilibrium_guess={"y": 0.0},
    )
