"""The extension's entry points under fuzzing, the pure-C core tests, builds of user models."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from codegen.build.compile import BuildError, compile_extension
from codegen.build.extension import load_extension

from .conftest import REPO

EXT = load_extension("_dde")
MODELS = list(EXT.models())

floats = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=64),
                   st.sampled_from([0.0, -0.0, 1e-300, -1e300, 1e300]))
arrays = st.one_of(
    st.lists(floats, min_size=0, max_size=6).map(lambda v: np.asarray(v, dtype=float)),
    st.lists(st.integers(-3, 3), max_size=4).map(lambda v: np.asarray(v, dtype=np.int64)),
    st.just(None), st.just("text"), st.just(b"\x00" * 16),
)
hist = st.one_of(
    st.tuples(st.just("constant"), arrays),
    st.tuples(st.just("samples"), arrays, arrays, st.one_of(arrays, st.none())),
    st.tuples(st.just("callback"), st.sampled_from([lambda t: [1.0], lambda t: [np.nan] * 3,
                                                    lambda t: 1 / 0, lambda t: "x"])),
    st.tuples(st.sampled_from(["", "bogus"]), arrays),
    st.just(()),
)


def _vec(model: str, rng_vals: list[float]) -> np.ndarray:
    n = EXT.info(model)["np"]
    return np.asarray((rng_vals * n)[:n] if rng_vals else [1.0] * n, dtype=float)


@settings(max_examples=2500, deadline=None, suppress_health_check=list(HealthCheck))
@given(model=st.sampled_from(MODELS + ["nope"]), pv=st.lists(floats, max_size=4),
       t0=floats, t1=floats, h=hist, rtol=floats, atol=arrays, fs=floats, ms=floats,
       steps=st.integers(-5, 200), method=st.sampled_from(["dopri5", "rodas4", "x"]),
       dense=st.integers(0, 1), disc=st.integers(-3, 70), teval=arrays)
def test_solve_never_crashes(model, pv, t0, t1, h, rtol, atol, fs, ms, steps, method, dense, disc, teval):
    """Random, mostly invalid calls: a result dict or a Python exception, never a crash."""
    p = _vec(model, pv) if model in MODELS else np.ones(3)
    try:
        r = EXT.solve(model, p, t0, t1, h, rtol, atol, fs, ms, steps, method, dense, disc, teval)
    except (ValueError, TypeError, MemoryError, OverflowError):
        return
    assert isinstance(r["status"], int) and isinstance(r["message"], str)
    t = np.frombuffer(r["t"], dtype=float)
    assert np.all(np.isfinite(t))


@settings(max_examples=1000, deadline=None, suppress_health_check=list(HealthCheck))
@given(model=st.sampled_from(MODELS + ["nope"]), role=st.sampled_from(["rhs", "jac_u", "jac_ud", "?"]),
       t=floats, u=arrays, ud=arrays, p=arrays)
def test_kernel_entry_never_crashes(model, role, t, u, ud, p):
    try:
        out = EXT.kernel(model, role, t, u, ud, p)
    except (ValueError, TypeError, RuntimeError, OverflowError):
        return
    assert isinstance(out, bytes)


def test_info_and_methods():
    info = EXT.info("friction_lugre")
    assert info["states"] == ("x", "v", "z") and info["n"] == 3 and info["nd"] == 1
    assert info["params"][info["delay_index"][0]] == "T"
    assert EXT.methods() == {"dopri5": 5, "rodas4": 4}
    with pytest.raises(ValueError, match="not compiled"):
        EXT.info("nope")


@pytest.fixture(scope="module")
def c_core_program(tmp_path_factory):
    """The core's C test program (tests/c/test_dde_core.c), built without Python headers."""
    if shutil.which("gcc") is None:
        pytest.skip("needs gcc")
    exe = tmp_path_factory.mktemp("c_core") / "test_dde_core"
    srcs = [str(REPO / "csrc" / f) for f in
            ("dde_solver.c", "dde_history.c", "dde_linalg.c", "dde_dopri5.c", "dde_rodas.c",
             "dde_char.c", "dde_hopf.c", "dde_chart.c", "dde_dense.c",
             "dde_tangent.c", "dde_settle.c")]
    # the test models leave the optional trailing kernels of dde_model unset (zero)
    flags = ["-O2", "-g", "-std=c99", "-Wall", "-Wextra", "-Werror", "-Wno-missing-field-initializers"]
    subprocess.run(["gcc", *flags, f"-I{REPO / 'csrc'}", *srcs,
                    str(REPO / "tests" / "c" / "test_dde_core.c"), "-lm", "-o", str(exe)], check=True)
    return exe


