"""Delay gates: the parameter whose zero switches a delayed term off exactly (derive/gates.py)."""

from __future__ import annotations

import numpy as np
import pytest

import codegen
from codegen.derive.gates import GATE_NEVER, GATE_NONE, delay_gates
from codegen.model import DDEModel, Param, delayed_symbol, param_symbol, state_symbol
from codegen.models import FRICTION_LAWS, friction_oscillator


@pytest.mark.parametrize("law", sorted(FRICTION_LAWS))
def test_flagship_gate_is_the_feedback_gain(law):
    m = friction_oscillator(law)
    assert [m.param_names[g] for g in delay_gates(m)] == ["Kc"]


def _model(rhs, params=("a", "b")):
    return DDEModel("g", states=["y"], params=[Param(p, 1.0) for p in params] + [Param("T", 1.0)],
                    delays=["T"], rhs=[rhs])


def test_gates_none_and_never():
    y, yd = state_symbol("y"), delayed_symbol("y", "T")
    a, b = param_symbol("a"), param_symbol("b")
    assert delay_gates(_model(-a * yd + b * y)) == [0]
    assert delay_gates(_model(-(a + b) * yd)) == [GATE_NONE]     # no single parameter switches it off
    assert delay_gates(_model(-a * y)) == [GATE_NEVER]           # f does not depend on the delay
    assert delay_gates(_model(-b * yd * (1 + a * y))) == [1]


def test_gate_is_emitted_and_gives_the_reference_numbers():
    """Same digits as the reference path with the gate closed (Kc = 0) and open (a wrongly closed
    gate at Kc != 0 would drop the delayed feedback and change the result)."""
    m = codegen.get_model("friction_lugre")
    for kc in (0.0, 0.3):
        vals = {"v_b": 0.76, "Kc": kc}
        u0 = codegen.equilibrium(m, vals) + np.array([1.0, 0.0, 0.0])
        fast = codegen.integrate(m, vals, (0, 60), u0)
        ref = codegen.integrate(m, vals, (0, 60), u0, shortcuts=False)
        assert fast.success and ref.success
        np.testing.assert_array_equal(fast.y, ref.y)
