"""Model identity: the compiled kernels are checked against the model's content hash.

Before, kernels were found by model name alone: a user model named like a built-in ran
the built-in's kernels and reported success with the built-in's answer, and an edited
model ran its old kernels.
"""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys

import numpy as np
import pytest

import codegen
from codegen.build.extension import extension_for_model, load_extension
from codegen.model import DDEModel, Param, delayed_symbol, param_symbol, state_symbol
from codegen.models import BUILTIN_MODELS, get_model, model_hash, register_model
from codegen.models.identity import HASH_PARTS, hash_difference


def _fake_wright() -> DDEModel:
    y = state_symbol("y")
    return DDEModel("wright", states=["y"], params=[Param("a", 1.5), Param("T", 1.0)], delays=["T"],
                    rhs=[-param_symbol("a") * delayed_symbol("y", "T") + 0 * y + 1])


def test_every_builtin_carries_its_hash():
    ext = load_extension("_dde")
    for name in BUILTIN_MODELS:
        assert ext.info(name)["hash"] == model_hash(get_model(name)), name


def test_hash_follows_each_part():
    base = get_model("wright")
    h = model_hash(base)
    other = _fake_wright()
    assert hash_difference(h, model_hash(other)) == ["rhs"]
    extra = DDEModel("renamed", states=base.states, params=list(base.params) + [Param("b", 0.0)],
                     delays=base.delays, rhs=base.rhs)
    assert hash_difference(h, model_hash(extra)) == ["params"]
    # other defaults, same kernels: the driver always passes every parameter
    other_defaults = DDEModel("wright", states=base.states, params=[Param("a", 2.0), Param("T", 3.0)],
                              delays=base.delays, rhs=base.rhs)
    assert model_hash(other_defaults) == h
    assert codegen.integrate(other_defaults, {}, (0, 1), [0.1]).success
    # the name is not part of the equations: same equations, same hash
    same = DDEModel("other_name", states=base.states, params=base.params, delays=base.delays, rhs=base.rhs)
    assert model_hash(same) == h
    assert hash_difference("garbage", h) == list(HASH_PARTS)


def test_user_model_with_a_builtin_name_is_refused():
    """It used to run wright's kernels: y_final = -0.0832 with success=True."""
    with pytest.raises(ValueError, match=r"'wright'.*built-in.*rhs differ"):
        codegen.integrate(_fake_wright(), {}, (0, 5), [0.1])
    with pytest.raises(ValueError, match="rhs differ"):
        extension_for_model(_fake_wright())
    # the genuine model still runs
    r = codegen.integrate(get_model("wright"), {}, (0, 5), [0.1])
    assert r.success


def test_register_model_refuses_a_builtin_name():
    with pytest.raises(ValueError, match="taken by a built-in"):
        register_model("wright", _fake_wright)
    assert model_hash(get_model("wright")) != model_hash(_fake_wright())


USER_V1 = """
from codegen.model import DDEModel, Param, state_symbol, param_symbol, delayed_symbol
MODEL = DDEModel("user_lin", states=["y"], params=[Param("a", 1.0), Param("T", 1.0)], delays=["T"],
                 rhs=[-param_symbol("a") * delayed_symbol("y", "T")])
"""
USER_V2 = USER_V1.replace('-param_symbol("a") * delayed_symbol("y", "T")',
                          '-param_symbol("a") * state_symbol("y")')

SCRIPT = r"""
import json, math, sys
import codegen
from codegen.models import load_user_model
from codegen.build.extension import extension_for_model
path = sys.argv[1]
out = {}
r1 = codegen.integrate(path, {"a": 1.0}, (0, 1), [1.0])          # builds on first use
out["v1"] = float(r1.y_final[0])
v1 = load_user_model(path)
r_name = codegen.integrate("user_lin", {"a": 1.0}, (0, 1), [1.0])  # by name, once built
out["by_name"] = float(r_name.y_final[0])
open(path, "w").write(sys.argv[2])                                  # edit: y' = -a y
import os, time; os.utime(path, (time.time() + 5, time.time() + 5))
ns = {}
exec(sys.argv[2], ns)
v2_object = ns["MODEL"]                                             # the same equations, no file
try:
    extension_for_model(v2_object, rebuild=False)
    out["stale"] = "accepted"
except ValueError as e:
    out["stale"] = str(e)
r2 = codegen.integrate(path, {"a": 1.0}, (0, 1), [1.0])          # rebuilt: the file changed
out["v2"] = float(r2.y_final[0])
print(json.dumps(out))
"""


