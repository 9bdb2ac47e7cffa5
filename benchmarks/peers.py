"""The friction oscillator written by hand: peers of the tests and benchmarks.

Every friction law of the library (``lugre``, ``lugre_vdamp``, ``stribeck``) is
written here from SPEC section 1, not generated from this package's SymPy model:

* for JiTCDDE, in its own ``y(i)``, ``y(i, t - T)`` notation
  (:func:`jitcdde_friction_rhs`; needs the optional ``jitcdde``, extra
  ``bench``/``test``), so a comparison with JiTCDDE checks our whole chain
  against an independent implementation;
* in plain NumPy: the right-hand side (:func:`numpy_friction_rhs`), the sliding
  equilibrium (:func:`friction_equilibrium`) and the characteristic function
  linearised by hand (:func:`friction_char`), so an error in the model
  equations or in their linearisation cannot pass unseen.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

__all__ = ["LAWS", "jitcdde_friction_rhs", "numpy_friction_rhs", "friction_equilibrium", "friction_char"]

LAWS = ("lugre", "lugre_vdamp", "stribeck")


def _check_law(law: str) -> None:
    if law not in LAWS:
        raise ValueError(f"law must be one of {', '.join(LAWS)}, got {law!r}")


def jitcdde_friction_rhs(params: Mapping[str, float], control: Sequence[str] = (),
                         law: str = "lugre") -> tuple[list, list]:
    """Right-hand side of the friction oscillator for JiTCDDE.

    Parameters
    ----------
    params : mapping
        All parameter values of ``friction_<law>`` (e.g. ``model.resolve(...)``).
    control : sequence of str
        Parameters kept symbolic, to pass as JiTCDDE ``control_pars`` and set
        with ``set_parameters`` without recompiling.
    law : {"lugre", "lugre_vdamp", "stribeck"}
        The friction law (SPEC section 1).

    Returns
    -------
    rhs : list of symengine expressions (x, v[, z])
    control_symbols : list of symengine symbols, in the order of ``control``
    """
    import symengine as se
    from jitcdde import t, y

    _check_law(law)
    syms = {name: se.Symbol(name) for name in control}
    p = {k: syms.get(k, v) for k, v in params.items()}
    vr = p["v_b"] - y(1)
    g = p["mu_k"] + (p["mu_s"] - p["mu_k"]) * se.exp(-(vr / p["v_s"]) ** 2)
    if law == "stribeck":
        f = se.sign(vr) * g + p["sigma2"] * vr
        extra = []
    else:
        dz = vr - p["sigma0"] * abs(vr) * y(2) / g
        s1 = p["sigma1"] * (se.exp(-(vr / p["v_d"]) ** 2) if law == "lugre_vdamp" else 1)
        f = p["sigma0"] * y(2) + s1 * dz + p["sigma2"] * vr
        extra = [dz]
    rhs = [y(1), -2 * p["xi"] * y(1) - y(0) + (p["N0"] + p["Kc"] * (y(0, t - p["T"]) - y(0))) * f, *extra]
    return rhs, [syms[c] for c in control]


def _g(p: Mapping[str, float], v):
    """The Stribeck curve g(v) = mu_k + (mu_s - mu_k) exp(-(v/v_s)^2) and its derivative."""
    e = np.exp(-(v / p["v_s"]) ** 2)
    return p["mu_k"] + (p["mu_s"] - p["mu_k"]) * e, -2 * v / p["v_s"] ** 2 * (p["mu_s"] - p["mu_k"]) * e


def numpy_friction_rhs(law: str, params: Mapping[str, float], u, u_delayed) -> np.ndarray:
    """The friction oscillator's right-hand side in plain NumPy (SPEC section 1).

    Parameters
    ----------
    law : {"lugre", "lugre_vdamp", "stribeck"}
    params : mapping
        All parameter values of ``friction_<law>``.
    u : array_like, shape (n,)
        The state ``(x, v[, z])`` at ``t``.
    u_delayed : array_like, shape (n,)
        The state at ``t - T`` (only its ``x`` enters).

    Returns
    -------
    numpy.ndarray, shape (n,)
    """
    _check_law(law)
    p = params
    x, v = u[0], u[1]
    vr = p["v_b"] - v
    g, _ = _g(p, vr)
    if law == "stribeck":
        f = np.sign(vr) * g + p["sigma2"] * vr
        extra = []
    else:
        z = u[2]
        dz = vr - p["sigma0"] * abs(vr) * z / g
        s1 = p["sigma1"] * (math.exp(-(vr / p["v_d"]) ** 2) if law == "lugre_vdamp" else 1.0)
        f = p["sigma0"] * z + s1 * dz + p["sigma2"] * vr
        extra = [dz]
    normal = p["N0"] + p["Kc"] * (u_delayed[0] - x)
    return np.array([v, -2 * p["xi"] * v - x + normal * f, *extra], dtype=float)


def friction_equilibrium(law: str, params: Mapping[str, float]) -> np.ndarray:
    """The sliding equilibrium: ``x* = N0 (g(v_b) + sigma2 v_b)``, ``v* = 0``, ``z* = g(v_b)/sigma0``."""
    _check_law(law)
    p = params
    g, _ = _g(p, p["v_b"])
    eq = [p["N0"] * (g + p["sigma2"] * p["v_b"]), 0.0]
    return np.array(eq + ([] if law == "stribeck" else [g / p["sigma0"]]))


def friction_char(law: str, params: Mapping[str, float], lam: complex) -> complex:
    """The characteristic function ``det(lam I - J0 - J1 e^{-lam T})``, linearised by hand.

    About the sliding equilibrium (``v_r = v_b > 0``), with ``f* = g + sigma2 v_b``,
    ``g' = dg/dv`` at ``v_b`` and the friction's response ``F(lam)`` to ``delta v``
    (``delta f = -F(lam) delta v``)::

        D(lam) = q(lam) (lam^2 + 2 xi lam + 1 + Kc f* (1 - e^{-lam T}) + N0 F(lam) lam)

    Static law: ``q = 1``, ``F = g' + sigma2``.  LuGre: the bristle law linearises to
    ``delta z' = -(v_b g'/g) delta v - a delta z`` with ``a = sigma0 v_b / g``, and
    ``delta f = (sigma0 + s1 lam) delta z - sigma2 delta v`` (the derivative of the
    micro-damping ``s1(v_r)`` multiplies ``z' = 0``), so ``q = lam + a`` and
    ``q F = (sigma0 + s1 lam) v_b g'/g + sigma2 (lam + a)`` with ``s1 = sigma1`` or
    ``sigma1 exp(-(v_b/v_d)^2)``.
    """
    _check_law(law)
    p = params
    vb = p["v_b"]
    g, dg = _g(p, vb)
    fstar = g + p["sigma2"] * vb
    base = lam**2 + 2 * p["xi"] * lam + 1 + p["Kc"] * fstar * (1 - np.exp(-lam * p["T"]))
    if law == "stribeck":
        return complex(base + p["N0"] * (dg + p["sigma2"]) * lam)
    a = p["sigma0"] * vb / g
    s1 = p["sigma1"] * (math.exp(-(vb / p["v_d"]) ** 2) if law == "lugre_vdamp" else 1.0)
    qF = (p["sigma0"] + s1 * lam) * vb * dg / g + p["sigma2"] * (lam + a)
    return complex((lam + a) * base + p["N0"] * qF * lam)


def ode_monodromy(params: Mapping[str, float], model: str = "friction_lugre") -> tuple[float, np.ndarray]:
    """Period and Floquet multipliers (largest first) of the attracting cycle at ``Kc = 0``.

    A second method, not a second model: with no delayed term the flagship is an
    ODE, so the monodromy matrix is the variational equation integrated over one
    period by SciPy (LSODA, rtol 1e-10), between two upward crossings of
    ``x = x*``, after a transient of 300 time units from ``u* + (1, 0, 0)``.
    """
    from scipy.integrate import solve_ivp

    import codegen
    from codegen.build.extension import extension_for_model

    m = codegen.get_model(model)
    p = np.ascontiguousarray(m.param_vector(m.resolve(params)))
    ext = extension_for_model(m.name)
    ue = codegen.equilibrium(m, params)
    u = codegen.integrate(m, params, (0, 300), ue + [1.0, 0, 0], rtol=1e-10, atol=1e-12).y_final

    def fv(t, y):
        x = np.ascontiguousarray(y[:3])
        J = np.frombuffer(ext.kernel(m.name, "jac_u", 0.0, x, x, p)).reshape(3, 3)
        return np.concatenate([np.frombuffer(ext.kernel(m.name, "rhs", 0.0, x, x, p)),
                               (J @ y[3:].reshape(3, 3)).ravel()])

    def section(t, y):
        return y[0] - ue[0]
    section.direction = 1
    y0 = np.concatenate([u, np.eye(3).ravel()])
    s = solve_ivp(fv, (0, 20), y0, method="LSODA", rtol=1e-10, atol=1e-12, events=section)
    y0 = np.concatenate([s.y_events[0][0][:3], np.eye(3).ravel()])
    s = solve_ivp(fv, (0, 20), y0, method="LSODA", rtol=1e-10, atol=1e-12, events=section)
    k = np.flatnonzero(s.t_events[0] > 1e-6)[0]
    mu = np.linalg.eigvals(s.y_events[0][k][3:].reshape(3, 3))
    return float(s.t_events[0][k]), mu[np.argsort(-np.abs(mu))]
