"""Lyapunov exponents (tangent equations in C): against Floquet multipliers, the spectrum, bad input."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from peers import ode_monodromy

import codegen
from codegen.build.extension import extension_for_model
from codegen.model import DDEModel, Param, param_symbol, state_symbol
from codegen.simulate.lyapunov import block_exponents, lyapunov_exponents

STICK_SLIP = {"v_b": 0.76, "Kc": 0.0}


def test_stick_slip_cycle_matches_floquet_multipliers():
    """Largest exponent 0 (the flow direction), the next log|mu_2|/period of the monodromy matrix."""
    period, mu = ode_monodromy(STICK_SLIP)
    assert abs(mu[0] - 1) < 1e-6  # accuracy of the independent monodromy matrix
    lam2 = np.log(abs(mu[1])) / period
    m = codegen.get_model("friction_lugre")
    u0 = codegen.equilibrium(m, STICK_SLIP) + [1.0, 0.0, 0.0]
    r = lyapunov_exponents(m, STICK_SLIP, u0, (0, 1200), n=2, transient=200)
    assert r.success, r.message
    assert r.blocks == 10 and 990 < r.t_averaged <= 1000
    # the error of a finite-time average: 4 standard errors of the block means
    assert abs(r.exponents[0]) < 4 * r.stderr[0] + 1e-4
    assert abs(r.exponents[1] - lam2) < 4 * r.stderr[1] + 1e-4
    assert r.exponents[1] < -0.2


def test_equilibrium_exponents_are_the_rightmost_roots():
    """On an equilibrium the exponents are the real parts of the characteristic roots (pairs twice)."""
    roots = codegen.rightmost_roots("mackey_glass", None, k=4)
    r = lyapunov_exponents("mackey_glass", None, [1.0], (0, 4000), n=4, transient=500, method="dopri5")
    assert r.success, r.message
    want = np.sort(roots.real)[::-1]
    assert np.all(np.abs(r.exponents - want) < 4 * r.stderr + 1e-4), (r.exponents, want)


def test_mackey_glass_is_chaotic_with_both_methods():
    """tau = 17: one positive exponent, a zero one (flow direction), the rest negative."""
    for method in ("dopri5", "rodas4"):
        r = lyapunov_exponents("mackey_glass", None, [0.5], (0, 6000), n=3, transient=1000,
                               method=method)
        assert r.success, r.message
        e, s = r.exponents, r.stderr
        assert e[0] > 4 * s[0] and e[0] > 0.002
        assert abs(e[1]) < 4 * s[1] + 2e-4
        assert e[2] < -0.02


def test_block_exponents_by_hand():
    t = np.arange(0.0, 11.0)
    logs = np.column_stack([np.full(11, 0.5), np.r_[0.0, np.tile([-1.0, -3.0], 5)]])
    e, s, tav, nb = block_exponents(t, logs, 0.0, 5)
    assert tav == 10 and nb == 5
    np.testing.assert_allclose(e, [0.5, -2.0])
    np.testing.assert_allclose(s, [0.0, 0.0], atol=1e-15)  # every block holds one -1 and one -3
    e, s, _, nb = block_exponents(t, logs, 0.0, 10)
    assert nb == 10 and s[1] == pytest.approx(np.std([-1, -3] * 5, ddof=1) / np.sqrt(10))


def test_bad_input_is_refused_before_work():
    m = codegen.get_model("friction_lugre")
    u0 = codegen.equilibrium(m, STICK_SLIP)
    with pytest.raises(ValueError, match="n=97 exceeds"):
        lyapunov_exponents(m, STICK_SLIP, u0, (0, 100), n=97)
    with pytest.raises(ValueError, match="transient"):
        lyapunov_exponents(m, STICK_SLIP, u0, (0, 100), n=2, transient=100)
    with pytest.raises(ValueError, match="no room to average"):
        lyapunov_exponents(m, STICK_SLIP, u0, (0, 100), n=2, transient=99)
    with pytest.raises(ValueError, match="^n must be"):
        lyapunov_exponents(m, STICK_SLIP, u0, (0, 100), n=0)
    with pytest.raises(ValueError, match="history"):
        lyapunov_exponents(m, STICK_SLIP, [1.0, 2.0], (0, 100), n=1)
    with pytest.raises(ValueError, match="method"):
        lyapunov_exponents(m, STICK_SLIP, u0, (0, 100), n=1, method="euler")
    y = state_symbol("y")
    ode = DDEModel("no_delay", states=["y"], params=[Param("a", 1.0)], delays=[],
                   rhs=[-param_symbol("a") * y])
    with pytest.raises(ValueError, match="no delays"):
        lyapunov_exponents(ode, None, [1.0], (0, 100))


def test_extension_refuses_bad_arguments():
    """The C entry point checks what Python would: no crash on wrong sizes or values."""
    m = codegen.get_model("wright")
    ext = extension_for_model(m.name)
    p = np.ascontiguousarray(m.param_vector(m.resolve(None)))
    atol = np.full(3, 1e-8)
    args = ("wright", p, 0.0, 10.0, ("constant", np.array([0.1])), 1e-6, atol, 0.0, np.inf, 10**6,
            "rodas4", -1, 2, 1.0)
    assert ext.lyapunov(*args)["status"] == 0
    for i, bad in ((6, np.full(2, 1e-8)), (12, 0), (12, 5000), (13, 0.0), (13, np.nan), (3, -1.0),
                   (4, ("callback", print)), (10, "nope")):
        a = list(args)
        a[i] = bad
        with pytest.raises(ValueError):
            ext.lyapunov(*a)


def test_dependent_tangents_end_with_a_status():
    """Two exponents of a scalar equation with the delay playing no part: a status, not a crash."""
    r = lyapunov_exponents("linear_dde", {"a": 0.0, "b": -1.0}, [1.0], (0, 50), n=2, transient=5,
                           interval=1.0)
    assert r.status == -11 and "independence" in r.message
    assert r.nsteps > 0 and np.all(np.isnan(r.exponents))  # the partial run, nothing averaged


def test_cli_lyapunov_json():
    out = subprocess.run([sys.executable, "-m", "codegen", "lyapunov", "--set", "v_b=0.76", "--set", "Kc=0",
                          "--perturb", "x=1", "--t-end", "600", "--n", "2", "--json"],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert set(d) >= {"exponents", "stderr", "t_averaged"}
    assert len(d["exponents"]) == 2
    assert abs(d["exponents"][0]) < 4 * d["stderr"][0] + 1e-4 and d["exponents"][1] < -0.2


def test_cli_lyapunov_errors(capsys):
    from codegen.cli import main
    for argv, word in ((["--n", "0"], "--n"), (["--t-end", "-1"], "--t-end"),
                       (["--transient", "1e6"], "transient"), (["--set", "v_b=-1"], "v_b")):
        assert main(["lyapunov", *argv]) == 2, argv
        err = capsys.readouterr().err
        assert "error:" in err and word in err, (argv, err)


def test_orbits_report_the_largest_exponent(capsys):
    """On the unstable cycle of the subcritical Hopf point it is log|mu|/P of its unstable multiplier,
    on the stable stick-slip cycle 0."""
    from codegen.cli import main
    assert main(["orbits", "--vary", "v_b", "--range", "0.55", "0.95", "--set", "Kc=0", "--intervals", "20",
                 "--at", "0.76", "--lyapunov", "1000", "--json"]) == 0
    orbs = json.loads(capsys.readouterr().out)["at"][0]["orbits"]
    assert sorted(o["stable"] for o in orbs) == [False, True]
    for o in orbs:
        mu = max(abs(complex(*z)) for z in o["multipliers"])
        want = np.log(mu) / o["period"] if not o["stable"] else 0.0
        assert o["lyapunov_status"] == 0
        assert abs(o["largest_lyapunov"] - want) < 4 * o["largest_lyapunov_stderr"] + 2e-4, (o, want)
    assert min(o["largest_lyapunov"] for o in orbs if not o["stable"]) > 0.005


def test_tight_tolerance_far_from_the_time_origin():
    """The smallest step does not grow with |t|: rtol 1e-8 on the stick-slip cycle started at t0 = 1e5.

    The kinks where v_r changes sign need steps ~1e-11 at this tolerance; a floor 10 eps |t|
    (2e-10 at t = 1e5) made such runs end in "step size underflow".  The same run at t0 = 0
    gives the reference: the dynamics is autonomous, so the two agree to their statistical error.
    """
    m = codegen.get_model("friction_lugre")
    u0 = codegen.equilibrium(m, STICK_SLIP) + [1.0, 0.0, 0.0]
    runs = [lyapunov_exponents(m, STICK_SLIP, u0, (t0, t0 + 600), n=1, transient=200, rtol=1e-8, atol=1e-11)
            for t0 in (0.0, 1e5)]
    for r in runs:
        assert r.success, r.message
        assert abs(r.exponents[0]) < 4 * r.stderr[0] + 1e-4   # the flow direction: exponent 0
    # both runs resolve the same kinks: their step counts agree to a few per cent
    assert abs(runs[1].nsteps - runs[0].nsteps) < 0.05 * runs[0].nsteps


def test_accuracy_check_reports_the_tolerance_change():
    """check_accuracy: the run at rtol/10 beside. On the stick-slip cycle the change is within the error;
    on a stable cycle inside the period-doubling window (v_b = 0.7962), rtol 1e-6 with a uniform
    atol 1e-9 gives a spurious positive exponent that the tighter run does not: status 1."""
    m = codegen.get_model("friction_lugre")
    u0 = codegen.equilibrium(m, STICK_SLIP) + [1.0, 0.0, 0.0]
    r = lyapunov_exponents(m, STICK_SLIP, u0, (0, 600), n=1, transient=200, rtol=1e-6, check_accuracy=True)
    assert r.status == 0 and r.accuracy == "met", r.accuracy_message
    assert r.tolerance_change.shape == (1,) and abs(r.tolerance_change[0]) < 1e-3
    assert np.allclose(r.exponents - r.exponents_tight, r.tolerance_change)
    d = r.to_dict()
    assert d["accuracy"] == "met" and d["tolerance_change"] == [float(r.tolerance_change[0])]
    prm = {"v_b": 0.7962, "Kc": 0.0}
    u0 = codegen.equilibrium(m, prm) + [1.0, 0.0, 0.0]
    r = lyapunov_exponents(m, prm, u0, (0, 2000), n=1, transient=500, rtol=1e-6, atol=1e-9,
                           check_accuracy=True)
    assert r.status == 1 and r.accuracy == "not met" and r.success, r.accuracy_message
    assert "accuracy not met" in r.message
    assert r.exponents[0] - r.exponents_tight[0] > 3 * np.hypot(r.stderr[0], r.stderr_tight[0])
