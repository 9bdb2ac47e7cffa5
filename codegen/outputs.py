"""Output paths checked before any work is done: one rule for files and one for folders.

Used by every room that writes (sweeps, the reproduction, the commands), so a
bad path is refused up front with the argument named, never after the work.
``dumps_json`` is the one rule for JSON: strict JSON (RFC 8259) whatever the numbers.

Every file is written atomically (:func:`atomic_path`, :func:`atomic_write`): into a
temporary file in the target's folder, fsynced, then renamed over the target with
``os.replace``, so a reader, or a run killed half-way, sees either the old file or the
new complete one.  The temporary is removed on every exit path Python sees (an
exception, Ctrl-C); one left by a killed process is named
``.codegen-tmp-<host>-<pid>-<random>-<name>`` and removed by the next atomic write into
that folder once no process of that PID runs on this host.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import re
import socket
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO

__all__ = ["LIB_DIR", "TMP_PREFIX", "atomic_path", "atomic_write", "build_dir", "check_output_dir",
           "check_output_file", "clean_stale_temporaries", "dumps_json", "exit_on_sigterm", "fsync_dir",
           "json_safe", "lib_dirs", "pid_alive", "write_text_atomic"]

#: The checkout's folder of compiled modules (``codegen/_lib``): the built-in ``_dde`` of an editable
#: install is compiled here; modules found here by earlier builds are still loaded.
LIB_DIR = Path(__file__).resolve().parent / "_lib"


def build_dir() -> Path:
    """The per-user build folder: user models (and rebuilds of an installed package) compile here.

    ``$CODEGEN_BUILD_DIR`` when set; else ``$XDG_CACHE_HOME/codegen/<install>`` (``~/.cache``
    when ``XDG_CACHE_HOME`` is unset or relative), where ``<install>`` names this Python and
    this copy of the package, so two installs never load each other's modules.  Never inside
    the package: site-packages is often read-only.
    """
    env = os.environ.get("CODEGEN_BUILD_DIR")
    if env:
        return Path(env).expanduser().absolute()
    base = os.environ.get("XDG_CACHE_HOME", "")
    if not os.path.isabs(base):  # the XDG spec: a relative value is ignored
        base = os.path.join(os.path.expanduser("~"), ".cache")
    tag = hashlib.sha256(str(LIB_DIR.parent).encode()).hexdigest()[:10]
    return Path(base) / "codegen" / f"{sys.implementation.cache_tag}-{tag}"


def lib_dirs(build: Path | None = None) -> list[Path]:
    """Where compiled modules are written (the first) and searched (in order).

    ``$CODEGEN_LIB_DIR`` if set, then the build folder (``build``, default :func:`build_dir`),
    then the checkout's ``codegen/_lib``.
    """
    env = os.environ.get("CODEGEN_LIB_DIR")
    return ([Path(env)] if env else []) + [Path(build) if build is not None else build_dir(), LIB_DIR]


def _probe(folder: str, what: str) -> None:
    try:
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".codegen-probe-")
        os.close(fd)
        os.remove(probe)
    except OSError as e:
        raise ValueError(f"{what}: the folder {folder!r} is not writable ({e.strerror})") from None


def _path(path, argname: str) -> tuple[str, str]:
    try:
        name = os.fspath(path)
    except TypeError:
        raise ValueError(f"{argname} must be a path, got {path!r}") from None
    return name, os.path.abspath(name)


def check_output_file(path, argname: str) -> str:
    """Absolute path of a file to write; ValueError naming ``argname`` unless its folder is writable."""
    name, full = _path(path, argname)
    folder = os.path.dirname(full)
    if os.path.isdir(full):
        raise ValueError(f"{argname} {name!r} is a directory; give a file path")
    if os.path.exists(full) and not os.path.isfile(full) and full != os.path.abspath(os.devnull):
        # a device or a pipe (e.g. /dev/full): writing would fail, or block, after the work
        raise ValueError(f"{argname} {name!r} exists and is not a regular file")
    if not os.path.isdir(folder):
        raise ValueError(f"{argname} {name!r}: the folder {folder!r} does not exist or is not a directory")
    _probe(folder, f"{argname} {name!r}")
    return full


def check_output_dir(path, argname: str) -> str:
    """Absolute path of a folder to write into (created if missing); ValueError naming ``argname``."""
    name, full = _path(path, argname)
    try:
        os.makedirs(full, exist_ok=True)
    except OSError as e:
        raise ValueError(f"{argname}: cannot create the folder {name!r} ({e.strerror})") from None
    _probe(full, argname)
    return full


def json_safe(obj, _path: str = "$", _found: list | None = None):
    """A copy of ``obj`` fit for strict JSON: non-finite floats become ``None``.

    Parameters
    ----------
    obj : any
        Nested dicts, lists, tuples, NumPy arrays and scalars, strings, ints, floats, bools, None;
        anything else goes through ``str``.

    Returns
    -------
    The converted object.  When ``_found`` is a list, the paths (``$.a[2]``) of the
    replaced values are appended to it.
    """
    if isinstance(obj, dict):
        return {str(k): json_safe(v, f"{_path}.{k}", _found) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v, f"{_path}[{i}]", _found) for i, v in enumerate(obj)]
    if hasattr(obj, "tolist") and hasattr(obj, "dtype"):   # NumPy array or scalar
        return json_safe(obj.tolist(), _path, _found)
    if obj is None or isinstance(obj, (bool, str)):
        return obj
    if isinstance(obj, int):
        return int(obj)
    if isinstance(obj, float):
        if math.isfinite(obj):
            return float(obj)
        if _found is not None:
            _found.append(f"{_path} ({obj!r})")
        return None
    return str(obj)


def dumps_json(obj, **kwargs) -> str:
    """``json.dumps`` that never writes a bare ``NaN`` or ``Infinity`` (they are not JSON).

    Non-finite numbers are written as ``null``; a mapping at the top level then gets a key
    ``null_values`` that says which entries were not finite and why they are null.  Keyword
    arguments go to :func:`json.dumps` (``allow_nan`` is always False).
    """
    found: list[str] = []
    safe = json_safe(obj, "$", found)
    if found and isinstance(safe, dict):
        shown = found[:20] + ([f"... {len(found) - 20} more"] if len(found) > 20 else [])
        why = "not finite (NaN or Infinity: not computed, or failed); written as null"
        safe["null_values"] = {"reason": why, "count": len(found), "paths": shown}
    kwargs.pop("allow_nan", None)
    return json.dumps(safe, allow_nan=False, **kwargs)


# -- atomic writes ---------------------------------------------------------------------

#: Start of the name of every temporary file of an atomic write.
TMP_PREFIX = ".codegen-tmp-"
_TMP_RE = re.compile(re.escape(TMP_PREFIX) + r"([0-9a-f]{8})-(\d+)-[0-9a-z_]+-")


def _host_tag() -> str:
    """Eight hex digits naming this host (a host name may hold any character)."""
    return hashlib.sha256(socket.gethostname().encode()).hexdigest()[:8]


def pid_alive(pid: int) -> bool:
    """Whether a process ``pid`` runs on this host (a PID we may not signal counts as alive)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    except OverflowError:
        return False
    return True


