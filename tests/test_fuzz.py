"""The Hypothesis suite over the public API (``tests/fuzz/public_api.py``), run in a subprocess.

A segfault or abort kills the subprocess, not the test run, and fails this test with
the signal; a hang is cut by the suite's own alarm (the C loops poll for signals) or,
at worst, by the timeout here.  Any exception other than ValueError, and any result
that breaks its contract (success with non-finite values, unknown status, ...), is a
failure listed in the output.  The whole-API part calls every callable of
``codegen.__all__`` (but the result types) with keywords drawn from its signature;
the test checks that each was called, so a new public function is fuzzed from the
day it is exported.  By hand, for counts over many calls:
``python -m tests.fuzz.public_api --calls 100000 --minutes 20``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def test_public_api_survives_hypothesis(tmp_path):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]))
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, "-m", "tests.fuzz.public_api", "25", "20261214"], cwd=REPO, env=env,
                       capture_output=True, text=True, timeout=400)
    wall = time.monotonic() - t0
    assert r.returncode >= 0, f"the fuzz process died from signal {-r.returncode}:\n{r.stderr[-3000:]}"
    report = json.loads(r.stdout.strip().splitlines()[-1])
    assert report["problems"] == [], "\n".join(report["problems"])
    assert r.returncode == 0, r.stderr[-3000:]
    counts = report["counts"]
    # the suite really called the API, and both outcomes occurred
    assert counts["calls"] >= 80 and counts.get("returned", 0) > 10 and counts.get("value_error", 0) > 10
    import codegen
    from tests.fuzz.whole_api import RESULT_TYPES, SKIP
    public = sorted(n for n in codegen.__all__
                    if n not in RESULT_TYPES | SKIP and callable(getattr(codegen, n)))
    assert report["api"] == public
    assert all(report["called"].get(n, 0) >= 2 for n in public), \
        [n for n in public if report["called"].get(n, 0) < 2]
    assert wall < 120, f"the CI-size run took {wall:.0f} s"   # ~20 s measured; a bound against runaway
