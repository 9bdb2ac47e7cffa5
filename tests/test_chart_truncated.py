"""Hopf curves cut at ``maxpts`` (a small ``hmax``): extended or marked, never duplicated.

Independent reference: for ``y' = -a y(t - T)`` (``linear_dde``, ``b = 0``) the Hopf curves
are ``a T = pi/2 + 2 pi k`` with ``omega = a`` (the root ``i a`` of ``lam + a exp(-lam T)``).
In the box ``a in [0.2, 3]``, ``T in [0.1, 3]`` these are ``k = 0`` (from ``(pi/6, 3)`` to
``(3, pi/6)``) and ``k = 1`` (from ``(5 pi/6, 3)`` to ``(3, 5 pi/6)``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import codegen

BOX = (("a", 0.2, 3.0), ("T", 0.1, 3.0))
SMALL = {"h": 1e-3, "hmax": 1e-3, "maxpts": 300}    # a full k = 0 curve needs ~3600 such points


def _branch(c) -> int:
    k = np.round((c.x * c.y - math.pi / 2) / (2 * math.pi))
    assert np.all(k == k[0]), "a curve runs on two branches"
    return int(k[0])


def test_hopf_curves_cut_at_maxpts_say_so():
    curves = codegen.hopf_curves("linear_dde", None, *BOX, **SMALL)
    assert any(c.truncated for c in curves)
    for c in curves:
        assert c.truncated == ("output buffer full" in c.message)


def test_chart_with_small_steps_has_each_curve_once_and_whole():
    ch = codegen.stability_chart("linear_dde", None, *BOX, labels=5, **SMALL)
    ref = codegen.stability_chart("linear_dde", None, *BOX, labels=5)
    np.testing.assert_array_equal(ch.unstable, ref.unstable)
    cut = [c for c in ch.curves if c.truncated]
    if cut:     # what could not be extended is said, and the chart is not certified
        assert not ch.certified and any("truncated" in n for n in ch.certificate.notes)
        return
    assert ch.certified
    assert sorted(_branch(c) for c in ch.curves) == [0, 1]          # no copy, no piece
    for c in ch.curves:
        k = _branch(c)
        np.testing.assert_allclose(c.x * c.y, math.pi / 2 + 2 * math.pi * k, rtol=1e-8)
        np.testing.assert_allclose(c.omega, c.x, rtol=1e-8)
        ends = sorted([(c.x[0], c.y[0]), (c.x[-1], c.y[-1])])
        a0 = (math.pi / 2 + 2 * math.pi * k) / 3.0
        np.testing.assert_allclose(ends, [(a0, 3.0), (3.0, a0)], atol=1e-8)   # edge to edge


def test_truncation_beyond_the_extension_budget_is_in_the_certificate():
    """hmax at its floor and maxpts = 2: the extensions run out, the certificate says so."""
    ch = codegen.stability_chart("linear_dde", None, *BOX, labels=3, h=1e-4, hmax=1e-4, maxpts=2)
    if any(c.truncated for c in ch.curves):
        assert not ch.certified
        assert any("truncated" in n for n in ch.certificate.notes)
        assert ch.certificate.to_json()["curves_truncated"] >= 1
    else:
        pytest.fail("two points per direction cannot reach the box edges")
