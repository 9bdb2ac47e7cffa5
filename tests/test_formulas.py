"""Formula files: a fresh derivation equals the committed generated/ byte for byte."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys

import pytest

from codegen.build.pipeline import GENERATED, generate_files, stale_files, write_files
from codegen.models import BUILTIN_MODELS

from .conftest import REPO


@pytest.fixture(scope="session")
def fresh_files() -> dict[str, str]:
    return generate_files(BUILTIN_MODELS, jobs=2)


@pytest.mark.parametrize("model", BUILTIN_MODELS)
def test_regenerated_formulas_equal_committed(model, fresh_files, tmp_path):
    write_files(fresh_files, tmp_path)
    mine = sorted(p.relative_to(tmp_path).as_posix()
                  for p in (tmp_path / model / "formulas").iterdir())
    committed = sorted(p.relative_to(GENERATED).as_posix()
                       for p in (GENERATED / model / "formulas").iterdir())
    assert mine == committed
    assert {"rhs.srepr", "jacobian_u.tex", "char_function.srepr", "index.json"} <= {
        p.rsplit("/", 1)[1] for p in mine}
    for rel in mine:
        assert (tmp_path / rel).read_bytes() == (GENERATED / rel).read_bytes(), rel


def test_single_delay_models_have_crossing_and_delay_formulas(fresh_files):
    from codegen.models import get_model
    single = [m for m in BUILTIN_MODELS if len(get_model(m).delays) == 1]
    assert len(single) >= 6
    for model in single:
        assert f"{model}/formulas/crossing_polynomial.srepr" in fresh_files
        assert f"{model}/formulas/delay_formula.srepr" in fresh_files
    # several delays: no single-delay formulas (they would not hold)
    assert "two_delay_oscillator/formulas/crossing_polynomial.srepr" not in fresh_files
    for model in ("friction_lugre", "friction_lugre_vdamp", "friction_stribeck"):
        assert f"{model}/formulas/hopf_Kc_T.srepr" in fresh_files


def test_files_carry_no_dates_versions_or_paths(fresh_files):
    import codegen
    for rel, text in fresh_files.items():
        assert str(REPO) not in text, rel
        assert "2026" not in text and codegen.__name__ + " 0." not in text, rel


def test_stale_files_names_changed_missing_and_extra(fresh_files, tmp_path):
    write_files(fresh_files, tmp_path)
    assert stale_files(fresh_files, tmp_path, BUILTIN_MODELS) == []
    changed = "wright/formulas/char_function.tex"
    (tmp_path / changed).write_text("% edited\n")
    missing = "delayed_duffing/formulas/rhs.srepr"
    (tmp_path / missing).unlink()
    (tmp_path / "wright/formulas/bogus.tex").write_text("x")
    stale = stale_files(fresh_files, tmp_path, BUILTIN_MODELS)
    assert changed in stale and missing in stale
    assert any(s.startswith("wright/formulas/bogus.tex") for s in stale)


def test_check_cli_reports_exactly_the_edited_file(tmp_path):
    """The real CLI, in a subprocess with another hash seed (determinism), on a copy of the
    committed files with one edited: exactly that one is reported, so every other file came out
    equal to the committed one under the other seed (one derivation instead of two)."""
    env = dict(os.environ, PYTHONHASHSEED="4242")
    out = tmp_path / "gen"
    shutil.copytree(GENERATED, out)
    (out / "wright/formulas/rhs.srepr").write_text("Integer(0)\n")
    bad = subprocess.run([sys.executable, "-m", "codegen", "build", "--check", "--out", str(out)],
                         cwd=REPO, env=env, capture_output=True, text=True)
    assert bad.returncode == 1
    assert "is stale (1 files)" in bad.stderr and "wright/formulas/rhs.srepr" in bad.stderr, bad.stderr
