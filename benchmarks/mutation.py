"""Mutation testing of the parts where a wrong sign or coefficient is silent.

``python benchmarks/mutation.py`` copies the working tree into a temporary
folder, then for each mutant

1. applies it to one file of the copy (a seeded AST mutant of a Python module:
   an operator swapped, a sign flipped, a constant changed by 3 %, a comparison
   turned; or a hand-made mutant of the model equations or of the C glue),
2. rebuilds the copy (``python -m codegen build``: derive, emit, compile) when
   the file is a build-time input, so the mutant reaches ``generated/`` and the
   compiled kernels exactly as a developer's edit would (the tests comparing
   ``generated/`` with a fresh derivation then agree with the mutant: they
   cannot kill it, the references must),
3. runs the tests that concern that file, stopping at the first failure, with
   a timeout,

and reports the kill rate per module and the surviving mutants.  A mutant whose
build fails is counted as *stillborn* and left out of the rate; a timeout
counts as killed.  It runs outside the normal test run and takes ~30-40 min
on two cores (``--per-module`` and ``--only`` make it shorter).

Options: ``--seed``, ``--per-module N`` (AST mutants per module), ``--only
MODULE`` (repeatable), ``--list`` (print the mutants and exit), ``--timeout``,
``--ids ID...`` (run only these mutants), ``--json FILE`` (write the results).
"""

from __future__ import annotations

import argparse
import ast
import json
import os
import random
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent

# the tests that must kill a mutant of each kind of file, fastest and sharpest first; a "-k"
# entry deselects slow cases that check the same code again (lugre_vdamp's huge crossing
# polynomial in test_linear, the CLI and fuzzing runs)
MODEL_TESTS = ["tests/test_models.py", "tests/test_peers.py",
               "tests/test_criticality.py::test_mms_beta_equals_normal_form_c1"]
LINEAR_TESTS = ["tests/test_peers.py", "tests/test_linear.py", "tests/test_stability.py",
                "-k", "not lugre_vdamp and not cli"]
MMS_TESTS = ["tests/test_criticality.py::test_mms_beta_equals_normal_form_c1",
             "tests/test_criticality.py::test_alpha_is_the_crossing_direction",
             "tests/test_criticality.py::test_wright_published_amplitude",
             "tests/test_criticality.py::test_paper_criticality_findings"]
GLUE_TESTS = ["tests/test_peers.py", "tests/test_criticality.py::test_mms_beta_equals_normal_form_c1",
              "tests/test_criticality.py::test_alpha_is_the_crossing_direction", "tests/test_stability.py",
              "-k", "not cli"]

# module -> (functions whose bodies are mutated (None: every function), tests, rebuild?)
TARGETS: dict[str, tuple[tuple[str, ...] | None, list[str], bool]] = {
    "codegen/models/friction.py": (None, MODEL_TESTS, True),
    "codegen/models/oscillator.py": (("friction_oscillator",), MODEL_TESTS, True),
    "codegen/derive/linear.py": (("derive_equilibrium", "derive_linear", "_gain_delay", "_at_i_omega",
                                  "_mul", "_add", "_neg", "_equilibrium_subs", "char_function_exp"),
                                 LINEAR_TESTS, True),
    "codegen/derive/mms.py": (("derive_mms",), MMS_TESTS, True),
    "codegen/emit/mms_emit.py": (None, MMS_TESTS, True),
}

