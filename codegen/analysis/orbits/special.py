"""Test functions of special points on a branch of periodic orbits, and their location.

* fold of cycles: the parameter component of the branch tangent changes sign
  (a turning point; a multiplier passes through +1 there);
* period doubling: a real multiplier crosses the unit circle at -1;
* torus (Neimark-Sacker): a complex pair crosses the unit circle;
* grazing: a switching function of the right-hand side (the argument of an
  ``Abs``, ``sign``, ``Heaviside``, ``Max``/``Min`` or a ``Piecewise``
  condition -- for LuGre friction ``v_r = v_b - v``) starts or stops changing
  sign along the orbit; the right-hand side has a kink there.

Location is by the Illinois variant of regula falsi on the pseudo-arclength
from the last point before the sign change: each evaluation is a corrector
step onto the branch, so the located point is an orbit (not an interpolation).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

__all__ = ["illinois", "illinois_many", "switching_functions", "switching_times", "classify_crossing"]


def illinois(fun: Callable[[float], float], a: float, fa: float, b: float, fb: float,
             xtol: float, ftol: float = 0.0, maxiter: int = 30) -> float:
    """A root of ``fun`` in ``[a, b]`` with ``fa fb < 0`` (Illinois regula falsi)."""
    side = 0
    x = b
    for _ in range(maxiter):
        x = b - fb * (b - a) / (fb - fa) if fb != fa else 0.5 * (a + b)
        if not (min(a, b) < x < max(a, b)):
            x = 0.5 * (a + b)
        fx = fun(x)
        if abs(fx) <= ftol or abs(b - a) < xtol:
            return x
        if fx * fb < 0:
            a, fa = b, fb
            b, fb = x, fx
            side = 0
        else:
            b, fb = x, fx
            if side == -1:
                fa *= 0.5
            side = -1
    return x


def switching_functions(model) -> list[tuple[str, Callable]]:
    """The model's switching functions (see :meth:`DDEModel.switching_functions`)."""
    return model.switching_functions()


def illinois_many(fun: Callable[[np.ndarray, np.ndarray], np.ndarray], a: np.ndarray, fa: np.ndarray,
                  b: np.ndarray, fb: np.ndarray, xtol: float, maxiter: int = 30) -> np.ndarray:
    """:func:`illinois` on many brackets at once, element by element the same iterates.

    ``fun(x, idx)`` evaluates the functions of brackets ``idx`` at ``x``
    (arrays of equal length): one vectorised call per iteration instead of
    one per bracket and iteration.
    """
    a, fa, b, fb = (np.array(v, float) for v in (a, fa, b, fb))
    x = b.copy()
    side = np.zeros(len(a), int)
    act = np.arange(len(a))
    for _ in range(maxiter):
        if not len(act):
            break
        A, FA, B, FB = a[act], fa[act], b[act], fb[act]
        with np.errstate(divide="ignore", invalid="ignore"):
            X = np.where(FB != FA, B - FB * (B - A) / (FB - FA), 0.5 * (A + B))
        bad = ~((np.minimum(A, B) < X) & (X < np.maximum(A, B)))
        X[bad] = 0.5 * (A[bad] + B[bad])
        FX = np.asarray(fun(X, act), float)
        x[act] = X
        done = (FX == 0) | (np.abs(B - A) < xtol)
        flip = FX * FB < 0
        keep = ~done
        i = act[keep & flip]
        a[i], fa[i] = b[i], fb[i]
        side[i] = 0
        j = act[keep & ~flip]
        fa[j] = np.where(side[j] == -1, 0.5 * fa[j], fa[j])
        side[j] = -1
        k = act[keep]
        b[k], fb[k] = X[keep], FX[keep]
        act = act[keep]
    return x


def switching_times(model, orb, switch=None, per_interval: int = 16) -> np.ndarray:
    """Where the orbit crosses a switching surface: sorted times in ``[0, 1)`` (scaled time).

    Each switching function (:meth:`DDEModel.switching_functions`, on the current and
    delayed states of the profile) is sampled ``per_interval`` times per mesh
    interval; every sign change is refined by Illinois to 1e-13 in ``s``
    (:func:`illinois_many`: all sign changes of a function together).
    """
    switch = switching_functions(model) if switch is None else switch
    if not switch:
        return np.zeros(0)
    p = np.array([orb.params[k] for k in model.param_names], float)
    taus = [orb.params[k] for k in model.delays]

    def states(s: np.ndarray):
        ud = np.stack([orb(s - tau / orb.period) for tau in taus], axis=1) if taus else \
            np.zeros((len(s), 0, model.n))
        return orb(s), ud

    s, _ = orb.samples(per_interval)
    s = np.append(s, 1.0)
    u, ud = states(s)
    out = []
    for _, fn in switch:
        g = np.asarray(fn(u, ud, p), float)
        k = np.nonzero(g[:-1] * g[1:] < 0)[0]
        if len(k):
            def gs(x, idx, fn=fn):
                return np.broadcast_to(np.asarray(fn(*states(x), p), float), (len(x),))
            out.extend(illinois_many(gs, s[k], g[k], s[k + 1], g[k + 1], xtol=1e-13) % 1.0)
    return np.unique(np.asarray(out, float))


def classify_crossing(mu_a: np.ndarray, mu_b: np.ndarray) -> tuple[str, complex]:
    """Kind of the multiplier that crossed the unit circle between two points (nontrivial sets)."""
    if len(mu_b) == 0:
        return "unknown", complex(np.nan)
    k = int(np.argmin(np.abs(np.abs(mu_b) - 1.0)))
    z = complex(mu_b[k])
    ang = abs(math.atan2(z.imag, z.real))
    if abs(z.imag) < 1e-6 * max(1.0, abs(z)):
        return ("period_doubling" if z.real < 0 else "branch_point"), z
    if ang > math.pi - 1e-3:
        return "period_doubling", z
    return "torus", z
