"""The ``python -m codegen`` command line.

Commands: ``build`` (derive -> emit -> compile; ``--check`` for staleness).
"""

from __future__ import annotations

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
    "reproduce": "the paper's analyses for P0: figures and report.md ([--quick] [--out DIR])",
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
    try:
        if cmd == "build":
            from .build import main as build_main
            return build_main(rest)
        if cmd == "simulate":
            from .drive.simulate_cli import main as simulate_main
            return simulate_main(rest)
        if cmd == "orbits":
            from .drive.orbits_cli import main as orbits_main
            return orbits_main(rest)
        if cmd == "danger":
            from .drive.danger_cli import main as danger_main
            return danger_main(rest)
        if cmd == "reproduce":
            from .drive.reproduce import main as reproduce_main
            return reproduce_main(rest)
        if cmd in ("hopf", "chart", "surface"):
            from .drive import stability_cli
            return getattr(stability_cli, f"{cmd}_main")(rest)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"unknown command {cmd!r}\n\n{_usage()}", file=sys.stderr)
    return 2