# hand-made mutants: (file, text, replacement, why); applied through the build
HAND: list[tuple[str, str, str, str]] = [
    ("codegen/models/friction.py", '* dzz + _p("sigma2") * v_r',
     '* dzz + _p("sigma2") * param_symbol("v_b", positive=True)',
     "viscous term on the belt speed instead of the relative speed"),
    ("codegen/models/friction.py", '_p("sigma1") * sp.exp(-((v / _p("v_d")) ** 2))',
     '_p("sigma1") * sp.exp(-((v / _p("v_d"))))', "micro-damping decay exponent 1 instead of 2"),
    ("codegen/models/friction.py", "sp.Abs(v_r) * zz", "v_r * zz", "|v_r| dropped in the bristle law"),
    ("codegen/models/friction.py", "sp.sign(v_r) * stribeck_curve(v_r)", "stribeck_curve(v_r)",
     "sign(v_r) dropped in the static law (differs only where v_r < 0)"),
    ("codegen/models/oscillator.py", 'p["Kc"] * (delayed_symbol("x", "T") - x)',
     'p["Kc"] * (x - delayed_symbol("x", "T"))', "sign of the delayed feedback"),
    ("codegen/models/oscillator.py", '-2 * p["xi"] * v', '-p["xi"] * v', "damping 2 xi -> xi"),
    ("csrc/dde_char.c", "dsum += (dv - s * v) * E;", "dsum += (dv + s * v) * E;", "sign in D'(lambda)"),
    ("csrc/dde_char.c", "dD_dp[m->delay_index[k]] += -lam * (double)mk * v * E;",
     "dD_dp[m->delay_index[k]] += lam * (double)mk * v * E;", "sign of dD/dT"),
    ("csrc/dde_py_mms.c", "Py_ssize_t nout = 2 * (Py_ssize_t)m->np + 2;",
     "Py_ssize_t nout = 2 * (Py_ssize_t)m->np;", "MMS output tuple cut short"),
    ("csrc/dde_py_mms.c", "dde_dkernel k = order == 2 ? m->d2 : m->d3;",
     "dde_dkernel k = order == 2 ? m->d3 : m->d2;", "d2 and d3 kernels swapped"),
]
HAND_TESTS = {"codegen/models/friction.py": MODEL_TESTS, "codegen/models/oscillator.py": MODEL_TESTS,
              "csrc/dde_char.c": GLUE_TESTS, "csrc/dde_py_mms.c": GLUE_TESTS}

# survivors shown to be equivalent: with them ``python -m codegen build --check`` finds
# generated/ byte-identical, so no test can tell them apart.  (file, line, text, replacement, why)
EQUIVALENT: list[tuple[str, int, str, str, str]] = [
    ("codegen/derive/linear.py", 264, "len(a) + len(b) - 1", "(len(a) + len(b) + 1)",
     "longer product lists: the extra zero coefficients are stripped by _clean"),
    ("codegen/derive/mms.py", 99, "0", "1",
     "skipping d1 == 1 instead of d1 == 0: a constant first derivative has no higher ones"),
    ("codegen/derive/mms.py", 133, "EX**2", "(EX * 2)",
     "in the Abar^2 h20bar term of x2: no Abar^2 term reaches the A^2 Abar E coefficient"),
]

_SWAP = {ast.Add: ast.Sub, ast.Sub: ast.Add, ast.Mult: ast.Div, ast.Div: ast.Mult, ast.Pow: ast.Mult,
         ast.FloorDiv: ast.Mult}
_SKIP_KEYWORDS = {"equilibrium_guess", "description", "doc"}
_CMP = {ast.Lt: ast.LtE, ast.LtE: ast.Lt, ast.Gt: ast.GtE, ast.GtE: ast.Gt, ast.Eq: ast.NotEq,
        ast.NotEq: ast.Eq}


@dataclass
class Mutant:
    """One change of one file: replace ``text`` at character ``start`` by ``new``."""

    id: str
    file: str
    start: int
    text: str
    new: str
    what: str
    line: int
    tests: list[str]
    rebuild: bool
    outcome: str = ""
    seconds: float = 0.0
    detail: str = ""


def _offsets(src: str) -> list[int]:
    offs, n = [0], 0
    for line in src.splitlines(keepends=True):
        n += len(line)
        offs.append(n)
    return offs


def _segment(src: str, offs: list[int], node: ast.AST) -> tuple[int, str]:
    start = offs[node.lineno - 1] + len(src.splitlines(keepends=True)[node.lineno - 1]
                                        .encode()[:node.col_offset].decode())
    end = offs[node.end_lineno - 1] + len(src.splitlines(keepends=True)[node.end_lineno - 1]
                                          .encode()[:node.end_col_offset].decode())
    return start, src[start:end]


