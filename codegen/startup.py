"""Ctrl-C while ``python -m codegen`` imports the package: one line on stderr and exit 130.

The package's imports (NumPy, SciPy, SymPy, the compiled modules) take seconds, and
run before ``codegen/__main__.py`` can catch ``KeyboardInterrupt``; until then SIGINT
ends the process with the command line's one line instead of a traceback.  Nothing has
been written at that point.  Imports only the standard library.
"""

from __future__ import annotations

import os
import signal

__all__ = ["MESSAGE", "quiet_ctrl_c", "restore_ctrl_c"]

MESSAGE = "interrupted: stopped by Ctrl-C while starting; nothing was written"


def _quit(signum: int, frame: object) -> None:
    os.write(2, (MESSAGE + "\n").encode())
    os._exit(130)      # no cleanup to run: nothing has started


def quiet_ctrl_c() -> None:
    """Make SIGINT print :data:`MESSAGE` and exit with status 130 (while importing)."""
    signal.signal(signal.SIGINT, _quit)


def restore_ctrl_c() -> None:
    """SIGINT raises ``KeyboardInterrupt`` again (each command reports what it stopped)."""
    signal.signal(signal.SIGINT, signal.default_int_handler)
