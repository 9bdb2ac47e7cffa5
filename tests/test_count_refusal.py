"""A count of unstable roots that cannot be certified is refused, never returned as if true.

``y'(t) = -a y(t - T)`` (``linear_dde`` with ``b = 0``) has, for ``a = 1``, the
crossings ``T_k = pi/2 + 2 pi k`` each adding a pair (Hayes 1950), so its count
is ``2 ceil((T - pi/2) / (2 pi))``: independent of both counting methods.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import codegen
from codegen.analysis.count_arg import count_by_argument
from codegen.sweep.points import unstable_count


def closed_form(T: float) -> int:
    return 2 * math.ceil((T - math.pi / 2) / (2 * math.pi))


def test_long_delay_counted_exactly():
    """A long delay within the argument principle's budget: the closed form."""
    info: dict = {}
    assert codegen.count_unstable("linear_dde", {"T": 1000.0}, info=info) == closed_form(1000.0) == 318
    assert info["method"] == "argument"


@pytest.mark.parametrize("T", [1e308, 1e30])
def test_delay_beyond_double_precision_is_refused(T):
    """``exp(-lam T)`` unresolved in doubles (and ~T/pi unstable roots): a ValueError naming T."""
    with pytest.raises(ValueError, match=r"T=.*double precision.*not certified"):
        codegen.count_unstable("linear_dde", {"T": T})


def test_argument_principle_refuses_a_huge_delay_without_arithmetic_errors():
    for T in (1e308, 1e30, 1e6):
        with np.errstate(all="raise"):     # no overflow, no division by a subnormal step
            cnt, why = count_by_argument(np.zeros((1, 1)), -np.ones((1, 1, 1)), np.array([T]))
        assert cnt is None and why["reason"] != "certified", why
        if T > 1e16:                       # 2 pi / T below the spacing of the doubles near Omega
            assert "double precision" in why["reason"], why


def test_pseudospectral_only_count_refused_when_roots_do_not_settle():
    """``method='pseudospectral'`` used to return 0 (or 2) with only a warning."""
    with pytest.raises(codegen.CountNotCertified, match="not certified"):
        codegen.count_unstable("linear_dde", {"T": 1e30}, method="pseudospectral")


def test_sweep_point_says_not_computable():
    assert unstable_count(codegen.models.get_model("linear_dde"), {"a": 1.0, "b": 0.0, "T": 1e30}) == -1


def test_chart_with_a_refused_count_is_unresolved_not_labelled(monkeypatch):
    """Every caller keeps a refusal: the chart says unresolved, the sweep point -1 (above)."""
    import codegen.analysis.spectrum as spectrum

    real = spectrum.count_unstable

    def refusing(m, params=None, **kw):
        if params and params.get("a", 0.0) > 2.0:
            raise codegen.CountNotCertified("count_unstable: the count of unstable roots is not "
                                            "certified: test")
        return real(m, params, **kw)

    monkeypatch.setattr(spectrum, "count_unstable", refusing)
    ch = codegen.stability_chart("linear_dde", None, ("a", 0.2, 3.0), ("T", 0.1, 3.0), labels=5)
    assert not ch.certified and ch.unresolved is not None
    right = ch.gx > 2.0
    assert ch.unresolved[:, right].all()           # no label where the count was refused
    assert any("not certified" in n for n in ch.certificate.notes)