def test_c_core_test_program(c_core_program):
    """The core is testable from C alone (no Python headers): tests/c/test_dde_core.c."""
    r = subprocess.run([str(c_core_program)], capture_output=True, text=True,
                       env=dict(os.environ, DDE_TEST_QUICK="1"))
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]
    assert "FAIL" not in r.stdout


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="needs valgrind")
def test_c_core_reads_no_uninitialised_memory(c_core_program):
    """Under valgrind: no invalid or uninitialised read, no leak (found: the delayed states
    passed to the kernels with the delay gate closed were never written)."""
    r = subprocess.run(["valgrind", "-q", "--error-exitcode=9", "--leak-check=full",
                        "--errors-for-leak-kinds=definite", str(c_core_program)],
                       # every check, shorter runs where their length only repeats the same steps
                       capture_output=True, text=True, env=dict(os.environ, DDE_TEST_QUICK="2"))
    assert r.returncode == 0, r.stderr[-3000:]
    assert "FAIL" not in r.stdout


USER_MODEL = '''
from codegen.model import DDEModel, Param, state_symbol, param_symbol, delayed_symbol
x, v = state_symbol("x"), state_symbol("v")
MODEL = DDEModel("user_vdp", states=["x", "v"],
                 params=[Param("eps", 0.5), Param("k", 0.2), Param("T", 1.0)], delays=["T"],
                 rhs=[v, param_symbol("eps") * (1 - x**2) * v - x
                      + param_symbol("k") * delayed_symbol("x", "T")])
'''


def test_user_model_builds_into_its_own_extension(tmp_path):
    """`build --model FILE` compiles a separate extension; integrate() finds it by the model's name."""
    src = tmp_path / "my_model.py"
    src.write_text(USER_MODEL)
    env = dict(os.environ, CODEGEN_LIB_DIR=str(tmp_path / "lib"))
    gen = tmp_path / "gen"
    b = subprocess.run([sys.executable, "-m", "codegen", "build", "--model", str(src), "--out", str(gen),
                        "--build-dir", str(tmp_path / "cmake")], cwd=tmp_path, env=env,
                       capture_output=True, text=True)
    assert b.returncode == 0, b.stderr
    assert (gen / "user_vdp" / "formulas" / "char_function.tex").is_file()
    assert list((tmp_path / "lib").glob("_dde_user_vdp*"))
    code = ("import importlib.util, json, sys; import codegen;"
            f"spec = importlib.util.spec_from_file_location('m', {str(src)!r});"
            "mod = importlib.util.module_from_spec(spec); spec.loader.exec_module(mod);"
            "r = codegen.integrate(mod.MODEL, {'eps': 1.0}, (0, 50), [0.1, 0.0]);"
            "print(json.dumps([r.status, r.method, float(abs(r.y[0]).max())]))")
    run = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    status, method, amp = json.loads(run.stdout)
    assert status == 0 and method == "dopri5"
    assert 1.5 < amp < 3.0  # the van der Pol-like limit cycle (amplitude ~2) is reached


def test_failing_compile_is_loud(tmp_path, monkeypatch):
    gen = tmp_path / "gen"
    (gen / "broken").mkdir(parents=True)
    (gen / "registry.c").write_text("this is not C;\n")
    (gen / "broken" / "broken_model.c").write_text("int x(\n")
    (gen / "broken" / "broken_casadi.c").write_text("\n")
    monkeypatch.setenv("CODEGEN_LIB_DIR", str(tmp_path / "lib"))
    with pytest.raises(BuildError) as exc:
        compile_extension(gen, "_dde_broken", build_root=tmp_path / "build")
    assert "error" in str(exc.value).lower()
    assert "registry.c" in str(exc.value) or "broken_model.c" in str(exc.value)


