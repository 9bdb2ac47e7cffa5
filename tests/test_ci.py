"""CI: with ``CODEGEN_NO_SKIP`` set (as ``.ci/run`` does) a skipped test is a failure."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from .no_skip import NO_SKIP

REPO = Path(__file__).resolve().parent.parent

SKIPPING = '''
import pytest
missing = pytest.importorskip("{module}")

def test_needs_it():
    assert True
'''
INNER_SKIP = '''
import pytest

def test_passes():
    assert True

def test_needs_it():
    pytest.importorskip("{module}")
'''
MISSING = "codegen_no_such_extra"


def _pytest(tmp_path: Path, flag: bool) -> subprocess.CompletedProcess:
    (tmp_path / "conftest.py").write_text("from tests.no_skip import pytest_make_collect_report, "
                                          "pytest_runtest_makereport  # noqa: F401\n")
    (tmp_path / "test_module_skip.py").write_text(SKIPPING.format(module=MISSING))
    (tmp_path / "test_inner_skip.py").write_text(INNER_SKIP.format(module=MISSING))
    env = {k: v for k, v in os.environ.items() if k != NO_SKIP}
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), env.get("PYTHONPATH", "")])
    if flag:
        env[NO_SKIP] = "1"
    # -rN: no short summary, whose line length depends on the CI variable and the terminal
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-p", "no:hypothesispytest",
           "--continue-on-collection-errors", "-rN"]
    return subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True)


def test_ci_script_sets_the_flag_before_the_tests():
    lines = (REPO / ".ci" / "run").read_text().splitlines()
    flag = lines.index(f"export {NO_SKIP}=1")
    assert lines.index("python -m pytest -q") > flag
    quick_start = "pip install -e '.[test]' && python -m codegen build && python -m codegen reproduce --quick"
    assert quick_start in lines


def test_skips_are_failures_with_the_flag(tmp_path):
    r = _pytest(tmp_path, flag=False)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "1 passed, 2 skipped" in r.stdout, r.stdout
    r = _pytest(tmp_path, flag=True)
    assert r.returncode == 1, r.stdout + r.stderr
    assert "1 failed, 1 passed, 1 error" in r.stdout, r.stdout
    assert r.stdout.count("skips are failures in CI") == 2 and MISSING in r.stdout
