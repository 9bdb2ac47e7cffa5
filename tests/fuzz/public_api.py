"""Hypothesis over the public API, run as a separate process by ``tests/test_fuzz.py``.

Every call must either return a sane result or raise ValueError (bad input, the
argument named); a crash kills this process (the parent sees the signal), a hang
is cut by SIGALRM (the C loops poll for signals, so the alarm's exception
surfaces), anything else is counted.  Prints one JSON line of counts.

Two parts: targeted fuzzers (``fuzz_integrate`` ...: hand-written strategies and
checks), and ``fuzz_whole_api``: every callable of ``codegen.__all__`` with every
keyword argument, drawn from the signature (``tests/fuzz/whole_api.py``, which
also defines the checks of a silent wrong result).  A call of the whole-API part
that runs past the soft budget (``--budget``) is cut and counted as ``budget``;
one that ignores the signal is killed by ``faulthandler`` (a hang).

Usage::

    python -m tests.fuzz.public_api EXAMPLES_PER_FUNCTION [SEED]     # the CI-size run
    python -m tests.fuzz.public_api --calls 100000 [--seed S] [--budget 5] [--minutes 20]

The second (by hand) runs the whole-API part in child processes of 1000 calls each
until ``--calls`` or ``--minutes`` is reached, restarts after a child that crashed
or hung (the call it was in is reported), and prints the counts: calls, returned,
errors by type, budget cuts, crashes, hangs, wrong results.
"""

from __future__ import annotations

import argparse
import faulthandler
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections import Counter

import numpy as np
from hypothesis import HealthCheck, given, seed, settings
from hypothesis import configuration as hconf
from hypothesis import strategies as st

import codegen
from codegen.simulate.result import STATUS

from . import whole_api

hconf.set_hypothesis_home_dir(tempfile.mkdtemp(prefix="codegen-fuzz-"))

COUNTS: Counter = Counter()
PROBLEMS: list[str] = []
MODELS = {"wright": 1, "linear_dde": 1, "delayed_duffing": 2, "friction_lugre": 3, "friction_stribeck": 2}
PARAMS = {m: codegen.get_model(m).param_names for m in MODELS}
SOFT_BUDGET = [2]            # seconds per whole-API call (the CI-size run); --budget sets it
CURRENT = os.environ.get("CODEGEN_FUZZ_CURRENT")   # file naming the call in progress (by-hand mode)
CALLED: Counter = Counter()  # whole-API calls per public name


class Hang(BaseException):
    """Raised by SIGALRM: the call ran past its time limit (a BaseException: never swallowed)."""


def _alarm(signum, frame):
    raise Hang()


def _call(what: str, fn, check=None, limit: int = 60, soft: bool = False):
    COUNTS["calls"] += 1
    if CURRENT:
        with open(CURRENT, "w") as f:
            f.write(what[:2000])
    # the hard limit: a call that ignores SIGALRM (a C loop that does not poll) ends the process
    faulthandler.dump_traceback_later(limit + 30, exit=True)
    signal.alarm(limit)
    try:
        out = fn()
    except ValueError:
        COUNTS["value_error"] += 1
        return
    except Hang:
        if soft:
            COUNTS["budget"] += 1      # long but answered the signal: not a problem
        else:
            COUNTS["hangs"] += 1
            PROBLEMS.append(f"hang: {what}")
        return
    except Exception as e:  # noqa: BLE001 - anything else is a finding
        if isinstance(e, codegen.CountNotCertified):
            COUNTS["refused"] += 1     # count_unstable's documented refusal: no number given as if true
            return
        COUNTS["other_exceptions"] += 1
        COUNTS[f"error:{type(e).__name__}"] += 1
        PROBLEMS.append(f"{what}: {type(e).__name__}: {e}")
        return
    finally:
        signal.alarm(0)
        faulthandler.cancel_dump_traceback_later()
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


WHOLE_API = sorted(whole_api.public_callables())


def whole_api_fuzzer(name: str):
    """A Hypothesis test calling ``codegen.<name>`` with arguments drawn from its signature."""
    fn = getattr(codegen, name)

    @given(whole_api.api_call(name))
    def fuzz(call):
        args, kwargs = call
        CALLED[name] += 1
        _call(f"{name}(*{args!r:.600}, **{kwargs!r:.900})", lambda: fn(*args, **kwargs),
              lambda out: whole_api.check_result(name, out), limit=SOFT_BUDGET[0], soft=True)
    return fuzz


