"""The command-line room: ``python -m codegen <command>``, one module per command.

``common`` holds what the commands share (``--model``, ``--set``, ``--perturb``,
output checks).  May import every room; nothing imports it.
"""

from __future__ import annotations

import importlib
import sys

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


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(_usage())
        return 0 if argv else 2
    cmd, rest = argv[0], argv[1:]
    if cmd in _COMMANDS:
        try:
            module = importlib.import_module(f".{cmd}", __name__)
            return module.main(rest)
        except ValueError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
    print(f"unknown command {cmd!r}\n\n{_usage()}", file=sys.stderr)
    return 2
