"""Region fractions of a danger chart on boxes of extreme width: in [0, 1], summing to 1."""

from __future__ import annotations

import numpy as np
import pytest

from codegen.analysis.orbits.danger_rows import region_fractions
from codegen.analysis.raster import ChartRaster


def _raster(xlo: float, xhi: float, xc: float, ny: int = 4) -> ChartRaster:
    """Rows that are stable left of ``x = xc`` and have one pair unstable right of it."""
    ys = (np.arange(ny) + 0.5) / ny
    xs = np.array([xlo, xhi])
    return ChartRaster(xs, ys, np.zeros((ny, 2), dtype=int), np.zeros(ny, dtype=int),
                       [[(xc, 2)] for _ in ys], (xlo, xhi, 0.0, 1.0))


@pytest.mark.parametrize("xlo, xhi", [(5.3e-101, 1e308), (-1.7e308, 1.7e308), (0.0, 1.0)])
def test_fractions_exact_on_any_finite_box(xlo, xhi):
    # the crossing at 3/4 of the box (computed without overflow): the unstable share is 1/4
    xc = 0.25 * xlo + 0.75 * xhi
    with np.errstate(over="raise"):
        frac, rows = region_fractions(_raster(xlo, xhi, xc), [], rows=True)
    assert set(frac) == {"equilibrium", "bistable", "unstable"}
    assert all(0.0 <= v <= 1.0 for v in frac.values()), frac
    assert sum(frac.values()) == pytest.approx(1.0, abs=1e-12)
    assert frac["unstable"] == pytest.approx(0.25, rel=1e-12)
    assert frac["equilibrium"] == pytest.approx(0.75, rel=1e-12)
    assert rows.shape == (4, 3)


def test_danger_zone_on_the_widest_box_gives_fractions_that_sum_to_one():
    """The reported call: ``sigma1`` from 5.3e-101 to 1e308 gave ``{'unstable': inf}``."""
    from codegen.analysis.orbits.danger import danger_zone

    d = danger_zone("friction_lugre", x=("sigma1", 5.3e-101, 1e308), labels=4, intervals=10, fraction_rows=4)
    fr = d.to_json()["region_fractions"]
    assert all(0.0 <= v <= 1.0 for v in fr.values()), fr
    assert sum(fr.values()) == pytest.approx(1.0, abs=1e-12), fr
