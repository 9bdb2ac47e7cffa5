"""Bad arguments to the public API: a ValueError naming the argument, before any work.

Each case is a symptom measured before the checks (``codegen/simulate/validate.py``):
``hopf_curves(h=1e-20)`` returned ten zero-length closed curves; 2**31 ``branches``,
``labels`` or ``fraction_rows`` ran out of memory; ``lines=2**63``, ``max_steps=2**63``
raised OverflowError, ``stability_surface(n_omega=0)`` ZeroDivisionError, ``n_vb="a"``
TypeError, ``stability_chart(labels=2**63)`` IndexError, ``criticality_along(curve=None)``
AttributeError; ``orbit_branch(max_period=-1)`` and nan were accepted; unknown options
raised TypeError from deep inside; ``delay_switches(T_max=2**63)`` and
``equilibrium(maxiter=2**63)`` looped without bound; the fuzzer found the TypeErrors of
``bifurcation_sweep(params=[1.0])``, ``stability_surface(Kc=[1.0])``, ``HopfTask(bounds=nan)``
and ``DDEModel(states=None)``.
"""

from __future__ import annotations

import math
import time

import pytest

import codegen
from codegen.simulate.validate import check_memory, memory_budget

LUGRE = "friction_lugre"
P = {"v_b": 0.4}

CASES = [
    ("h", lambda: codegen.hopf_curves(LUGRE, P, h=1e-20)),
    ("h", lambda: codegen.stability_chart(LUGRE, P, h=1e-20)),
    ("hmax", lambda: codegen.hopf_curves(LUGRE, P, h=1e-6, hmax=1e-6)),
    ("lines", lambda: codegen.hopf_curves(LUGRE, P, lines=2**63)),
    ("labels", lambda: codegen.stability_chart(LUGRE, P, labels=2**63)),
    ("foo", lambda: codegen.stability_chart(LUGRE, P, foo=3)),
    ("foo", lambda: codegen.count_unstable(LUGRE, P, foo=1)),
    ("N", lambda: codegen.rightmost_roots(LUGRE, {"v_b": 0.4, "Kc": 0.5}, N=2**31)),
    ("branches", lambda: codegen.gain_delay_curves(LUGRE, P, branches=2**31)),
    ("T_max", lambda: codegen.delay_switches(LUGRE, {"v_b": 0.2, "Kc": 1.0}, T_max=2.0**63)),
    ("T_max", lambda: codegen.delay_switches(LUGRE, {"v_b": 0.2, "Kc": 1.0}, T_max=math.nan)),
    ("n_vb", lambda: codegen.stability_surface(n_vb=0)),
    ("n_vb", lambda: codegen.stability_surface(n_vb="a")),
    ("n_omega", lambda: codegen.stability_surface(n_omega=0)),
    ("branches", lambda: codegen.stability_surface(branches=2**31)),
    ("labels", lambda: codegen.danger_zone(LUGRE, labels=2**31)),
    ("fraction_rows", lambda: codegen.danger_zone(LUGRE, fraction_rows=10**9)),
    ("intervals", lambda: codegen.danger_zone(LUGRE, intervals=3)),
    ("offset", lambda: codegen.danger_zone(LUGRE, offset=math.nan)),
    ("fold_orbit", lambda: codegen.fold_curve(LUGRE, None, ("v_b", 0.3, 1.2), ("Kc", 0, 0.5))),
    ("max_period", lambda: codegen.orbit_branch(LUGRE, {"Kc": 0.5, "T": 1.0}, max_period=-1.0)),
    ("max_period", lambda: codegen.orbit_branch(LUGRE, {"Kc": 0.5, "T": 1.0}, max_period=math.nan)),
    ("max_points", lambda: codegen.orbit_branch(LUGRE, {"Kc": 0.5, "T": 1.0}, max_points=10**9)),
    ("curve", lambda: codegen.criticality_along(LUGRE, P, None)),
    ("max_steps", lambda: codegen.lyapunov_exponents("wright", None, [0.1], (0, 10), max_steps=2**63)),
    ("blocks", lambda: codegen.lyapunov_exponents("wright", None, [0.1], (0, 10), blocks=2**63)),
    ("interval", lambda: codegen.lyapunov_exponents("wright", None, [0.1], (0, 10), interval=1e-300)),
    ("maxiter", lambda: codegen.equilibrium(LUGRE, P, maxiter=2**63)),
    ("maxiter", lambda: codegen.equilibrium(LUGRE, P, maxiter=1.5)),
    ("params", lambda: codegen.bifurcation_sweep(LUGRE, [1.0], "v_b", [0.5], progress=False)),
    ("Kc range", lambda: codegen.stability_surface(Kc=[1.0])),
    ("bounds", lambda: codegen.HopfTask(LUGRE, "v_b", math.nan)),
    ("states", lambda: codegen.DDEModel("rz_m", None, [], [], [])),
    # found by the by-hand fuzzer run (TypeError, AttributeError, or a NaN coefficient)
    ("perturb", lambda: codegen.from_simulation("linear_dde", t_end=5.0, intervals=10, perturb=3)),
    ("perturb", lambda: codegen.SimulationTask(t_end=5.0, perturb=[1.0], window=1.0)),
    ("large", lambda: codegen.verify_danger(LUGRE, None, large=math.nan)),
    ("atol", lambda: codegen.bifurcation_sweep("wright", None, "a", [1.2], atol=None, progress=False)),
    ("transient", lambda: codegen.lyapunov_exponents("wright", None, [0.1], (0, 10), transient=[1.0])),
    ("Hopf point", lambda: codegen.lyapunov_coefficient("wright", None, 1e308)),
    # a sample step far below its window: a MemoryError from the C core before (by-hand fuzzer run)
    ("dt_eval", lambda: codegen.basin_stability("linear_dde", None, samples=4, amplitude=3000.0, t_settle=0.5,
                                                window=2.0, t_max=20.0, dt_eval=1e-10, workers=1)),
    ("dt_hist", lambda: codegen.basin_stability("wright", None, samples=2, dt_hist=1e-12, workers=1)),
    ("dt_eval", lambda: codegen.bifurcation_sweep("wright", None, "a", [1.2], dt_eval=1e-12, progress=False)),
    ("dt_eval", lambda: codegen.SimulationTask("wright", None, dt_eval=1e-12)),
    # the last by-hand fuzzer run: a TypeError and an AttributeError before
    ("perturbations", lambda: codegen.basin_stability("wright", None, perturbations={"a": 1}, workers=1)),
    ("params", lambda: codegen.DDEModel("x", {"a": 1}, {"a": 1}, {"a": 1}, {"a": 1})),
    ("window", lambda: codegen.basin_stability("wright", None, samples=4, t_settle=2.4e-35, window=2.4e-35,
                                               t_max=3000.0, workers=1)),      # 1e38 windows: a hang before
]


