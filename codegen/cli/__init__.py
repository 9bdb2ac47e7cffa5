"""The command-line room: ``python -m codegen <command>``, one module per command.

``common`` holds what the commands share (``--model``, ``--set``, ``--perturb``,
output checks, the outputs written so far).  May import every room; nothing imports it.

Exit codes: 0 done, 1 a numerical failure reported (a status, or an error line), 2 bad
input (``error:`` naming the argument, before any work), 130 interrupted by Ctrl-C (one
line saying what was interrupted and what was kept, no traceback).
"""

from __future__ import annotations

import importlib
import sys
import time

__all__ = ["main"]

_COMMANDS = {
    "build": "derive formulas, emit kernels and compile (--check: is generated/ stale?)",
    "simulate": "integrate from the equilibrium plus a perturbation (--json, --out, --plot)",
    "hopf": "all Hopf points along one parameter (--vary NAME --range LO HI [--json])",
    "chart": "stability chart in a parameter plane (--x NAME LO HI --y NAME LO HI --out FILE)",
    "surface": "stability surface in (v_b, Kc, T) (--out FILE)",
    "orbits": "branches of periodic orbits from the Hopf points in a range (--vary NAME --range LO HI)",
    "danger": "danger-zone chart: Hopf and fold-of-cycles curves (--x NAME LO HI --y NAME LO HI)",
    "lyapunov": "Lyapunov exponents from the equilibrium plus a perturbation (--n K --t-end T [--json])",
    "reproduce": "the paper's analyses for P0: figures and report.md ([--quick] [--out DIR])",
    "basin": "basin stability of the equilibrium: fractions, attractors, margin (--x/--y: a map)",
}


def _usage() -> str:
    lines = ["usage: python -m codegen <command> [options]", "", "commands:"]
    lines += [f"  {k:10s} {v}" for k, v in _COMMANDS.items()]
    return "\n".join(lines)


#: commands that record each output they finish (common.kept); the others write results as they go
_RECORDED = {"simulate", "hopf", "chart", "surface", "danger", "lyapunov"}


def _interrupted(cmd: str, elapsed: float, kept: list[str]) -> str:
    if kept:
        what = f"kept {len(kept)} complete output(s): {', '.join(kept)}"
    elif cmd in _RECORDED:
        what = "no output had been written"
    else:
        what = "the outputs it finished before are kept"
    return (f"interrupted: {cmd} stopped by Ctrl-C after {elapsed:.1f} s; {what} "
            "(outputs are written atomically: none is left half-written)")


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(_usage())
        return 0 if argv else 2
    cmd, rest = argv[0], argv[1:]
    if cmd in _COMMANDS:
        from .common import KEPT
        del KEPT[:]
        t0 = time.monotonic()
        try:
            module = importlib.import_module(f".{cmd}", __name__)
            return module.main(rest)
        except ValueError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        except KeyboardInterrupt:
            print(_interrupted(cmd, time.monotonic() - t0, KEPT), file=sys.stderr)
            return 130
        except RuntimeError as exc:  # a numerical failure that escaped its status: one line, not a traceback
            print(f"error: {cmd}: {exc}", file=sys.stderr)
            return 1
    print(f"unknown command {cmd!r}\n\n{_usage()}", file=sys.stderr)
    return 2
