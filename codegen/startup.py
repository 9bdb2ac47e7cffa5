"""Ctrl-C or ``kill`` while ``python -m codegen`` imports the package: exit 130 or 143, no traceback.

The package's imports (NumPy, SciPy, SymPy, the compiled modules) take seconds, and
run before ``codegen/__main__.py`` can catch ``KeyboardInterrupt`` or install the
SIGTERM unwinding of :func:`codegen.outputs.exit_on_sigterm`; until then SIGINT ends
the process with the command line's one line (exit 130), SIGTERM silently with exit
143, as during a command.  Nothing has been written at that point.  Imports only the
standard library.
"""

from __future__ import annotations

import os
import signal

__all__ = ["MESSAGE", "quiet_start", "restore_signals"]

MESSAGE = "interrupted: stopped by Ctrl-C while starting; nothing was written"


def _quit(signum: int, frame: object) -> None:
    if signum == signal.SIGINT:
        os.write(2, (MESSAGE + "\n").encode())
    os._exit(128 + signum)      # no cleanup to run: nothing has started


def quiet_start() -> None:
    """While importing: SIGINT prints :data:`MESSAGE` and exits 130, SIGTERM exits 143."""
    signal.signal(signal.SIGINT, _quit)
    if signal.getsignal(signal.SIGTERM) is signal.SIG_DFL:
        signal.signal(signal.SIGTERM, _quit)


def restore_signals() -> None:
    """After the imports: SIGINT raises ``KeyboardInterrupt``, SIGTERM has its default action again
    (for :func:`codegen.outputs.exit_on_sigterm` to install its unwinding)."""
    signal.signal(signal.SIGINT, signal.default_int_handler)
    if signal.getsignal(signal.SIGTERM) is _quit:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
