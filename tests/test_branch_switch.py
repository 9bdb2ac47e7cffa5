"""Branch switching at a branch point, and a branch that closes on itself: an isola with closed forms.

The model (no delay; a cycle of angular frequency 1 on the circle ``r^2 = x^2 + y^2`` and a
transverse state ``w``)::

    x' = x g - y,  y' = y g + x,  w' = w (a - 1/2 - w^2) / 10,  g = (1 - (r^2 - 4)^2 - a^2) / 100

has the cycles ``r^2 = 4 +- sqrt(1 - a^2)``, period ``2 pi``, for ``|a| < 1``: an isola in ``a``
with folds at ``a = +-1``.  With ``w = 0`` the multiplier of ``w`` is ``exp(pi (a - 1/2) / 5)``: it
crosses +1 at ``a = 1/2`` on both halves of the isola, a pitchfork (``w -> -w``) whose other branch
has the constant ``w^2 = a - 1/2``.  Everything is checked against these closed forms; nothing of
the continuation is used to make the reference.  (The factors 1/10 and 1/100 keep every
multiplier within [0.2, 2.2]: the steps are bounded by the change of the multipliers.)
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from codegen.analysis.orbits import Orbit, orbit_branch
from codegen.analysis.orbits.collocation import uniform_mesh
from codegen.cli.orbits import orbits_at
from codegen.model import DDEModel, Param, param_symbol, state_symbol

_x, _y, _w = (state_symbol(s) for s in ("x", "y", "w"))
_a = param_symbol("a")
_g = (1 - (_x**2 + _y**2 - 4) ** 2 - _a**2) / 100
ISOLA = DDEModel("ss_isola", states=["x", "y", "w"], params=[Param("a", 0.0)], delays=[],
                 rhs=[_x * _g - _y, _y * _g + _x, _w * (_a - 0.5 - _w**2) / 10])
L, DEG = 16, 4
#: collocation error of the circle at 16 intervals of degree 4: (2 pi / 16)^5 / 5! ~ 8e-5 per unit
#: amplitude, measured 1e-7 on the radius (superconvergence at the mesh points); the closed forms
#: are checked to 1e-6
TOL = 1e-6


def _circle(a: float, upper: bool = True) -> Orbit:
    r = math.sqrt(4 + (1 if upper else -1) * math.sqrt(1 - a * a))
    mesh = uniform_mesh(L)
    s = (mesh[:-1, None] + (np.arange(DEG) / DEG)[None, :] * np.diff(mesh)[:, None]).ravel()
    prof = np.stack([r * np.cos(2 * np.pi * s), r * np.sin(2 * np.pi * s), 0 * s], axis=1)
    return Orbit({"a": a}, mesh, DEG, prof, 2 * np.pi)


@pytest.fixture(scope="module")
def isola():
    return orbit_branch(ISOLA, {}, "a", (-2.0, 2.0), start=_circle(0.0), intervals=L, degree=DEG,
                        step=0.05, max_points=200)


def _radius2(p) -> float:
    """``x^2 + y^2`` along the orbit (constant on these cycles: its spread is checked)."""
    _, u = p.orbit.samples(4)
    r2 = u[:, 0] ** 2 + u[:, 1] ** 2
    assert np.ptp(r2) < 1e-4
    return float(np.mean(r2))


def test_isola_closes_on_itself(isola):
    """The branch from one cycle goes round the isola and stops back at it, saying so."""
    b = isola
    assert b.status == "ok" and "closed on itself" in b.reason, b.reason
    assert len(b.points) < 200
    v = b.values
    assert v.min() == pytest.approx(-1.0, abs=1e-3) and v.max() == pytest.approx(1.0, abs=1e-3)
    for p in b.points:
        assert p.period == pytest.approx(2 * np.pi, rel=TOL)
        up = _radius2(p) > 4
        assert _radius2(p) == pytest.approx(4 + (1 if up else -1) * math.sqrt(max(0.0, 1 - p.value**2)),
                                            abs=1e-4)
    folds = sorted(s.value for s in b.folds())
    assert len(folds) == 2
    assert folds[0] == pytest.approx(-1, abs=TOL) and folds[1] == pytest.approx(1, abs=TOL)
    bps = [s for s in b.specials("branch_point") if s.located]
    assert len(bps) == 2 and all(s.value == pytest.approx(0.5, abs=TOL) for s in bps)


def test_at_lists_each_orbit_once_on_a_closed_branch(isola):
    """At a = 0.3 the closed branch holds two cycles (r^2 = 4 +- sqrt(0.91)); each listed once."""
    found = orbits_at(ISOLA, [isola], 0.3)
    r2 = sorted(_radius2(p) for p in found)
    assert len(found) == 2, r2
    assert r2[0] == pytest.approx(4 - math.sqrt(0.91), abs=1e-4)
    assert r2[1] == pytest.approx(4 + math.sqrt(0.91), abs=1e-4)


def test_switch_at_the_branch_point(isola):
    """From the located branch point the other branch has w^2 = a - 1/2 on the same circle."""
    bps = [s for s in isola.specials("branch_point") if s.located]
    bp = max(bps, key=_radius2)                                 # on the outer circle
    b = orbit_branch(ISOLA, {}, "a", (0.0, 0.9), start=bp, intervals=L, degree=DEG, step=0.05,
                     max_points=40)
    assert b.start["kind"] == "branch_point" and b.status == "ok", b.reason
    assert b.start["multiplier"][0] == pytest.approx(1.0, abs=1e-6)
    far = [p for p in b.points if abs(p.minimum["w"]) > 0.05]
    assert len(far) >= 5
    for p in far:
        w = p.minimum["w"]
        assert p.maximum["w"] == pytest.approx(w, abs=TOL)          # constant along the cycle
        assert w * w == pytest.approx(p.value - 0.5, abs=TOL)
        assert _radius2(p) == pytest.approx(4 + math.sqrt(1 - p.value**2), abs=1e-4)
        assert p.stability == "stable"      # the bifurcating cycles of a supercritical pitchfork


def test_switch_bad_input(isola):
    """A special point that is not a period doubling or branch point, or has no orbit: ValueError
    naming the start."""
    from codegen.analysis.orbits import SpecialPoint
    fold = isola.folds()[0]
    with pytest.raises(ValueError, match="start: a special point of kind period_doubling or branch_point"):
        orbit_branch(ISOLA, {}, "a", (-2.0, 2.0), start=fold, intervals=L, degree=DEG)
    bare = SpecialPoint("branch_point", 0.5, 2 * np.pi, {"x": 4.0, "y": 4.0, "w": 0.0})
    with pytest.raises(ValueError, match="start: the special point has no orbit"):
        orbit_branch(ISOLA, {}, "a", (-2.0, 2.0), start=bare, intervals=L, degree=DEG)
