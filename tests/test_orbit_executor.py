"""The small map of the orbit room (threads / in turn) and the danger chart's worker arguments."""

from __future__ import annotations

import threading

import pytest

import codegen
from codegen.analysis.orbits.executor import mapper


def test_mapper_keeps_order_and_uses_threads():
    names = []

    def f(x):
        names.append(threading.current_thread().name)
        return x * x

    items = list(range(7))
    assert mapper(1)(f, items) == [x * x for x in items]
    assert all(not n.startswith("orbits") for n in names)
    names.clear()
    assert mapper(3)(f, items) == [x * x for x in items]
    assert any(n.startswith("orbits") for n in names)


@pytest.mark.parametrize("kw,match", [({"workers": 0}, "workers"), ({"workers": 1.5}, "workers"),
                                      ({"workers": True}, "workers"), ({"scheduler": 3}, "scheduler")])
def test_danger_zone_refuses_bad_workers(kw, match):
    with pytest.raises(ValueError, match=match):
        codegen.danger_zone("friction_lugre", {"T": 1.0}, **kw)
