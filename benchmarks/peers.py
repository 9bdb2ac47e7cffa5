"""The flagship written for JiTCDDE, the peer tool of the tests and benchmarks.

Hand-written from SPEC section 1 in JiTCDDE's own ``y(i)``, ``y(i, t - T)``
notation (not generated from this package's SymPy model), so a comparison with
JiTCDDE checks our whole chain against an independent implementation.
Needs the optional ``jitcdde`` (extra ``bench``/``test``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

__all__ = ["jitcdde_friction_rhs"]


def jitcdde_friction_rhs(params: Mapping[str, float], control: Sequence[str] = ()) -> tuple[list, list]:
    """Right-hand side of the LuGre friction oscillator (constant sigma1) for JiTCDDE.

    Parameters
    ----------
    params : mapping
        All parameter values of ``friction_lugre`` (e.g. ``model.resolve(...)``).
    control : sequence of str
        Parameters kept symbolic, to pass as JiTCDDE ``control_pars`` and set
        with ``set_parameters`` without recompiling.

    Returns
    -------
    rhs : list of 3 symengine expressions (x, v, z)
    control_symbols : list of symengine symbols, in the order of ``control``
    """
    import symengine as se
    from jitcdde import t, y

    syms = {name: se.Symbol(name) for name in control}
    p = {k: syms.get(k, v) for k, v in params.items()}
    vr = p["v_b"] - y(1)
    g = p["mu_k"] + (p["mu_s"] - p["mu_k"]) * se.exp(-(vr / p["v_s"]) ** 2)
    dz = vr - p["sigma0"] * abs(vr) * y(2) / g
    f = p["sigma0"] * y(2) + p["sigma1"] * dz + p["sigma2"] * vr
    rhs = [y(1), -2 * p["xi"] * y(1) - y(0) + (p["N0"] + p["Kc"] * (y(0, t - p["T"]) - y(0))) * f, dz]
    return rhs, [syms[c] for c in control]