def _candidates(src: str, functions: tuple[str, ...] | None) -> list[tuple[ast.AST, str, str]]:
    """Every mutable node inside the chosen functions: (node, replacement source, description)."""
    tree = ast.parse(src)
    roots = [n for n in ast.walk(tree) if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef)
             and (functions is None or n.name in functions)]
    if functions is None:
        roots += [n for n in ast.walk(tree) if isinstance(n, ast.Lambda)]
    docstrings = {id(f.body[0].value) for f in roots if isinstance(f, ast.FunctionDef) and f.body
                  and isinstance(f.body[0], ast.Expr) and isinstance(f.body[0].value, ast.Constant)}
    seen, out = set(), []
    for kw in ast.walk(tree):   # starting points of a Newton iteration and texts are not the model
        if isinstance(kw, ast.keyword) and kw.arg in _SKIP_KEYWORDS:
            seen.update(id(n) for n in ast.walk(kw.value))
    for root in roots:
        for node in ast.walk(root):
            if id(node) in seen:
                continue
            seen.add(id(node))
            if isinstance(node, ast.BinOp) and type(node.op) in _SWAP:
                new = ast.BinOp(node.left, _SWAP[type(node.op)](), node.right)
                out.append((node, f"({ast.unparse(new)})",
                            f"{type(node.op).__name__} -> {_SWAP[type(node.op)].__name__}"))
            elif isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
                out.append((node, f"({ast.unparse(node.operand)})", "unary minus dropped"))
            elif isinstance(node, ast.Compare) and len(node.ops) == 1 and type(node.ops[0]) in _CMP:
                new = ast.Compare(node.left, [_CMP[type(node.ops[0])]()], node.comparators)
                out.append((node, f"({ast.unparse(new)})",
                            f"{type(node.ops[0]).__name__} -> {_CMP[type(node.ops[0])].__name__}"))
            elif (isinstance(node, ast.Constant) and type(node.value) in (int, float)
                  and id(node) not in docstrings):
                v = node.value
                new_v = (v + 1) if isinstance(v, int) else (v * 1.03 if v != 0 else 0.03)
                out.append((node, repr(new_v), f"constant {v!r} -> {new_v!r}"))
    return out


def make_mutants(seed: int, per_module: int, only: list[str]) -> list[Mutant]:
    """The seeded AST mutants of every target module and the hand-made ones."""
    rng = random.Random(seed)
    out: list[Mutant] = []
    seeded: list[Mutant] = []
    for rel, (functions, tests, rebuild) in TARGETS.items():
        if only and rel not in only:
            continue
        src = (REPO / rel).read_text()
        offs = _offsets(src)
        cands = _candidates(src, functions)
        for k, (node, new, what) in enumerate(rng.sample(cands, min(per_module, len(cands)))):
            start, text = _segment(src, offs, node)
            seeded.append(Mutant(f"{Path(rel).stem}-{k}", rel, start, text, new, what, node.lineno,
                                 tests, rebuild))
    for k, (rel, text, new, what) in enumerate(HAND):
        if only and rel not in only:
            continue
        src = (REPO / rel).read_text()
        start = src.find(text)
        if start < 0 or src.count(text) != 1:
            raise SystemExit(f"hand mutant {k} of {rel}: {text!r} must occur exactly once")
        out.append(Mutant(f"hand-{k}", rel, start, text, new, what, src.count("\n", 0, start) + 1,
                          HAND_TESTS[rel], True))
    return out + seeded


