"""Unstable counts by the argument principle (count_arg) against the pseudospectral count.

The reference is :func:`count_unstable` with ``method="pseudospectral"``
(Chebyshev collocation of the generator, N grown until the rightmost roots
agree, Newton-polished): a method that shares nothing with the winding of
``det Delta(i omega)`` but the Jacobians.  Points are random (fixed seeds) in
the boxes of several charts, long regenerative delays included; every count
must agree exactly, whichever path answered.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import codegen
from codegen.analysis.count_arg import count_by_argument
from codegen.analysis.spectrum import count_unstable, linearization
from codegen.model import DDEModel, Param, delayed_symbol, param_symbol, state_symbol


def _chatter() -> DDEModel:
    """Regenerative (machine-tool chatter) oscillator: x'' + 2 zeta x' + x = -w (x - x(t - tau)) - x^3."""
    x, v = state_symbol("x"), state_symbol("v")
    zeta, w = param_symbol("zeta"), param_symbol("w")
    return DDEModel("chatter", states=["x", "v"],
                    params=[Param("zeta", 0.05), Param("w", 0.1), Param("tau", 10.0)], delays=["tau"],
                    rhs=[v, -2 * zeta * v - x - w * (x - delayed_symbol("x", "tau")) - x ** 3])


BOXES = [
    ("friction_lugre", {"T": 1.0}, {"v_b": (0.05, 1.5), "Kc": (0.0, 0.5)}, 8),
    ("friction_lugre", {"sigma0": 1e5, "sigma1": 316.0, "Kc": 0.3},
     {"v_b": (0.05, 1.5), "T": (0.1, 20.0)}, 6),
    ("two_delay_oscillator", {}, {"tau1": (0.1, 10.0), "tau2": (0.1, 10.0)}, 6),
    ("delayed_duffing", {}, {"k": (-1.0, 1.0), "T": (0.1, 60.0)}, 6),
    ("chatter", {}, {"tau": (1.0, 100.0), "w": (0.0, 0.5)}, 8),
]


@pytest.mark.parametrize("name,fixed,box,npts", BOXES, ids=[f"{b[0]}-{'-'.join(b[2])}" for b in BOXES])
def test_counts_agree_on_random_points(name, fixed, box, npts):
    m = _chatter() if name == "chatter" else codegen.get_model(name)
    rng = np.random.default_rng(abs(hash(name + "".join(box))) % 2**32)
    fast = 0
    for _ in range(npts):
        prm = dict(fixed, **{k: float(rng.uniform(*lohi)) for k, lohi in box.items()})
        info: dict = {}
        got = count_unstable(m, prm, info=info)
        assert got == count_unstable(m, prm, method="pseudospectral"), (prm, info)
        fast += info.get("method") == "argument"
    assert fast >= 1                            # the fast path answered at least once in each box


def test_long_delay_is_certified_and_fast():
    m = _chatter()
    prm = {"tau": 60.0, "w": 0.3}
    count_unstable(m, prm)                      # build / load once
    info: dict = {}
    got = count_unstable(m, prm, info=info)
    assert info["method"] == "argument" and info["reason"] == "certified"
    assert got == count_unstable(m, prm, method="pseudospectral") and got > 0


def test_root_on_the_axis_is_refused():
    """Wright at a = pi/2, T = 1: lam = +-i pi/2 exactly; not certified, the pseudospectral count decides."""
    _, A0, A, taus = linearization("wright", {"a": math.pi / 2, "T": 1.0})
    cnt, info = count_by_argument(A0, A, taus)
    assert cnt is None and "margin" in info["reason"]
    d: dict = {}
    assert count_unstable("wright", {"a": math.pi / 2, "T": 1.0}, info=d) == 0
    assert d["method"] == "pseudospectral"
    # just off the axis on both sides, the winding counts the pair (a > pi/2: unstable)
    assert count_by_argument(*linearization("wright", {"a": math.pi / 2 * (1 + 1e-4)})[1:])[0] == 2
    assert count_by_argument(*linearization("wright", {"a": math.pi / 2 * (1 - 1e-4)})[1:])[0] == 0


def test_bad_options():
    with pytest.raises(ValueError, match="method"):
        count_unstable("wright", {}, method="fast")
    with pytest.raises(ValueError, match="info"):
        count_unstable("wright", {}, info=[])
