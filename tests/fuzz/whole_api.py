"""Every callable of ``codegen.__all__`` with every keyword argument, drawn from its signature.

Arguments come from the parameter's name and default (``STRATEGY_BY_NAME``, then the
default's type): sizes and counts near their bounds (0, 1, 2**31, 2**63, bools,
floats), numbers from ordinary to hostile (nan, inf, 1e308, -0.0), ranges with
``lo >= hi``, unknown parameter names, wrong types for objects.  Work-limiting
keywords not drawn get small values (``CHEAP``) so that a valid call stays short.

What a call may do (anything else is a problem, listed by the runner):

* return a result that passes :func:`check_result` (no NaN behind a success status,
  no count < 0, shapes that agree, fractions in [0, 1]);
* raise ``ValueError`` (bad input, naming the argument);
* refuse a count that is not certified (``codegen.CountNotCertified``, a ``RuntimeError`` saying why,
  :func:`codegen.count_unstable`), counted as ``refused``;
* run past the soft time budget: ``Budget`` (a ``BaseException``, raised by SIGALRM,
  so no ``except Exception`` in the library swallows it) cuts it and the call is
  counted as ``budget`` (long, not hung: the code answered the signal); a call that
  ignores the signal is killed by ``faulthandler`` at the hard limit (a hang).
"""

from __future__ import annotations

import inspect
import math
import tempfile

import numpy as np
from hypothesis import strategies as st

import codegen

MODELS = {"wright": 1, "linear_dde": 1, "delayed_duffing": 2, "friction_lugre": 3}
PARAMS = {m: codegen.get_model(m).param_names for m in MODELS}

#: result types, built by the library (fuzzing their constructors tests nothing of the API)
RESULT_TYPES = {"DDEResult", "DenseSolution", "LyapunovResult", "StabilityChart", "HopfCurve", "HopfPoint",
                "DangerChart", "DangerVerification", "FoldCurve", "Orbit", "OrbitBranch", "EquilibriumBranch",
                "BasinResult"}
#: not callables of the API
SKIP = {"models", "CountNotCertified"}   # the package itself; an exception class

nums = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.floats(-5, 5),
                 st.sampled_from([0.0, -0.0, 1e-300, 1e-20, 1e308, -1e308, 2.0**63, 1.0, 0.5, -1.0]))
# counts and sizes near the bounds of a C int / long, and the wrong types
sizes = st.one_of(st.sampled_from([-1, 0, 1, 2, 3, 4, 5, 8, 2**31 - 1, 2**31, 2**63 - 1, 2**63, 10**9]),
                  st.integers(-3, 12), st.booleans(), st.sampled_from([1.5, math.nan, 3.0]))
junk = st.sampled_from([None, 3, "x", (), [1.0], {"a": 1}, math.nan])
names = st.sampled_from(["v_b", "Kc", "T", "x", "a", "nope", "", "Kc "])


def _axis(model_params):
    return st.tuples(st.sampled_from(list(model_params) + ["nope"]), nums, nums)


def _params(model):
    return st.one_of(st.dictionaries(st.sampled_from(list(PARAMS[model]) + ["nope"]), nums, max_size=3),
                     st.just(None), junk)


#: work-limiting keywords, when not drawn: a valid call stays short
CHEAP = {"labels": 4, "intervals": 10, "max_points": 5, "fraction_rows": 4, "maxpts": 2000, "grid": 40,
         "max_steps": 20000, "t_end": 5.0, "t_max": 20.0, "t_settle": 2.0, "window": 2.0, "samples": 4,
         "n_vb": 3, "n_omega": 20, "lines": 3, "rounds": 1, "progress": False, "progress_leave": False,
         "blocks": 2, "verify": 0, "workers": 1, "parallel": False, "margin_rays": 2}


def strategy_for(name: str, default, model: str):
    """The strategy of one argument, by its name, then by its default's type."""
    by_name = {
        "model": st.just(model), "params": _params(model),
        "vary": st.sampled_from(list(PARAMS[model]) + ["nope"]), "param": names, "state": names,
        "name": names, "delay": names, "x": _axis(PARAMS[model]), "y": _axis(PARAMS[model]),
        "bounds": st.one_of(st.tuples(nums, nums), junk),
        "values": st.one_of(st.lists(nums, max_size=4), junk),
        "t_span": st.one_of(st.tuples(st.just(0.0), st.sampled_from([1.0, 5.0, 20.0])), st.tuples(nums, nums),
                            junk),
        "history": st.one_of(st.lists(nums, min_size=MODELS[model], max_size=MODELS[model]), st.just(None),
                             junk),
        "omega": st.one_of(nums, st.lists(nums, max_size=5), st.just(None)),
        "t_eval": st.one_of(st.lists(nums, max_size=5), st.just(None)),
        "atol": st.one_of(nums, st.just(None), st.lists(nums, max_size=4)),
        "method": st.sampled_from(["auto", "dopri5", "rodas4", "euler", ""]),
        "engine": st.sampled_from(["compiled", "python", "gpu"]),
        "direction": st.one_of(st.sampled_from([-1, 0, 1, 2, "both", "up", "down", "sideways", None]), sizes),
        "start": st.one_of(st.just("hopf"), junk), "friction": st.sampled_from(["lugre", "stribeck", "nope"]),
        "points": st.one_of(st.dictionaries(st.sampled_from(["v_b", "Kc", "zz"]), st.lists(nums, max_size=3),
                                            max_size=2), junk),
        "out": st.sampled_from([None, "TMPDIR", "TMPFILE"]), "scheduler": st.just(None),
        "perturb": st.one_of(st.dictionaries(st.sampled_from(["x", "v", "nope"]), nums, max_size=2), junk),
        "guess": st.one_of(st.lists(nums, max_size=4), st.just(None), junk),
        "at": st.one_of(st.lists(st.tuples(nums, nums), max_size=2), junk),
    }
    if name in by_name:
        return by_name[name]
    if isinstance(default, bool):
        return st.one_of(st.booleans(), junk)
    if isinstance(default, int):
        return st.one_of(sizes, st.just(default))
    if isinstance(default, float):
        return st.one_of(nums, st.just(default))
    if isinstance(default, str):
        return st.one_of(st.just(default), st.sampled_from(["", "nope"]), junk)
    if isinstance(default, tuple):
        return st.one_of(st.just(default), st.tuples(nums, nums), st.lists(nums, max_size=4), junk)
    return st.one_of(st.just(None), nums, sizes, junk)   # None default, or a required object


