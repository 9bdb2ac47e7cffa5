"""The compiled chart path (seeding, continuation and labels in C) against the Python reference path.

Both paths carry out the same steps (same grids, bisection rule, interpolation,
deduplication); the only arithmetic that differs is the evaluation of the phase
brackets (C against NumPy), and each bracket is then polished by the same C
Newton to 1e-13, so seeds agree to rounding and the continuation from them is
the same computation.  Curves are compared point for point at 1e-12 (the
corrector tolerance), labels exactly.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from codegen.analysis import gain_delay_curves, hopf_curves, hopf_points, stability_chart

LINES = [
    ("friction_lugre", {"Kc": 0.5, "T": 1.0}, "v_b", (0.05, 3.0)),
    ("friction_lugre", {"v_b": 0.4, "Kc": 1.0}, "T", (0.05, 65.0)),
    ("friction_lugre", {"T": 1.0, "Kc": 0.0}, "v_b", (0.05, 1.5)),   # no delayed term: roots of P
    ("friction_lugre", {"T": 1.0, "v_b": 0.5}, "Kc", (0.0, 3.0)),
    ("friction_lugre_vdamp", {"Kc": 1.2, "T": 2.5}, "v_b", (0.05, 2.0)),
    ("wright", None, "a", (0.5, 6.0)),
]


@pytest.mark.parametrize("model, params, vary, bounds", LINES)
@pytest.mark.parametrize("grid", [60, 400])
def test_hopf_points_compiled_equal_python(model, params, vary, bounds, grid):
    new = hopf_points(model, params, vary, bounds, grid=grid)
    old = hopf_points(model, params, vary, bounds, grid=grid, engine="python")
    assert len(new) == len(old)
    for a, b in zip(new, old):
        assert a.value == pytest.approx(b.value, rel=1e-12, abs=1e-12)
        assert a.omega == pytest.approx(b.omega, rel=1e-12, abs=1e-12)
        assert a.crossing == b.crossing
        assert a.params == pytest.approx(b.params, rel=1e-12)


PLANES = [
    ({"v_b": 0.4}, ("Kc", 0.0, 3.0), ("T", 0.05, 65.0), 12),     # 10 delay branches
    ({"T": 1.0}, ("v_b", 0.05, 1.5), ("Kc", 0.0, 3.0), 5),
    ({"v_b": 0.4}, ("Kc", 0.0, 3.0), ("T", 0.05, 10.0), 5),
    ({"Kc": 0.5}, ("v_b", 0.05, 1.5), ("T", 0.05, 10.0), 5),
]


@pytest.mark.parametrize("params, x, y, lines", PLANES)
def test_hopf_curves_compiled_equal_python(params, x, y, lines):
    new = hopf_curves("friction_lugre", params, x, y, lines=lines)
    old = hopf_curves("friction_lugre", params, x, y, lines=lines, engine="python")
    assert len(new) == len(old) > 0
    for a, b in zip(new, old):
        assert len(a.x) == len(b.x)
        for k in ("x", "y", "omega"):
            np.testing.assert_allclose(getattr(a, k), getattr(b, k), rtol=0, atol=1e-12)
        assert a.message == b.message


def test_continuation_lies_on_the_closed_form():
    """(Kc, T): each interior continuation point satisfies the closed form at its own omega:
    Kc = g(omega) and T = T_k(omega) for some branch k (the corrector's 1e-12 scaled tolerance,
    times the box size and the conditioning of g and T_k near the curve: 1e-9)."""
    curves = hopf_curves("friction_lugre", {"v_b": 0.4}, ("Kc", 0.0, 3.0), ("T", 0.05, 65.0), lines=12)
    # the closed form has 18 pieces in this box (branches k = 0..16, T_k spaced 2 pi / omega, about
    # 0.06-0.1 of the box height apart); one is a short corner piece between seed lines.  Seeds are
    # deduplicated by distance to a traced segment *and* frequency: by distance to the samples
    # alone (3 hmax = 0.09) neighbouring branches were merged and only 10 curves came back.
    assert len(curves) == 17
    for c in curves:
        w = c.omega[1:-1]
        closed = gain_delay_curves("friction_lugre", {"v_b": 0.4}, omega=w, branches=20)
        np.testing.assert_allclose(closed[0].x, c.x[1:-1], rtol=0, atol=1e-9)
        dist = np.min(np.abs(np.array([b.y for b in closed]) - c.y[1:-1]), axis=0)
        assert np.max(dist) < 1e-9 * 65


CHARTS = [
    ({"v_b": 0.4}, ("Kc", 0.0, 3.0), ("T", 0.05, 10.0), 40),
    ({"T": 1.0}, ("v_b", 0.05, 1.5), ("Kc", 0.0, 3.0), 30),
    ({"v_b": 0.4}, ("Kc", 0.0, 3.0), ("T", 0.3, 8.0), 6),
    ({"v_b": 0.4}, ("Kc", 0.5, 3.0), ("T", 0.3, 8.0), 10),  # delayed term at x = lo
    ({"Kc": 0.5}, ("v_b", 0.05, 1.5), ("T", 0.05, 10.0), 10),
]


@pytest.mark.parametrize("params, x, y, labels", CHARTS)
def test_labels_compiled_equal_python(params, x, y, labels):
    new = stability_chart("friction_lugre", params, x, y, labels=labels)
    old = stability_chart("friction_lugre", params, x, y, labels=labels, engine="python")
    assert new.unstable.shape == (labels, labels)
    np.testing.assert_array_equal(new.unstable, old.unstable)
    assert len(new.curves) == len(old.curves)


def test_labels_reach_unstable_regions():
    """The (Kc, T) chart of P0 at v_b = 0.4 has stable cells and cells with 2 and 4 unstable roots."""
    ch = stability_chart("friction_lugre", {"v_b": 0.4}, ("Kc", 0.0, 3.0), ("T", 0.05, 10.0), labels=50)
    assert {0, 2, 4} <= set(np.unique(ch.unstable).astype(int))
    assert math.isfinite(float(np.sum(ch.unstable)))


@pytest.mark.parametrize("call, match", [
    (lambda: hopf_points("friction_lugre", None, "v_b", (0.1, 1), engine="fortran"), "engine"),
    (lambda: hopf_curves("friction_lugre", None, engine=None), "engine"),
    (lambda: hopf_curves("friction_lugre", None, maxpts=1), "maxpts"),
    (lambda: hopf_curves("friction_lugre", None, h=0.05, hmax=0.01), "hmax"),
    (lambda: hopf_curves("friction_lugre", None, tol=-1.0), "tol"),
    (lambda: hopf_points("friction_lugre", None, "v_b", (0.1, 1), tol=float("nan")), "tol"),
])
def test_bad_input_names_the_parameter(call, match):
    with pytest.raises(ValueError, match=match):
        call()
