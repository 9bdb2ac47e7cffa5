"""Progress bars on stderr (tqdm), shown only when asked for and when stderr is a terminal.

Sweeps (:func:`~codegen.sweep.run_sweep`), bifurcation sweeps
(:func:`~codegen.sweep.bifurcation_sweep`) and the reproduction show a tqdm
bar while they run.  It is off when the caller passes ``progress=False`` (the
commands' ``--quiet``) and whenever the stream is not a terminal (a log file,
a pipe, a test's captured output), so nothing but results goes to files.
"""

from __future__ import annotations

import sys
import threading

__all__ = ["Progress", "progress_bar", "wants_bar"]


def wants_bar(enabled: bool, stream=None) -> bool:
    """Whether to draw: ``enabled`` and ``stream`` (default ``sys.stderr``) is a terminal."""
    stream = sys.stderr if stream is None else stream
    try:
        return bool(enabled) and bool(stream.isatty())
    except (AttributeError, ValueError):      # no isatty, or a closed stream
        return False


def progress_bar(total: int, enabled: bool, desc: str, unit: str = "point", initial: int = 0,
                 leave: bool = True, stream=None):
    """A tqdm bar on ``stream`` (default ``sys.stderr``), disabled unless :func:`wants_bar`.

    Parameters
    ----------
    total : int
        Units of work.
    enabled : bool
        The caller's wish (``progress=``, or not ``--quiet``).
    desc, unit : str
        Label of the bar and name of one unit.
    initial : int
        Units already done (a resumed sweep).
    leave : bool
        Keep the finished bar on screen (False for a bar inside another).
    stream : file, optional

    Returns
    -------
    tqdm.tqdm
        Thread-safe to ``update`` from worker threads through :class:`Progress`.
    """
    from tqdm import tqdm

    stream = sys.stderr if stream is None else stream
    return tqdm(total=total, initial=initial, desc=desc, unit=unit, leave=leave, file=stream,
                disable=not wants_bar(enabled, stream), mininterval=0.2, **_size(stream))


def _size(stream) -> dict:
    """``ncols``/``nrows`` for tqdm when the terminal reports no size (it would then draw nothing)."""
    import os

    try:
        cols, rows = os.get_terminal_size(stream.fileno())
    except (AttributeError, OSError, ValueError):
        cols, rows = 0, 0
    return {"ncols": None if cols > 0 else 80, "nrows": None if rows > 0 else 20}


class Progress:
    """Progress of a sweep: ``update(n)`` from any thread, ``close()`` at the end."""

    def __init__(self, total: int, done: int, enabled: bool, desc: str = "sweep", stream=None,
                 leave: bool = True):
        self._lock = threading.Lock()
        self.bar = progress_bar(total, enabled, desc, initial=done, stream=stream, leave=leave)

    @property
    def enabled(self) -> bool:
        return not self.bar.disable

    def update(self, n: int = 1) -> None:
        with self._lock:
            self.bar.update(n)

    def close(self) -> None:
        with self._lock:
            self.bar.close()