def test_simulate_cli_json(tmp_path):
    out = tmp_path / "traj.csv"
    fig = tmp_path / "fig.png"
    r = subprocess.run([sys.executable, "-m", "codegen", "simulate", "--set", "v_b=0.76", "--set", "Kc=0",
                        "--perturb", "x=1", "--t-end", "300", "--json", "--out", str(out),
                        "--plot", str(fig)],
                       cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["status"] == 0 and s["nsteps"] > 100 and s["method"] == "rodas4"
    assert set(s["final_state"]) == {"x", "v", "z"}
    # stick-slip: the velocity reaches the belt velocity, so its peak-to-peak exceeds v_b
    assert s["late_peak_to_peak"]["x"] > 1.0 and s["late_peak_to_peak"]["v"] > 0.76
    assert out.read_text().splitlines()[4] == "t,x,v,z"     # after the four '#' lines
    assert fig.stat().st_size > 1000


@pytest.mark.parametrize("args, match", [
    (["--set", "v_b=abc"], "--set v_b must be a number"),
    (["--set", "vb=1"], "unknown parameter 'vb'"),
    (["--perturb", "q=1"], "unknown state 'q'"),
    (["--set", "v_b=-1"], "v_b must be > 0"),
    (["--t-end", "-5"], "--t-end must be > 0"),
])
def test_simulate_cli_bad_input(args, match, tmp_path):
    r = subprocess.run([sys.executable, "-m", "codegen", "simulate", *args], cwd=tmp_path,
                       capture_output=True, text=True)
    assert r.returncode == 2
    assert match in r.stderr and "Traceback" not in r.stderr


@settings(max_examples=1500, deadline=None, suppress_health_check=list(HealthCheck))
@given(model=st.sampled_from(MODELS + ["nope"]), pv=st.lists(floats, max_size=4), w=floats, w2=floats,
       i1=st.integers(-2, 14), i2=st.integers(-2, 14), box=st.tuples(floats, floats, floats, floats),
       steps=st.tuples(floats, floats, floats), tol=floats, maxit=st.integers(-2, 40),
       maxpts=st.integers(-5, 300), order=st.integers(0, 4), q=arrays, u=arrays,
       which=st.integers(0, 5))
def test_stability_entry_points_never_crash(model, pv, w, w2, i1, i2, box, steps, tol, maxit, maxpts,
                                            order, q, u, which):
    """char_eval, char_coef, hopf_newton, hopf_continue, mms and dkernel on random input."""
    p = _vec(model, pv) if model in MODELS else np.ones(3)
    calls = [
        lambda: EXT.char_eval(model, p, complex(w, w2), bool(i1 % 2)),
        lambda: EXT.char_coef(model, p),
        lambda: EXT.hopf_newton(model, p, i1, w, tol, maxit),
        lambda: EXT.hopf_continue(model, p, i1, i2, box, w, 1 if i2 % 2 else -1, steps, tol, maxit, maxpts),
        lambda: EXT.mms(model, p, w),
        lambda: EXT.dkernel(model, order, u, u, p, q),
    ]
    try:
        calls[which]()
    except (ValueError, TypeError, RuntimeError, OverflowError, MemoryError):
        pass


@settings(max_examples=200, deadline=None, suppress_health_check=list(HealthCheck))
@given(scale=st.lists(st.floats(0.2, 3.0), min_size=11, max_size=11), w=st.floats(1e-3, 20),
       h=st.floats(1e-4, 0.5), maxpts=st.integers(2, 400))
def test_continuation_on_structurally_valid_random_input(scale, w, h, maxpts):
    """Valid box and options, random parameters and frequency (mostly not a Hopf point):
    the continuation returns a status and what it traced, never crashes."""
    p = np.asarray(EXT.info("friction_lugre")["defaults"], dtype=float) * np.asarray(scale)
    r = EXT.hopf_continue("friction_lugre", p, 9, 10, (0.0, 3.0, 0.05, 10.0), w, 1,
                          (h, 1e-7, max(h, 0.03)), 1e-12, 8, maxpts)
    assert isinstance(r["status"], int) and isinstance(r["message"], str)
    n = len(np.frombuffer(r["x"]))
    assert 0 <= n <= maxpts


def test_build_folder_per_user_and_overridable(tmp_path, monkeypatch):
    """$CODEGEN_BUILD_DIR, else $XDG_CACHE_HOME/codegen/<python>-<install> (a relative XDG value is
    ignored, as the XDG spec says), else ~/.cache/codegen/...; never inside the package."""
    from codegen.outputs import LIB_DIR, build_dir, lib_dirs

    monkeypatch.delenv("CODEGEN_LIB_DIR", raising=False)
    monkeypatch.setenv("CODEGEN_BUILD_DIR", str(tmp_path / "mine"))
    assert build_dir() == tmp_path / "mine"
    assert lib_dirs() == [tmp_path / "mine", LIB_DIR]          # earlier builds in codegen/_lib still found
    monkeypatch.delenv("CODEGEN_BUILD_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert build_dir().parent == tmp_path / "xdg" / "codegen"
    assert build_dir().name.startswith(sys.implementation.cache_tag)
    monkeypatch.setenv("XDG_CACHE_HOME", "relative/cache")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert build_dir().parent == tmp_path / "home" / ".cache" / "codegen"
    assert not build_dir().is_relative_to(LIB_DIR.parent)
    monkeypatch.setenv("CODEGEN_LIB_DIR", str(tmp_path / "lib"))
    assert lib_dirs()[0] == tmp_path / "lib"


def test_compile_names_what_changed(tmp_path):
    """The line a compile prints says why: a new module, or the inputs that changed since its stamp."""
    from codegen.build.compile import _file_digests, _why

    gen = tmp_path / "gen"
    (gen / "m").mkdir(parents=True)
    (gen / "registry.c").write_text("int r;\n")
    (gen / "m" / "m_model.c").write_text("int a;\n")
    target, stamp = tmp_path / "_dde_m.so", tmp_path / "_dde_m.hash"
    assert _why(target, stamp, gen, force=False) == "new module"
    target.write_bytes(b"")
    stamp.write_text("digest\n" + "".join(f"{h} {k}\n" for k, h in _file_digests(gen).items()))
    (gen / "m" / "m_model.c").write_text("int b;\n")
    assert _why(target, stamp, gen, force=False) == "changed m/m_model.c"
    assert _why(target, stamp, gen, force=True) == "forced"


def _stamp_like_a_build(tmp_path, edit=None):
    """A module file and its hash stamp as a compile writes them (one digest per input)."""
    import hashlib

    from codegen.build.compile import source_root
    src = source_root()
    files = {f"csrc/{f.name}": f for f in sorted((src / "csrc").glob("*.[ch]"))}
    files["CMakeLists.txt"] = src / "CMakeLists.txt"
    lines = ["0" * 64] + [f"{hashlib.sha256(f.read_bytes()).hexdigest()[:16]} {k}" for k, f in files.items()]
    if edit is not None:
        lines = [("0123456789abcdef " + edit) if ln.endswith(" " + edit) else ln for ln in lines]
    (tmp_path / "_dde_fake.hash").write_text("\n".join(lines) + "\n")
    mod = tmp_path / "_dde_fake.cpython-311-x86_64-linux-gnu.so"
    mod.write_bytes(b"")
    return mod


def test_a_user_module_built_from_other_c_sources_is_stale(tmp_path):
    """A user module in the per-user folder outlives package upgrades: the C core it was built
    from is compared file by file with the one the package carries."""
    import types

    from codegen.build.compile import core_changes
    from codegen.build.extension import _core_stale
    assert core_changes(_stamp_like_a_build(tmp_path)) == []
    mod = _stamp_like_a_build(tmp_path, edit="csrc/dde_chart.c")
    assert core_changes(mod) == ["csrc/dde_chart.c"]
    why = _core_stale(types.SimpleNamespace(__file__=str(mod)))
    assert why is not None and "csrc/dde_chart.c" in why
    # a stamp without a file list (an older build) has nothing to compare with
    (tmp_path / "_dde_fake.hash").write_text("0" * 64 + "\n")
    assert core_changes(mod) == []
