"""``dense_output=True`` peaks at about one copy of its memory cap (two before: C buffer + bytes + NumPy)."""

from __future__ import annotations

import subprocess
import sys
import textwrap

SCRIPT = textwrap.dedent("""
    import resource, sys
    import numpy as np
    import codegen
    cap = float(sys.argv[1])
    m = codegen.models.friction_oscillator("lugre")
    u0 = codegen.equilibrium(m, {"v_b": 0.76}) + [1.0, 0.0, 0.0]
    codegen.integrate(m, {"v_b": 0.76}, (0, 10), u0, dense_output=True)      # load, warm up
    base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    r = codegen.integrate(m, {"v_b": 0.76}, (0, 1e7), u0, dense_output=True, max_output_bytes=cap,
                          t_eval=np.linspace(0, 1e7, 11))
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    held = r.sol.t.nbytes + r.sol.h.nbytes + r.sol.c.nbytes
    r.sol.c[0, 0, 0] += 0.0                                                   # ours to write
    print(r.status, held, peak - base)
""")


def test_dense_output_peak_is_one_copy_of_the_cap():
    cap = 30e6
    out = subprocess.run([sys.executable, "-c", SCRIPT, str(cap)], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    status, held, grown = (float(v) for v in out.stdout.split())
    assert status < 0                      # stopped at the cap, the pieces so far kept
    assert 0.9 * cap <= held <= cap        # the dense pieces fill the cap
    # one copy and interpreter noise; the copies into bytes and into NumPy made it 2.03 x
    assert grown <= 1.25 * cap, f"peak grew by {grown / cap:.2f} x the cap"
