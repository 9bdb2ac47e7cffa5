"""Ctrl-C while ``python -m codegen`` is still importing: one line on stderr, exit 130, no traceback.

And ``kill`` (SIGTERM) then: exit 143 at once, nothing on stderr, as during a command."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

pytestmark = pytest.mark.skipif(not os.path.exists("/proc/self/maps"), reason="needs /proc to see imports")


def _mapped(pid: int, name: str) -> bool:
    try:
        with open(f"/proc/{pid}/maps") as f:
            return name in f.read()
    except OSError:
        return False


def sigint_while_importing(cwd, after: float, sig: int = signal.SIGINT) -> tuple[int, str, float]:
    """Start a command, send ``sig`` ``after`` s once NumPy's core is mapped (the package is importing).

    Returns the exit code, stderr and the seconds from the signal to the exit.
    """
    proc = subprocess.Popen([sys.executable, "-m", "codegen", "hopf", "--vary", "T", "--range", "0.1", "5"],
                            cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        t0 = time.monotonic()
        while (not _mapped(proc.pid, "_multiarray_umath") and proc.poll() is None
               and time.monotonic() - t0 < 60):
            time.sleep(0.005)
        time.sleep(after)
        assert proc.poll() is None and not _mapped(proc.pid, "/_dde."), "the command started its work"
        sent = time.monotonic()
        proc.send_signal(sig)
        err = proc.communicate(timeout=30)[1]
        return proc.returncode, err, time.monotonic() - sent
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


@pytest.mark.parametrize("after", [0.0, 0.2])
def test_sigint_while_importing_prints_one_line(after, tmp_path):
    code, err, delay = sigint_while_importing(tmp_path, after)
    assert code == 130, err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("interrupted:"), err
    assert delay < 2.0, delay
    assert os.listdir(tmp_path) == []


def test_sigterm_while_importing_exits_143_quietly(tmp_path):
    code, err, delay = sigint_while_importing(tmp_path, 0.1, signal.SIGTERM)
    assert code == 128 + signal.SIGTERM and err == "", (code, err)
    assert delay < 2.0 and os.listdir(tmp_path) == []
