"""One point of a continuation by simulation: the compiled loop against its Python reference.

``settle`` (csrc/dde_settle.c, one call without the GIL) and ``settle_python`` (the
same loop over ``integrate`` and ``dense_eval``) run the same integrations on the
same grids, so they agree to rounding (1e-12 relative) on every output: measures,
time used, cap flag, status and the history handed on.
"""

from __future__ import annotations

import math
import threading
import zlib

import numpy as np
import pytest

from codegen.models import get_model
from codegen.simulate.equilibrium import equilibrium
from codegen.simulate.settle import settle, settle_python

OPTS = dict(t_settle=40.0, t_max=400.0, window=20.0, tol=1e-2, amp_tol=1e-6, rtol=1e-6, atol=1e-9,
            method="auto", dt_eval=0.01, dt_hist=0.01)

# model, parameters, what the point does
CASES = [
    ("friction_lugre", {"Kc": 0.0, "v_b": 0.6}, "stick-slip cycle, converged"),
    ("friction_lugre", {"Kc": 0.0, "v_b": 0.77}, "slow transient near the Hopf point, capped"),
    ("friction_lugre", {"Kc": 0.0, "v_b": 0.9}, "stable equilibrium, amp_tol"),
    ("wright", {"a": 1.7}, "one state, one delay"),
    ("two_delay_oscillator", {}, "two delays"),
]


def _same(a, b, what):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape, what
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-300, err_msg=what)


def _compare(ra, rb):
    (ma, ha), (mb, hb) = ra, rb
    assert ma.keys() == mb.keys()
    for k in ma:
        if isinstance(ma[k], float) and math.isnan(ma[k]):
            assert math.isnan(mb[k]), k
        else:
            _same(ma[k], mb[k], k)
    if ha is None or hb is None:
        assert ha is None and hb is None
        return
    for x, y, what in zip(ha, hb, ("history times", "history values", "history derivatives")):
        _same(x, y, what)


@pytest.mark.parametrize("name, params, what", CASES, ids=[c[2] for c in CASES])
def test_compiled_point_matches_python_reference(name, params, what):
    m = get_model(name)
    vals = m.resolve(params)
    rng = np.random.default_rng(zlib.crc32(what.encode()))
    u0 = equilibrium(m, vals) + rng.normal(0.0, 0.05, m.n)
    first_c, first_py = settle(m, vals, u0, **OPTS), settle_python(m, vals, u0, **OPTS)
    _compare(first_c, first_py)
    assert first_c[0]["status"] == 0
    # continue from the history handed on (samples with derivatives), at a nearby value
    vals2 = m.resolve({**params, m.param_names[0]: vals[m.param_names[0]] * (1 + 1e-3)})
    _compare(settle(m, vals2, first_c[1], **OPTS), settle_python(m, vals2, first_py[1], **OPTS))


def test_capped_and_converged_as_documented():
    m = get_model("friction_lugre")
    near = m.resolve({"Kc": 0.0, "v_b": 0.77})
    meas, hist = settle(m, near, equilibrium(m, near) + np.array([0.05, 0, 0]), **OPTS)
    assert meas["capped"] and meas["t_used"] <= OPTS["t_max"]
    assert meas["t_used"] + OPTS["window"] > OPTS["t_max"]
    ts, ys, dys = hist
    assert ts[-1] == 0.0 and ts[0] == pytest.approx(-near["T"]) and ys.shape == dys.shape == (3, len(ts))
    far = m.resolve({"Kc": 0.0, "v_b": 0.6})
    meas, _ = settle(m, far, equilibrium(m, far) + np.array([0.05, 0, 0]), **OPTS)
    assert not meas["capped"] and meas["ptp_x"] > 1.0 and meas["t_used"] < OPTS["t_max"]


def test_failed_integration_keeps_status_and_no_history():
    """A negative past makes x**nexp of Mackey-Glass non-finite: the failure comes back as a status."""
    m = get_model("mackey_glass")
    vals = m.resolve({"nexp": 9.5})
    res_c = settle(m, vals, np.array([-0.5]), **OPTS)
    res_py = settle_python(m, vals, np.array([-0.5]), **OPTS)
    assert res_c[0]["status"] < 0 and res_c[1] is None
    assert math.isnan(res_c[0]["ptp_x"])
    _compare(res_c, res_py)


def test_points_on_threads_give_the_same_numbers():
    """Worker threads skip the signal poll; the numbers are those of the main thread."""
    m = get_model("friction_lugre")
    vals = [m.resolve({"Kc": 0.0, "v_b": v}) for v in (0.6, 0.7, 0.8, 0.9)]
    hist = [equilibrium(m, v) + np.array([0.05, 0, 0]) for v in vals]
    main = [settle(m, v, h, **OPTS)[0] for v, h in zip(vals, hist)]
    out = [None] * len(vals)

    def work(i):
        out[i] = settle(m, vals[i], hist[i], **OPTS)[0]

    threads = [threading.Thread(target=work, args=(i,)) for i in range(len(vals))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert out == main


@pytest.mark.parametrize("key, value", [("window", 0.0), ("dt_eval", -1.0), ("t_max", 50.0)])
def test_bad_options_raise(key, value):
    m = get_model("wright")
    with pytest.raises(ValueError, match="settle options"):
        settle(m, m.resolve({}), np.array([0.1]), **{**OPTS, key: value})
