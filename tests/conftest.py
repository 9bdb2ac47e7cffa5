"""Shared fixtures: model names, numeric evaluation of committed formulas."""

from __future__ import annotations

import functools
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from hypothesis import configuration as hypothesis_configuration
from hypothesis import settings

from codegen.build.pipeline import GENERATED
from codegen.emit.formulas import load_formula
from codegen.models import BUILTIN_MODELS, get_model

# with CODEGEN_NO_SKIP set (CI) every skip is a failure: the hooks live in a light module
from .no_skip import NO_SKIP, pytest_make_collect_report, pytest_runtest_makereport  # noqa: F401

# tests write only to temporary folders: no example database or cache in the source tree
hypothesis_configuration.set_hypothesis_home_dir(tempfile.mkdtemp(prefix="codegen-hypothesis-"))
settings.register_profile("codegen", database=None)
settings.load_profile("codegen")

REPO = Path(__file__).resolve().parent.parent
# peer models (JiTCDDE) are not library code: they live beside the benchmarks
sys.path.insert(0, str(REPO / "benchmarks"))
FRICTION_MODELS = [m for m in BUILTIN_MODELS if m.startswith("friction_")]


@functools.lru_cache(maxsize=None)
def formula(model: str, name: str) -> sp.Basic:
    return load_formula(GENERATED, model, name)


@functools.lru_cache(maxsize=None)
def numeric(model: str, name: str, extra: tuple = ()):
    """``fn(params_dict, *extra_values)`` evaluating a committed formula with NumPy."""
    m = get_model(model)
    expr = formula(model, name)
    args = list(m.param_symbols) + list(extra)
    fn = sp.lambdify(args, expr, modules="numpy")

    def call(values, *xs):
        return np.asarray(fn(*m.param_vector(values), *xs), dtype=complex if xs else float)
    return call


def random_params(model: str, rng: np.random.Generator) -> dict[str, float]:
    """Random valid parameters around P0 (every parameter perturbed by up to +-40 %)."""
    m = get_model(model)
    vals = m.defaults
    for k in vals:
        base = vals[k] if vals[k] != 0 else 0.3
        vals[k] = base * rng.uniform(0.6, 1.4)
    if "mu_s" in vals:
        vals["mu_s"] = vals["mu_k"] * rng.uniform(1.2, 2.0)
    return m.resolve(vals, scope="equilibrium")


@pytest.fixture(params=BUILTIN_MODELS)
def model_name(request) -> str:
    return request.param
