"""Repeat the kill and race scenarios of the test suite N times each and tabulate the outcomes.

By hand (not collected by pytest)::

    python -m tests.stress.trials --trials 50 [--only NAME ...]

Each scenario is the function its test calls (``tests/test_locks.py``,
``tests/test_atomic.py``, ``tests/test_interrupt.py``, ``tests/test_interrupt_start.py``),
run in a fresh temporary folder per trial; a trial passes when it raises nothing
(and, for the stale lock, exactly one process got the lock).  Prints the table
``scenario | trials | passed | failures`` (failures: the first distinct messages).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path

from tests.test_atomic import killed_writer_trial, sigterm_write_trial
from tests.test_interrupt import sigint_command_trial
from tests.test_interrupt_start import sigint_while_importing
from tests.test_locks import build_race, stale_lock_trial


def _stale_lock(d: Path, k: int) -> None:
    owners = stale_lock_trial(str(d / "sweep.nc"))
    assert owners == 1, f"{owners} owners"


def _import_sigint(d: Path, k: int) -> None:
    code, err, delay = sigint_while_importing(d, 0.2 * (k % 3) / 2)    # 0, 0.1, 0.2 s after NumPy loads
    assert code == 130 and "Traceback" not in err and len(err.strip().splitlines()) == 1, (code, err)
    assert delay < 2.0, f"{delay:.2f} s"


SCENARIOS: dict[str, Callable[[Path, int], None]] = {
    "two processes build one model (build --model)": lambda d, k: build_race(d, "build --model"),
    "two processes build one model (first use)": lambda d, k: build_race(d, "first use"),
    "stale-lock takeover by two processes": _stale_lock,
    "killed CSV writer": lambda d, k: killed_writer_trial(d, k % 3),
    "SIGTERM during a write": lambda d, k: sigterm_write_trial(d),
    "SIGINT on a command: exit 130 within 2 s": lambda d, k: sigint_command_trial("simulate", d),
    "SIGINT while importing: exit 130, one line": _import_sigint,
}


def run(trials: int, only: list[str] | None = None) -> list[tuple[str, int, int, Counter, float]]:
    """Each scenario ``trials`` times: ``(name, trials, passed, failure messages, seconds)``."""
    rows = []
    for name, fn in SCENARIOS.items():
        if only and not any(o in name for o in only):
            continue
        passed, fails, t0 = 0, Counter(), time.monotonic()
        for k in range(trials):
            with tempfile.TemporaryDirectory(prefix="trial-") as d:
                try:
                    fn(Path(d), k)
                    passed += 1
                except Exception as e:      # a failed trial is counted, the run goes on
                    fails[f"{type(e).__name__}: {str(e).splitlines()[0][:100] if str(e) else ''}"] += 1
        rows.append((name, trials, passed, fails, time.monotonic() - t0))
        print(f"  {name}: {passed}/{trials} in {rows[-1][4]:.0f} s", file=sys.stderr, flush=True)
    return rows


def table(rows) -> str:
    out = ["| scenario | trials | passed | failures |", "|---|---|---|---|"]
    for name, n, ok, fails, _ in rows:
        why = "; ".join(f"{c}x {m}" for m, c in fails.most_common(3)) or "none"
        out.append(f"| {name} | {n} | {ok} | {why} |")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tests.stress.trials", description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=50, help="trials per scenario (default 50)")
    ap.add_argument("--only", nargs="*", help="run the scenarios whose name contains one of these")
    a = ap.parse_args(argv)
    if a.trials < 1:
        ap.error("--trials must be >= 1")
    rows = run(a.trials, a.only)
    print(table(rows))
    return 0 if all(ok == n for _, n, ok, _, _ in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
