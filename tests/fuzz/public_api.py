"""Hypothesis over the public API, run as a separate process by ``tests/test_fuzz.py``.

Every call must either return a sane result or raise ValueError (bad input, the
argument named); a crash kills this process (the parent sees the signal), a hang
is cut by SIGALRM (the C loops poll for signals, so the alarm's exception
surfaces), anything else is counted.  Prints one JSON line of counts.

Usage: python -m tests.fuzz.public_api EXAMPLES_PER_FUNCTION [SEED]
"""

from __future__ import annotations

import json
import math
import signal
import sys
import tempfile
from collections import Counter

import numpy as np
from hypothesis import HealthCheck, given, seed, settings
from hypothesis import configuration as hconf
from hypothesis import strategies as st

import codegen
from codegen.simulate.result import STATUS

hconf.set_hypothesis_home_dir(tempfile.mkdtemp(prefix="codegen-fuzz-"))

COUNTS: Counter = Counter()
PROBLEMS: list[str] = []
MODELS = {"wright": 1, "linear_dde": 1, "delayed_duffing": 2, "friction_lugre": 3, "friction_stribeck": 2}
PARAMS = {m: codegen.get_model(m).param_names for m in MODELS}


class Hang(Exception):
    """Raised by SIGALRM: the call ran past its time limit."""


def _alarm(signum, frame):
    raise Hang()


def _call(what: str, fn, check=None, limit: int = 60):
    COUNTS["calls"] += 1
    signal.alarm(limit)
    try:
        out = fn()
    except ValueError:
        COUNTS["value_error"] += 1
        return
    except Hang:
        COUNTS["hangs"] += 1
        PROBLEMS.append(f"hang: {what}")
        return
    except Exception as e:  # noqa: BLE001 - anything else is a finding
        COUNTS["other_exceptions"] += 1
        PROBLEMS.append(f"{what}: {type(e).__name__}: {e}")
        return
    finally:
        signal.alarm(0)
    COUNTS["returned"] += 1
    if check is not None:
        bad = check(out)
        if bad:
            COUNTS["wrong_results"] += 1
            PROBLEMS.append(f"{what}: {bad}")


# values from ordinary to hostile
nums = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.floats(-5, 5),
                 st.sampled_from([0.0, -0.0, 1e-300, 1e308, -1e308, 2.0**63, 1.0, 0.5]))
ints = st.one_of(st.integers(-2**70, 2**70), st.integers(-3, 50), st.booleans(), nums)
model_names = st.sampled_from(sorted(MODELS))


def _params(model):
    return st.dictionaries(st.sampled_from(list(PARAMS[model]) + ["nope"]), nums, max_size=3)


def _check_result(r):
    if r.status not in STATUS:
        return f"status {r.status} unknown"
    if r.y.shape != (len(r.states), len(r.t)):
        return f"y shape {r.y.shape} for {len(r.t)} times"
    if r.success and not (np.all(np.isfinite(r.y)) and np.all(np.isfinite(r.y_final))):
        return "success with non-finite values"
    if r.success and r.sol is not None and len(r.sol.t):
        ts = np.linspace(r.sol.t_min, r.sol.t_max, 17)
        if not np.all(np.isfinite(r.sol(ts))):
            return "success with a non-finite dense solution"
    if not r.success and not r.message:
        return "failure without a message"
    return None


@st.composite
def integrate_args(draw):
    model = draw(model_names)
    n = MODELS[model]
    t0 = draw(st.one_of(st.just(0.0), nums))
    t1 = draw(st.one_of(st.sampled_from([1.0, 5.0, 20.0]), nums))
    hist = draw(st.one_of(st.lists(nums, min_size=n, max_size=n), st.lists(nums, max_size=4),
                          st.just(None), st.just("x")))
    kw = draw(st.fixed_dictionaries({}, optional={
        "method": st.sampled_from(["auto", "dopri5", "rodas4", "euler"]),
        "rtol": nums, "atol": st.one_of(nums, st.lists(nums, min_size=n, max_size=n)),
        "max_step": nums, "first_step": nums, "max_steps": ints,
        "dense_output": st.booleans(), "disc_order": ints,
        "t_eval": st.lists(nums, max_size=5), "max_output_bytes": nums,
    }))
    if "max_steps" not in kw:
        kw["max_steps"] = 20000   # bounded work per example
    return model, draw(_params(model)), (t0, t1), hist, kw


@given(integrate_args())
def fuzz_integrate(args):
    model, params, span, hist, kw = args
    _call(f"integrate({model}, {params}, {span}, {hist}, {kw})",
          lambda: codegen.integrate(model, params, span, hist, **kw), _check_result)


@given(model_names.flatmap(lambda m: st.tuples(st.just(m), _params(m), st.sampled_from(PARAMS[m] + ("q",)),
                                              st.tuples(nums, nums), ints)))
def fuzz_hopf_points(args):
    model, params, vary, bounds, grid = args
    def check(pts):
        for h in pts:
            if not (math.isfinite(h.value) and math.isfinite(h.omega) and h.omega > 0):
                return f"non-finite or non-positive Hopf point {h}"
        return None
    _call(f"hopf_points({model}, {params}, {vary}, {bounds}, grid={grid})",
          lambda: codegen.hopf_points(model, params, vary, bounds, grid=grid), check)