def fsync_dir(folder: str | os.PathLike) -> None:
    """Flush a folder's entries (a rename in it) to disk; a no-op where folders cannot be fsynced."""
    if os.name != "posix":  # pragma: no cover
        return
    with contextlib.suppress(OSError):
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def clean_stale_temporaries(folder: str | os.PathLike) -> list[str]:
    """Remove temporaries of atomic writes in ``folder`` left by processes that no longer run.

    Only files of this host (the host tag in the name) whose owner PID is gone are
    removed; returns their paths.
    """
    removed: list[str] = []
    me, tag = os.getpid(), _host_tag()
    try:
        names = os.listdir(folder)
    except OSError:
        return removed
    for name in names:
        m = _TMP_RE.match(name)
        if m is None or m.group(1) != tag:
            continue
        pid = int(m.group(2))
        if pid == me or pid_alive(pid):
            continue
        path = os.path.join(folder, name)
        with contextlib.suppress(OSError):
            os.remove(path)
            removed.append(path)
    return removed


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[str]:
    """A temporary path to write instead of ``path``; renamed onto ``path`` when the block ends.

    The temporary lies in ``path``'s folder and ends with ``path``'s name (tools that
    choose the format from the extension, e.g. ``savefig``, see the same one).  On a
    normal exit it is fsynced and renamed over ``path`` (``os.replace``, then the folder
    is fsynced); on any exception, ``KeyboardInterrupt`` included, it is removed and
    ``path`` is left as it was.  Stale temporaries of killed runs in the folder are
    removed first (:func:`clean_stale_temporaries`).  A ``path`` that exists and is not
    a regular file (``/dev/null``) is written directly.

    Examples
    --------
    >>> with atomic_path("fig.png") as tmp:      # doctest: +SKIP
    ...     fig.savefig(tmp)
    """
    full = os.path.realpath(os.fspath(path))  # through a symlink: replace the file it names
    if os.path.exists(full) and not os.path.isfile(full):
        # a device such as /dev/null cannot be replaced by a rename: write to it directly
        yield full
        return
    folder, name = os.path.split(full)
    clean_stale_temporaries(folder)
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=f"{TMP_PREFIX}{_host_tag()}-{os.getpid()}-",
                               suffix=f"-{name}")
    os.close(fd)
    try:
        yield tmp
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        with contextlib.suppress(OSError):
            if os.stat(tmp).st_mode & 0o777 == 0o600:
                # still mkstemp's 0600: give it the mode a plain open() would have
                umask = os.umask(0)
                os.umask(umask)
                os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, full)
    except BaseException:
        with contextlib.suppress(OSError):
            os.remove(tmp)
        raise
    fsync_dir(folder)


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike, mode: str = "w", encoding: str | None = "utf-8") -> Iterator[IO]:
    """An open file (``mode`` ``"w"`` or ``"wb"``) whose content replaces ``path`` atomically.

    See :func:`atomic_path`; ``encoding`` applies to text mode only.
    """
    if mode not in ("w", "wb", "wt"):
        raise ValueError(f"mode must be 'w' or 'wb', got {mode!r}")
    with atomic_path(path) as tmp:
        kw = {} if "b" in mode else {"encoding": encoding}
        with open(tmp, mode, **kw) as fh:
            yield fh
            fh.flush()


def _terminate(signum, frame):
    raise SystemExit(128 + signum)


def exit_on_sigterm() -> None:
    """Make SIGTERM raise ``SystemExit(143)`` in the main thread, so that it unwinds like an exit.

    Then :func:`atomic_path` removes its temporary and locks are released on
    ``kill PID`` as on Ctrl-C.  Only installed when SIGTERM has its default action
    (a handler set by an embedding program is kept); the commands call it at start.
    """
    import signal
    import threading

    if threading.current_thread() is threading.main_thread() and \
            signal.getsignal(signal.SIGTERM) is signal.SIG_DFL:
        signal.signal(signal.SIGTERM, _terminate)


def write_text_atomic(path: str | os.PathLike, text: str, encoding: str = "utf-8") -> None:
    """Write ``text`` to ``path`` atomically (see :func:`atomic_path`)."""
    with atomic_write(path, "w", encoding=encoding) as fh:
        fh.write(text)
