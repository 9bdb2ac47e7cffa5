"""CI installs every test extra (JiTCDDE, xarray, Dask): there a skip hides a check.

With the environment variable ``CODEGEN_NO_SKIP`` set (``.ci/run`` sets it before the
tests) every skip -- ``importorskip`` at collection or inside a test, ``skipif`` -- is
reported as a failure.  ``tests/conftest.py`` imports the two hooks.
"""

from __future__ import annotations

import os

import pytest

__all__ = ["NO_SKIP", "pytest_make_collect_report", "pytest_runtest_makereport"]

NO_SKIP = "CODEGEN_NO_SKIP"


def _fail_skip(rep) -> None:
    if os.environ.get(NO_SKIP) and rep.skipped and not hasattr(rep, "wasxfail"):
        reason = rep.longrepr[2] if isinstance(rep.longrepr, tuple) else str(rep.longrepr)
        rep.outcome = "failed"
        rep.longrepr = f"skipped, and {NO_SKIP} is set (skips are failures in CI): {reason}"


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """A skipped test (setup or call) becomes a failure when ``CODEGEN_NO_SKIP`` is set."""
    outcome = yield
    _fail_skip(outcome.get_result())


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector):
    """A module skipped at collection becomes a collection error when ``CODEGEN_NO_SKIP`` is set."""
    outcome = yield
    _fail_skip(outcome.get_result())