def _copy_tree(dst: Path) -> None:
    files = subprocess.run(["git", "ls-files", "-z"], cwd=REPO, capture_output=True, check=True).stdout
    for rel in files.decode().split("\0"):
        if rel and (REPO / rel).is_file():
            (dst / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(REPO / rel, dst / rel)


def _run(cmd: list[str], cwd: Path, timeout: float) -> tuple[int | None, str]:
    env = dict(os.environ, PYTHONPATH=str(cwd), PYTHONDONTWRITEBYTECODE="1")
    try:
        p = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return None, "timeout"
    return p.returncode, (p.stdout + p.stderr)[-2000:]


def _build(work: Path) -> tuple[int | None, str]:
    return _run([sys.executable, "-m", "codegen", "build"], work, 900)


def run_mutant(mut: Mutant, work: Path, timeout: float) -> None:
    """Apply ``mut`` in ``work``, rebuild if needed, run its tests; set its outcome; restore the file."""
    path = work / mut.file
    orig = path.read_text()
    assert orig[mut.start:mut.start + len(mut.text)] == mut.text
    path.write_text(orig[:mut.start] + mut.new + orig[mut.start + len(mut.text):])
    t0 = time.perf_counter()
    try:
        try:
            compile(path.read_text(), mut.file, "exec") if mut.file.endswith(".py") else None
        except SyntaxError as exc:
            mut.outcome, mut.detail = "stillborn", f"syntax: {exc}"
            return
        if mut.rebuild:
            rc, log = _build(work)
            if rc != 0:
                mut.outcome, mut.detail = "stillborn", log[-600:]
                return
        rc, log = _run([sys.executable, "-m", "pytest", "-x", "-q", *mut.tests],
                       work, timeout)
        if rc is None:
            mut.outcome, mut.detail = "killed", "timeout"
        elif rc == 0:
            mut.outcome = "survived"
        else:
            mut.outcome = "killed"
            fails = [ln for ln in log.splitlines() if ln.startswith(("FAILED", "ERROR"))]
            mut.detail = fails[0] if fails else log.strip().splitlines()[-1]
    finally:
        mut.seconds = time.perf_counter() - t0
        path.write_text(orig)


def summarize(muts: list[Mutant]) -> None:
    """Print the kill rate per module and the survivors (equivalent ones marked)."""
    print("\nkill rate per module (stillborn mutants left out):")
    for rel in dict.fromkeys(m.file for m in muts):
        ms = [m for m in muts if m.file == rel and m.outcome != "stillborn"]
        k = sum(m.outcome == "killed" for m in ms)
        print(f"  {rel:32s} {k}/{len(ms)}" + (f" = {100 * k / len(ms):.0f} %" if ms else ""))
    valid = [m for m in muts if m.outcome != "stillborn"]
    k = sum(m.outcome == "killed" for m in valid)
    print(f"  {'total':32s} {k}/{len(valid)}" + (f" = {100 * k / len(valid):.0f} %" if valid else ""))
    surv = [m for m in muts if m.outcome == "survived"]
    equivalent = {(f, ln, t, n): why for f, ln, t, n, why in EQUIVALENT}
    eq = [m for m in surv if (m.file, m.line, m.text, m.new) in equivalent]
    if eq:
        print(f"  {'total without equivalent mutants':32s} {k}/{len(valid) - len(eq)}")
    if surv:
        print("\nsurvivors:")
        for m in surv:
            why = equivalent.get((m.file, m.line, m.text, m.new))
            print(f"  {m.id:14s} {m.file}:{m.line}  {m.what}:  {m.text!r} -> {m.new!r}"
                  + (f"\n  {'':14s} equivalent (generated/ unchanged): {why}" if why else ""))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=16)
    ap.add_argument("--per-module", type=int, default=5)
    ap.add_argument("--only", action="append", default=[], help="a target file (repeatable)")
    ap.add_argument("--ids", nargs="*", default=None, help="run only these mutant ids")
    ap.add_argument("--timeout", type=float, default=420.0, help="seconds per mutant's tests")
    ap.add_argument("--list", action="store_true", help="print the mutants and exit")
    ap.add_argument("--json", type=Path, default=None, help="write the results here")
    args = ap.parse_args(argv)
    if args.per_module < 0:
        ap.error(f"--per-module must be >= 0, got {args.per_module}")
    muts = make_mutants(args.seed, args.per_module, args.only)
    if args.ids is not None:
        unknown = set(args.ids) - {m.id for m in muts}
        if unknown:
            ap.error(f"--ids: no mutant {', '.join(sorted(unknown))} (see --list)")
        muts = [m for m in muts if m.id in args.ids]
    if args.list:
        for m in muts:
            print(f"{m.id:14s} {m.file}:{m.line}  {m.what}:  {m.text!r} -> {m.new!r}")
        return 0
    with tempfile.TemporaryDirectory(prefix="codegen-mutation-") as tmp:
        work = Path(tmp)
        _copy_tree(work)
        rc, log = _build(work)
        if rc != 0:
            print("the unmutated copy does not build:\n" + log, file=sys.stderr)
            return 2
        # every test subset must pass on the unmutated copy, or a failure would kill nothing
        for tests in {tuple(m.tests) for m in muts}:
            files = [t for i, t in enumerate(tests) if not t.startswith("-") and tests[i - 1] != "-k"]
            missing = [t for t in files if not (work / t.split("::")[0]).is_file()]
            if missing:
                print(f"missing test files: {missing}", file=sys.stderr)
                return 2
            t0 = time.perf_counter()
            rc, log = _run([sys.executable, "-m", "pytest", "-x", "-q", *tests], work, args.timeout)
            if rc != 0:
                print(f"the unmutated copy fails {tests}:\n{log}", file=sys.stderr)
                return 2
            print(f"baseline passes in {time.perf_counter() - t0:.0f} s: {' '.join(tests)}", flush=True)
        for i, m in enumerate(muts, 1):
            run_mutant(m, work, args.timeout)
            print(f"[{i}/{len(muts)}] {m.id:14s} {m.outcome:9s} {m.seconds:6.1f} s  {m.file}:{m.line} "
                  f"{m.what}  {m.detail[:100]}", flush=True)
    summarize(muts)
    if args.json:
        args.json.write_text(json.dumps([asdict(m) for m in muts], indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