def fuzz_whole_api(per_name: int, rng_seed: int) -> None:
    for name in WHOLE_API:
        _run(whole_api_fuzzer(name), per_name, rng_seed)


FUZZERS = [fuzz_integrate, fuzz_hopf_points, fuzz_hopf_curves, fuzz_spectrum, fuzz_criticality, fuzz_sweep,
           fuzz_bifurcation]


def _run(f, n: int, rng_seed: int) -> None:
    seed(rng_seed)(settings(max_examples=n, deadline=None, database=None, derandomize=False,
                            suppress_health_check=list(HealthCheck))(f))()


def _setup() -> None:
    signal.signal(signal.SIGALRM, _alarm)
    import warnings
    warnings.simplefilter("ignore")


def main(examples: int, rng_seed: int) -> int:
    """The CI-size run: each targeted fuzzer, then every public callable ``examples // 8`` times."""
    _setup()
    for f in FUZZERS:
        n = max(5, examples // 4) if f in (fuzz_hopf_curves, fuzz_sweep, fuzz_bifurcation) else examples
        _run(f, n, rng_seed)
    fuzz_whole_api(max(2, examples // 8), rng_seed)
    print(json.dumps({"counts": dict(COUNTS), "called": dict(CALLED), "api": WHOLE_API,
                      "problems": PROBLEMS[:50]}))
    return 0 if not PROBLEMS else 1


def child(calls: int, rng_seed: int) -> int:
    """One chunk of the by-hand run: the whole-API part only."""
    _setup()
    fuzz_whole_api(max(1, calls // len(WHOLE_API)), rng_seed)
    print(json.dumps({"counts": dict(COUNTS), "called": dict(CALLED), "problems": PROBLEMS[:200]}))
    return 0


def by_hand(calls: int, rng_seed: int, budget: float, minutes: float, chunk: int = 1000) -> int:
    """Chunks in child processes until ``calls`` or ``minutes``; a crash or hang counted, then restarted."""
    total: Counter = Counter()
    called: Counter = Counter()
    problems: list[str] = []
    t_end = time.monotonic() + 60 * minutes
    k = 0
    cur = tempfile.NamedTemporaryFile(prefix="codegen-fuzz-current-", delete=False).name
    env = dict(os.environ, CODEGEN_FUZZ_CURRENT=cur)
    while total["calls"] < calls and time.monotonic() < t_end:
        n = min(chunk, calls - total["calls"])
        r = subprocess.run([sys.executable, "-m", "tests.fuzz.public_api", "--child", "--calls", str(n),
                            "--seed", str(rng_seed + k), "--budget", str(budget)], env=env,
                           capture_output=True, text=True)
        k += 1
        last = r.stdout.strip().splitlines()[-1] if r.stdout.strip() else ""
        if r.returncode == 0 and last.startswith("{"):
            rep = json.loads(last)
            total.update(rep["counts"])
            called.update(rep["called"])
            problems += rep["problems"]
            continue
        what = open(cur).read() if os.path.exists(cur) else "?"
        kind = "hangs" if "Timeout (" in r.stderr else "crashes"
        total[kind] += 1
        total["calls"] += 1          # the chunk's earlier counts are lost with the process; this call counts
        problems.append(f"{kind[:-1]} (exit {r.returncode}): {what}\n{r.stderr[-1500:]}")
    report = {"counts": dict(total), "called": dict(called), "chunks": k,
              "problems_total": len(problems), "problems": problems[:100]}
    print(json.dumps(report, indent=1))
    return 0 if not problems else 1


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1].startswith("--"):
        ap = argparse.ArgumentParser(prog="python -m tests.fuzz.public_api")
        ap.add_argument("--calls", type=int, default=100_000)
        ap.add_argument("--seed", type=int, default=0)
        ap.add_argument("--budget", type=float, default=5.0, help="seconds per call before it is cut")
        ap.add_argument("--minutes", type=float, default=20.0)
        ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
        a = ap.parse_args()
        SOFT_BUDGET[0] = max(1, int(math.ceil(a.budget)))
        sys.exit(child(a.calls, a.seed) if a.child else by_hand(a.calls, a.seed, a.budget, a.minutes))
    sys.exit(main(int(sys.argv[1]) if len(sys.argv) > 1 else 100,
                  int(sys.argv[2]) if len(sys.argv) > 2 else 0))