@given(st.tuples(_params("friction_lugre"), st.tuples(st.sampled_from(["Kc", "v_b", "q"]), nums, nums),
                 st.tuples(st.sampled_from(["T", "Kc"]), nums, nums),
                 st.fixed_dictionaries({}, optional={"h": nums, "hmax": nums, "tol": nums, "lines": ints,
                                                     "maxpts": ints})))
def fuzz_hopf_curves(args):
    params, x, y, kw = args
    kw.setdefault("maxpts", 2000)
    _call(f"hopf_curves({params}, {x}, {y}, {kw})",
          lambda: codegen.hopf_curves("friction_lugre", params, x, y, **kw), limit=120)


@given(model_names.flatmap(lambda m: st.tuples(st.just(m), _params(m), ints)))
def fuzz_spectrum(args):
    model, params, k = args
    def check(roots):
        roots = np.asarray(roots)
        return None if np.all(np.isfinite(roots)) else "non-finite roots"
    _call(f"rightmost_roots({model}, {params}, {k})", lambda: codegen.rightmost_roots(model, params, k=k),
          check)
    _call(f"count_unstable({model}, {params})", lambda: codegen.count_unstable(model, params),
          lambda c: None if isinstance(c, (int, np.integer)) and c >= 0 else f"count {c!r}")
    _call(f"equilibrium({model}, {params})", lambda: codegen.equilibrium(model, params),
          lambda u: None if np.all(np.isfinite(u)) else "non-finite equilibrium")


@given(model_names.flatmap(lambda m: st.tuples(st.just(m), _params(m), st.sampled_from(PARAMS[m]), nums)))
def fuzz_criticality(args):
    model, params, vary, omega = args
    _call(f"mms_coefficients({model}, {params}, {vary}, {omega})",
          lambda: codegen.mms_coefficients(model, params, vary, omega))
    _call(f"lyapunov_coefficient({model}, {params}, {omega})",
          lambda: codegen.lyapunov_coefficient(model, params, omega))


@given(st.one_of(st.dictionaries(st.sampled_from(["v_b", "Kc", "zz"]), st.lists(nums, max_size=3),
                                 max_size=2),
                 st.lists(st.dictionaries(st.sampled_from(["v_b", "Kc"]), nums, max_size=2), max_size=3),
                 st.just(None), st.just(3)),
       st.fixed_dictionaries({}, optional={"workers": ints, "chunk": ints}))
def fuzz_sweep(points, kw):
    task = codegen.SimulationTask(model="friction_lugre", t_end=2.0, perturb={"x": 0.1}, window=1.0)
    _call(f"run_sweep({points}, {kw})", lambda: codegen.run_sweep(task, points, progress=False, **kw))


def _check_bifurcation(ds):
    ok = np.asarray(ds["status"]) == 0
    if np.any(~np.isfinite(np.asarray(ds["ptp_x"])[ok])):
        return "a point with status 0 and a non-finite amplitude"
    if np.any(np.asarray(ds["t_used"]) > ds.attrs["settings_t_max"] * (1 + 1e-9)):
        return "a point integrated past t_max"
    return None


@given(model_names.flatmap(lambda m: st.tuples(st.just(m), _params(m), st.sampled_from(PARAMS[m] + ("q",)),
                                              st.lists(nums, min_size=1, max_size=4))),
       st.fixed_dictionaries({}, optional={
           "direction": st.sampled_from(["both", "up", "down", "sideways"]), "t_settle": nums,
           "window": nums, "tol": nums, "amp_tol": nums, "dt_eval": nums, "rtol": nums,
           "segments": ints, "workers": ints, "parallel": st.booleans()}))
def fuzz_bifurcation(args, kw):
    model, params, vary, values = args
    kw = {"t_max": 30.0, "t_settle": 2.0, "window": 5.0, **kw, "progress": False}

    def run():
        ds = codegen.bifurcation_sweep(model, params, vary, values, **kw)
        ds.attrs["settings_t_max"] = kw["t_max"]
        return ds
    _call(f"bifurcation_sweep({model}, {params}, {vary}, {values}, {kw})", run, _check_bifurcation)


FUZZERS = [fuzz_integrate, fuzz_hopf_points, fuzz_hopf_curves, fuzz_spectrum, fuzz_criticality, fuzz_sweep,
           fuzz_bifurcation]


def main(examples: int, rng_seed: int) -> int:
    signal.signal(signal.SIGALRM, _alarm)
    import warnings
    warnings.simplefilter("ignore")
    for f in FUZZERS:
        n = max(5, examples // 4) if f in (fuzz_hopf_curves, fuzz_sweep, fuzz_bifurcation) else examples
        seed(rng_seed)(settings(max_examples=n, deadline=None, database=None, derandomize=False,
                                suppress_health_check=list(HealthCheck))(f))()
    print(json.dumps({"counts": dict(COUNTS), "problems": PROBLEMS[:50]}))
    return 0 if not PROBLEMS else 1


if __name__ == "__main__":
    sys.exit(main(int(sys.argv[1]) if len(sys.argv) > 1 else 100,
                  int(sys.argv[2]) if len(sys.argv) > 2 else 0))
