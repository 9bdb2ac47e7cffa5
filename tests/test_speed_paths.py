"""Fast paths against their reference paths: integrator shortcuts, C dense output, segmented sweeps."""

from __future__ import annotations

import numpy as np
import pytest

import codegen
from codegen.models import get_model
from codegen.simulate.equilibrium import equilibrium
from codegen.simulate.measures import dense_eval, dense_eval_python
from codegen.sweep import bifurcation_sweep

M = get_model("friction_lugre")


@pytest.mark.parametrize("method", ["rodas4", "dopri5"])
@pytest.mark.parametrize("params", [{"Kc": 0.0, "v_b": 0.76}, {"Kc": 0.5, "v_b": 0.47}])
def test_shortcuts_keep_every_number(method, params):
    """Reusing J across rejected attempts and skipping lookups at Kc = 0 change counts, not results."""
    u0 = equilibrium(M, params) + np.array([1.0, 0.0, 0.0])
    a = codegen.integrate(M, params, (0, 200), u0, method=method, rtol=1e-5, atol=1e-8, dense_output=True)
    b = codegen.integrate(M, params, (0, 200), u0, method=method, rtol=1e-5, atol=1e-8, dense_output=True,
                          shortcuts=False)
    assert a.success and b.success
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_array_equal(a.y, b.y)
    np.testing.assert_array_equal(a.sol.c, b.sol.c)
    assert (a.nsteps, a.nreject, a.nfev) == (b.nsteps, b.nreject, b.nfev)
    if method == "rodas4":
        # J at every step's end (the break-away check, kept for the next step) on both paths;
        # the reference path evaluates it again at every retry (and after a step as long as
        # the delay, where it looks the delayed states up and the default at Kc = 0 does not)
        assert a.njev >= a.nsteps + 1 and b.njev >= a.njev + a.nreject
        assert a.nreject == 0 or a.njev < b.njev


def test_shortcuts_is_a_bool():
    with pytest.raises(ValueError, match="shortcuts"):
        codegen.integrate(M, None, (0, 1), equilibrium(M, None), shortcuts="yes")


def test_dense_eval_in_c_equals_numpy():
    u0 = equilibrium(M, {"v_b": 0.76}) + np.array([1.0, 0.0, 0.0])
    r = codegen.integrate(M, {"v_b": 0.76}, (0, 50), u0, dense_output=True)
    # out of range and unsorted times included
    ts = np.concatenate([np.linspace(-3, 53, 3001), [25.0, 1.0, 0.0, 50.0, r.sol.t[7]]])
    for got, want in zip(dense_eval(r.sol, ts), dense_eval_python(r.sol, ts)):
        np.testing.assert_array_equal(got, want)


VALUES = np.linspace(0.6, 0.9, 48)
KW = dict(direction="both", t_settle=40.0, t_max=400.0, window=20.0, tol=1e-2, perturb={"x": 0.05})


@pytest.fixture(scope="module")
def sweeps():
    def run(**extra):
        return bifurcation_sweep("friction_lugre", {"Kc": 0.0}, "v_b", VALUES, **KW, **extra)
    return {"seq": run(parallel=False), "seg2": run(parallel=True, segments=6, workers=2),
            "seg1": run(parallel=False, segments=6)}


def test_segmented_sweep_does_not_depend_on_workers(sweeps):
    for k in ("ptp_x", "period", "capped", "t_used", "status"):
        np.testing.assert_array_equal(np.asarray(sweeps["seg2"][k]), np.asarray(sweeps["seg1"][k]))


def test_segmented_sweep_agrees_with_sequential(sweeps):
    """Converged points: the same attractor, amplitudes within 2 tol (the convergence test compares
    two windows to tol, so two runs that both passed it can differ by up to about 2 tol);
    equilibrium vs oscillation and the hysteresis (up != down) are the same at every value."""
    a, b = np.asarray(sweeps["seq"]["ptp_x"]), np.asarray(sweeps["seg2"]["ptp_x"])
    conv = ~np.asarray(sweeps["seq"]["capped"]) & ~np.asarray(sweeps["seg2"]["capped"])
    close = (np.maximum(a, b) <= 1e-6) | (np.abs(a - b) <= 2 * KW["tol"] * np.maximum(a, b))
    assert np.all(close[conv])
    osc_a, osc_b = a > 1e-3, b > 1e-3
    np.testing.assert_array_equal(osc_a, osc_b)
    assert np.any(osc_a[0] != osc_a[1]), "the subcritical Hopf point gives hysteresis in this range"
    np.testing.assert_array_equal(osc_a[0] != osc_a[1], osc_b[0] != osc_b[1])


def test_one_segment_is_the_sequential_sweep():
    vals = VALUES[::4]
    a = bifurcation_sweep("friction_lugre", {"Kc": 0.0}, "v_b", vals, parallel=False, **KW)
    b = bifurcation_sweep("friction_lugre", {"Kc": 0.0}, "v_b", vals, parallel=True, segments=1, **KW)
    assert a.identical(b)


@pytest.mark.parametrize("kw, match", [({"segments": 0}, "segments"), ({"segments": 100}, "segments"),
                                        ({"segments": 2.5}, "segments"), ({"workers": 0}, "workers")])
def test_bad_segments_or_workers(kw, match):
    with pytest.raises(ValueError, match=match):
        bifurcation_sweep("friction_lugre", {"Kc": 0.0}, "v_b", VALUES[:10], **KW, **kw)
