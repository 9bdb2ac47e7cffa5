"""The Hypothesis suite over the public API (``tests/fuzz/public_api.py``), run in a subprocess.

A segfault or abort kills the subprocess, not the test run, and fails this test with
the signal; a hang is cut by the suite's own alarm (the C loops poll for signals) or,
at worst, by the timeout here.  Any exception other than ValueError, and any result
that breaks its contract (success with non-finite values, unknown status, ...), is a
failure listed in the output.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def test_public_api_survives_hypothesis(tmp_path):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]))
    r = subprocess.run([sys.executable, "-m", "tests.fuzz.public_api", "25", "20261214"], cwd=REPO, env=env,
                       capture_output=True, text=True, timeout=400)
    assert r.returncode >= 0, f"the fuzz process died from signal {-r.returncode}:\n{r.stderr[-3000:]}"
    report = json.loads(r.stdout.strip().splitlines()[-1])
    assert report["problems"] == [], "\n".join(report["problems"])
    assert r.returncode == 0, r.stderr[-3000:]
    counts = report["counts"]
    # the suite really called the API, and both outcomes occurred
    assert counts["calls"] >= 80 and counts.get("returned", 0) > 10 and counts.get("value_error", 0) > 10