@pytest.mark.parametrize("name, call", CASES, ids=[f"{i}-{c[0]}" for i, c in enumerate(CASES)])
def test_bad_argument_is_a_value_error_naming_it(name, call):
    t0 = time.perf_counter()
    with pytest.raises(ValueError) as exc:
        call()
    msg = str(exc.value)
    assert name in msg, msg
    assert "%g" not in msg and "%d" not in msg, msg
    assert time.perf_counter() - t0 < 20   # refused up front: a bound, not a timing target


def test_memory_budget_is_configurable(monkeypatch):
    monkeypatch.delenv("CODEGEN_MEMORY_BUDGET", raising=False)
    assert memory_budget() == 4 * 2**30
    for raw, val in (("2G", 2 * 2**30), ("500M", 500 * 2**20), ("12345", 12345), ("1.5k", 1536)):
        monkeypatch.setenv("CODEGEN_MEMORY_BUDGET", raw)
        assert memory_budget() == val
    monkeypatch.setenv("CODEGEN_MEMORY_BUDGET", "1M")
    check_memory(2**20, "x")
    want = r"^x: the grid would need about 2 MiB, over the memory budget of 1 MiB"
    with pytest.raises(ValueError, match=want):
        check_memory(2 * 2**20, "x", "the grid")
    # the same call passes or fails with the budget: the record of a long Lyapunov run
    with pytest.raises(ValueError, match="renormalisation record"):
        codegen.lyapunov_exponents("wright", None, [0.1], (0, 1e5), interval=1.0)
    for bad in ("lots", "-1G", "0"):
        monkeypatch.setenv("CODEGEN_MEMORY_BUDGET", bad)
        with pytest.raises(ValueError, match="CODEGEN_MEMORY_BUDGET"):
            memory_budget()