def public_callables() -> dict[str, object]:
    """Name -> callable of everything in ``codegen.__all__`` that takes arguments from a user."""
    out = {}
    for n in codegen.__all__:
        if n in SKIP or n in RESULT_TYPES:
            continue
        obj = getattr(codegen, n)
        if callable(obj):
            out[n] = obj
    return out


@st.composite
def api_call(draw, name: str):
    """``(args, kwargs)`` of one call of ``name``: a subset of the keywords drawn, the rest left or cheap."""
    fn = getattr(codegen, name)
    model = draw(st.sampled_from(sorted(MODELS)))
    args, kwargs = [], {}
    for p in inspect.signature(fn).parameters.values():
        if p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
            if draw(st.booleans()):
                kwargs["not_an_option"] = 1.0   # unknown options must be refused by name
            continue
        default = None if p.default is p.empty else p.default
        required = p.default is p.empty
        if required or draw(st.integers(0, 3)) == 0:
            value = draw(strategy_for(p.name, default, model))
        elif p.name in CHEAP:
            value = CHEAP[p.name]
        else:
            continue
        if p.kind == p.POSITIONAL_ONLY or (required and p.kind == p.POSITIONAL_OR_KEYWORD):
            args.append(value)
        else:
            kwargs[p.name] = value
    if kwargs.get("out") in ("TMPDIR", "TMPFILE"):   # an existing folder (refused), or a new file in one
        d = tempfile.mkdtemp(prefix="codegen-fuzz-out-")
        kwargs["out"] = d if kwargs["out"] == "TMPDIR" else f"{d}/result.nc"
    return args, kwargs


# -- what a result must satisfy ------------------------------------------------------------

def _finite(a) -> bool:
    a = np.asarray(a)
    return a.dtype == object or bool(np.all(np.isfinite(a)))


def check_result(name: str, out) -> str | None:
    """The contract of a returned value; a string says what is wrong (a silent wrong result)."""
    from codegen.simulate.result import STATUS

    if isinstance(out, codegen.DDEResult):
        if out.status not in STATUS:
            return f"status {out.status} unknown"
        if out.y.shape != (len(out.states), len(out.t)):
            return f"y shape {out.y.shape} for {len(out.t)} times"
        if out.success and not (_finite(out.y) and _finite(out.y_final)):
            return "success with non-finite values"
        if not out.success and not out.message:
            return "failure without a message"
        return None
    if isinstance(out, codegen.LyapunovResult):
        if out.status == 0 and not _finite(out.exponents):
            return "status 0 with non-finite exponents"
        return None
    if isinstance(out, codegen.StabilityChart):
        u = np.asarray(out.unstable)
        if u.shape != (len(out.gy), len(out.gx)):
            return f"labels of shape {u.shape} on a {len(out.gy)} x {len(out.gx)} grid"
        flagged = np.ones_like(u, dtype=bool) if out.unresolved is None else np.asarray(out.unresolved)
        if np.any(u < -1) or np.any((u == -1) & ~flagged):
            return "a negative count of unstable roots (-1, no count, only where flagged unresolved)"
        return None
    if isinstance(out, codegen.OrbitBranch):
        if out.status == "ok" and any(not (math.isfinite(p.orbit.period) and p.orbit.period > 0)
                                      for p in out.points if getattr(p, "orbit", None) is not None):
            return "status ok with a non-finite or non-positive period"
        if out.status != "ok" and not out.reason:
            return f"status {out.status} without a reason"
        return None
    if isinstance(out, codegen.DangerChart):
        fr = out.fractions or {}
        if any(not (0 <= v <= 1 + 1e-9) for v in fr.values()) or (fr and abs(sum(fr.values()) - 1) > 1e-6):
            return f"region fractions {fr}"
        return None
    if isinstance(out, list):
        for item in out:
            if isinstance(item, codegen.HopfPoint) and not (math.isfinite(item.value) and item.omega > 0):
                return f"a non-finite or non-positive Hopf point {item}"
            if isinstance(item, codegen.HopfCurve) and not (len(item.x) == len(item.y) == len(item.omega)):
                return "a Hopf curve whose x, y, omega differ in length"
        return None
    if name in ("equilibrium", "rightmost_roots", "lyapunov_coefficient"):
        return None if _finite(out if not isinstance(out, tuple) else out[0]) else f"non-finite {name}"
    if name == "count_unstable":
        return None if isinstance(out, (int, np.integer)) and out >= 0 else f"count {out!r}"
    return None