def test_user_file_is_built_on_first_use_and_rebuilt_when_edited(tmp_path):
    src = tmp_path / "user_lin.py"
    src.write_text(USER_V1)
    env = dict(os.environ, CODEGEN_LIB_DIR=str(tmp_path / "lib"))
    # ``hopf --model FILE.py`` builds on first use: y' = -a y(t-1) has its Hopf point at a = pi/2
    h = subprocess.run([sys.executable, "-m", "codegen", "hopf", "--model", str(src), "--vary", "a",
                        "--range", "0.5", "3", "--json"], cwd=tmp_path, env=env, capture_output=True,
                       text=True, timeout=300)
    assert h.returncode == 0, h.stderr[-2000:]
    found = json.loads(h.stdout)
    assert found["model"] == "user_lin" and len(found["hopf_points"]) == 1
    assert found["hopf_points"][0]["value"] == pytest.approx(math.pi / 2, rel=1e-8)
    run = subprocess.run([sys.executable, "-c", SCRIPT, str(src), USER_V2], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-3000:]
    out = json.loads(run.stdout.strip().splitlines()[-1])
    # y' = -y(t-1), y = 1 for t <= 0: on [0, 1] y = 1 - t, so y(1) = 0 (rtol 1e-6)
    assert abs(out["v1"]) < 1e-6 and abs(out["by_name"]) < 1e-6
    assert "user_lin" in out["stale"] and "rhs differ" in out["stale"]
    # y' = -y: y(1) = e^-1, to the integration tolerance
    assert out["v2"] == pytest.approx(math.exp(-1), rel=1e-5)
    # the command line takes the file and the name alike, reusing the build
    for model in (str(src), "user_lin"):
        h = subprocess.run([sys.executable, "-m", "codegen", "simulate", "--model", model, "--t-end", "1",
                            "--perturb", "y=1", "--json"], cwd=tmp_path, env=env, capture_output=True,
                           text=True, timeout=120)
        assert h.returncode == 0, h.stderr[-2000:]
        assert json.loads(h.stdout)["final_state"]["y"] == pytest.approx(math.exp(-1), rel=1e-5)


@pytest.mark.parametrize("text, match, build_too", [
    ("MODEL = (\n", r"user_bad\.py:1: syntax error", True),
    ("x = 1\n", "must define MODEL", False),
    ("import math\n\n\nMODEL = 1 / 0\n", r"user_bad\.py:4: the model file raised ZeroDivisionError", False),
    (USER_V1.replace('"user_lin"', '"wright"'), r"'wright' has the name of a built-in model", True),
])
def test_model_file_errors_are_clear(tmp_path, text, match, build_too):
    src = tmp_path / "user_bad.py"
    src.write_text(text)
    cmds = [["simulate", "--model", str(src)]] + ([["build", "--model", str(src)]] if build_too else [])
    for cmd in cmds:
        r = subprocess.run([sys.executable, "-m", "codegen", *cmd], cwd=tmp_path, capture_output=True,
                           text=True, env=dict(os.environ, CODEGEN_LIB_DIR=str(tmp_path / "lib")))
        assert r.returncode == 2, (cmd, r.stderr)
        assert "Traceback" not in r.stderr
        assert "error:" in r.stderr
        assert re.search(match, r.stderr), r.stderr
    assert not (tmp_path / "lib").exists() or not list((tmp_path / "lib").glob("_dde_*"))


def test_unknown_model_name_lists_the_choices():
    with pytest.raises(ValueError, match="unknown model 'nope'.*friction_lugre"):
        codegen.integrate("nope", {}, (0, 1), np.zeros(1))
