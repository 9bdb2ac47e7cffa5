"""The journal of a sweep: one fsynced JSON line per finished point, read back on resume.

A corrupt line (a disk error, an edit) costs only its point: it is skipped with a
warning and the point recomputed; a point recorded twice keeps its first record
(a warning says when the records differ); the journal is then rewritten clean.
A lock file beside ``out`` (created exclusively) keeps a second run off the same
``out`` while the first is alive.
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
import warnings
from collections.abc import Sequence

from ..outputs import check_output_file

__all__ = ["JOURNAL_FORMAT", "Journal", "SweepLock", "check_out", "fsync_dir", "journal_path", "lock_path"]


JOURNAL_FORMAT = "codegen-sweep-journal/1"


JOURNAL_SUFFIX = ".partial.jsonl"


def journal_path(out: str | os.PathLike) -> str:
    """The journal of a sweep writing to ``out``: ``out + ".partial.jsonl"``."""
    return os.fspath(out) + JOURNAL_SUFFIX


def check_out(out) -> str:
    """Absolute path of a sweep's ``out`` (ValueError naming ``out`` when it cannot be written)."""
    return check_output_file(out, "out")


def fsync_dir(folder: str) -> None:
    if os.name != "posix":  # pragma: no cover
        return
    with contextlib.suppress(OSError):
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


class Journal:
    """Append-only JSON-lines record of finished points, one fsynced line each."""

    def __init__(self, path: str, header: dict):
        self.path = path
        self.header = header
        self._fh = None

    def read(self) -> dict[int, dict]:
        """Finished points of an existing journal (empty if none); ValueError if foreign."""
        if not os.path.exists(self.path):
            return {}
        with open(self.path, "rb") as fh:
            data = fh.read()
        lines = data.split(b"\n")
        if not data.endswith(b"\n"):
            # a line cut by an interruption: drop it (it is recomputed)
            good = data[:len(data) - len(lines[-1])]
            with open(self.path, "r+b") as fh:
                fh.truncate(len(good))
                fh.flush()
                os.fsync(fh.fileno())
        lines = lines[:-1]
        if not lines:
            return {}
        try:
            head = json.loads(lines[0])
        except ValueError:
            raise ValueError(f"{self.path} is not a sweep journal; remove it or choose another out") from None
        if not isinstance(head, dict) or head.get("format") != JOURNAL_FORMAT:
            raise ValueError(f"{self.path} is not a sweep journal; remove it or choose another out")
        if head.get("sweep_id") != self.header["sweep_id"]:
            what = "the task description differs" if head.get("task") != self.header["task"] else (
                "the points differ" if head.get("points_id") != self.header["points_id"] else
                "the model, fixed parameters or package version differ")
            raise ValueError(f"{self.path} belongs to a different sweep ({what}); "
                             "remove it or choose another out")
        done: dict[int, dict] = {}
        n = self.header["n_points"]
        corrupt: list[int] = []
        differing: list[int] = []
        duplicates = 0
        for k, ln in enumerate(lines[1:], start=2):
            try:
                rec = json.loads(ln)
                i, res = rec["i"], rec["result"]
            except (ValueError, KeyError, TypeError):
                corrupt.append(k)
                continue
            if not (isinstance(i, int) and not isinstance(i, bool) and 0 <= i < n and isinstance(res, dict)):
                corrupt.append(k)
                continue
            if i in done:  # the first record of a point wins, whatever the order of reading
                duplicates += 1
                if done[i] != res:
                    differing.append(i)
                continue
            done[i] = res
        if corrupt or duplicates:
            what = []
            if corrupt:
                shown = ", ".join(map(str, corrupt[:10])) + (", ..." if len(corrupt) > 10 else "")
                what.append(f"{len(corrupt)} corrupt line(s) skipped (line {shown}); "
                            "their points are recomputed")
            if duplicates:
                what.append(f"{duplicates} duplicate record(s) dropped, the first of each point kept"
                            + (f" ({len(differing)} differed: points {differing[:10]})" if differing else ""))
            warnings.warn(f"{self.path}: " + "; ".join(what), RuntimeWarning, stacklevel=3)
            self._rewrite(lines[0], done)
        return done

    def _rewrite(self, head: bytes, done: dict[int, dict]) -> None:
        """Replace the journal by its header and the good records, atomically."""
        tmp = f"{self.path}.{os.getpid()}.tmp"
        with open(tmp, "wb") as fh:
            fh.write(head + b"\n")
            for i in sorted(done):
                fh.write(json.dumps({"i": i, "result": done[i]}).encode() + b"\n")
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, self.path)
        fsync_dir(os.path.dirname(os.path.abspath(self.path)))

    def append(self, records: Sequence[tuple[int, dict]]) -> None:
        if self._fh is None:
            new = not os.path.exists(self.path) or os.path.getsize(self.path) == 0
            self._fh = open(self.path, "a", encoding="utf-8")
            if new:
                self._fh.write(json.dumps(self.header, sort_keys=True) + "\n")
        for i, res in records:
            self._fh.write(json.dumps({"i": i, "result": res}) + "\n")
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None


def lock_path(out: str | os.PathLike) -> str:
    """The lock file of a sweep writing to ``out``: ``out + ".lock"``."""
    return os.fspath(out) + ".lock"


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class SweepLock:
    """Exclusive right to write one ``out``: a lock file created with ``O_EXCL``.

    The file holds the host name and the PID of its owner.  A lock left by a
    process that no longer runs on this host (killed, say) is taken over; one held
    by a live process, or from another host, refuses the second run with a
    ValueError naming ``out`` and the lock file.
    """

    def __init__(self, out: str):
        self.path = lock_path(out)
        self.out = out
        self.held = False

    def _owner(self) -> tuple[str, int] | None:
        try:
            with open(self.path) as fh:
                host, pid = fh.read().split()
            return host, int(pid)
        except (OSError, ValueError):
            return None

    def acquire(self) -> None:
        me = f"{socket.gethostname()} {os.getpid()}\n"
        for _ in range(3):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                owner = self._owner()
                if owner is not None and owner[0] == socket.gethostname() and not _alive(owner[1]):
                    with contextlib.suppress(FileNotFoundError):
                        os.remove(self.path)  # left by a run that was killed
                    continue
                who = f"process {owner[1]} on {owner[0]}" if owner else "another process"
                raise ValueError(f"out {self.out!r} is being written by {who} (lock file {self.path}); "
                                 "wait for it to finish, or remove the lock file if it is stale") from None
            with os.fdopen(fd, "w") as fh:
                fh.write(me)
            self.held = True
            return
        raise ValueError(f"out {self.out!r}: cannot take the lock file {self.path}")

    def release(self) -> None:
        if self.held:
            with contextlib.suppress(FileNotFoundError):
                os.remove(self.path)
            self.held = False

    def __enter__(self) -> SweepLock:
        self.acquire()
        return self

    def __exit__(self, *exc) -> None:
        self.release()
