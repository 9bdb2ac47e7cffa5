"""A component that fails inside a composite result makes the result say so.

Before, a criticality computation that failed on one Hopf curve ended ``danger_zone``
with the exception (the chart, the other curves and their folds lost), and a failed
raster of the region fractions did the same.  Now each failure is a note (the chart
is ``incomplete``) and the rest of the result is kept.  The failures are injected
(the components are replaced by ones that raise), so the test does not depend on
finding a parameter set where the numerics break.
"""

from __future__ import annotations

import numpy as np

import codegen
import codegen.analysis.orbits.danger as danger

ARGS = dict(params={"T": 1.0}, x=("v_b", 0.3, 1.2), y=("Kc", 0.0, 0.5), labels=6)


def _raise(*a, **k):
    raise RuntimeError("injected failure")


def test_failed_criticality_is_a_note_per_curve(monkeypatch):
    monkeypatch.setattr(danger, "criticality_along", _raise)
    ch = codegen.danger_zone("friction_lugre", **ARGS)
    assert len(ch.hopf_curves) >= 1
    lost = [n for n in ch.notes if n.startswith("criticality along Hopf curve")]
    assert len(lost) == len(ch.hopf_curves) and all("injected failure" in n for n in lost)
    assert ch.incomplete
    assert ch.regions.shape == (len(ch.gy), len(ch.gx))
    assert ch.fold_curves == [] and all(np.all(np.isnan(rb)) for rb in ch.hopf_re_beta)


def test_failed_region_fractions_are_a_note(monkeypatch):
    monkeypatch.setattr(danger, "criticality_along", _raise)   # no branch searches: keeps it cheap
    monkeypatch.setattr(danger, "chart_raster", _raise)
    ch = codegen.danger_zone("friction_lugre", **ARGS)
    assert ch.fractions is None and ch.incomplete
    assert any(n.startswith("region fractions from the raster failed") for n in ch.notes)
    js = ch.to_json()   # the grid's shares stand in, and say they sum to one
    assert abs(sum(js["region_fractions"].values()) - 1.0) < 1e-12
