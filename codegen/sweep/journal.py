"""The journal of a sweep: one fsynced JSON line per finished point, read back on resume.

Each line carries a checksum (``"sum"``: SHA-256 of the point index, its result and
the sweep's identity ``sweep_id``), so a line edited into other valid JSON is caught
as surely as a cut or garbled one.  A bad line (a disk error, an edit) costs only its
point: it is skipped with a warning naming the line and the point recomputed; a point
recorded twice keeps its first record (a warning says when the records differ); the
journal is then rewritten clean.  Journals of format ``codegen-sweep-journal/1``
(written before lines had checksums) are still read: their lines without a checksum
are accepted unverified, with one warning; in a current journal a line without a
checksum is a bad line.

A lock file beside ``out`` keeps a second run off the same ``out`` while the first is
alive: the owner holds an exclusive ``fcntl.flock`` on it for the whole run (the kernel
drops it when the owner dies, however it dies) and writes its host and PID into it for
the messages.  A lock file whose flock is free but that names a live process, or
another host, is refused as held (a run of an earlier version, or a file system where
flock does not reach the other host).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import socket
import warnings
from collections.abc import Sequence

from ..outputs import atomic_write, check_output_file, pid_alive
from ..outputs import fsync_dir as fsync_dir

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None

__all__ = ["JOURNAL_FORMAT", "Journal", "SweepLock", "check_out", "fsync_dir", "journal_path", "line_sum",
           "lock_path"]


JOURNAL_FORMAT = "codegen-sweep-journal/2"
_LEGACY_FORMATS = ("codegen-sweep-journal/1",)   # lines without checksums


JOURNAL_SUFFIX = ".partial.jsonl"


def journal_path(out: str | os.PathLike) -> str:
    """The journal of a sweep writing to ``out``: ``out + ".partial.jsonl"``."""
    return os.fspath(out) + JOURNAL_SUFFIX


def check_out(out) -> str:
    """Absolute path of a sweep's ``out`` (ValueError naming ``out`` when it cannot be written)."""
    return check_output_file(out, "out")


def line_sum(sweep_id: str, i: int, result: dict) -> str:
    """Checksum of one journal record: SHA-256 (32 hex digits) of the sweep, the index and the result."""
    text = json.dumps({"i": i, "result": result, "sweep_id": sweep_id}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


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
        if not isinstance(head, dict) or head.get("format") not in (JOURNAL_FORMAT, *_LEGACY_FORMATS):
            raise ValueError(f"{self.path} is not a sweep journal; remove it or choose another out")
        if head.get("sweep_id") != self.header["sweep_id"]:
            what = "the task description differs" if head.get("task") != self.header["task"] else (
                "the points differ" if head.get("points_id") != self.header["points_id"] else
                "the model, fixed parameters or package version differ")
            raise ValueError(f"{self.path} belongs to a different sweep ({what}); "
                             "remove it or choose another out")
        done: dict[int, dict] = {}
        n = self.header["n_points"]
        legacy = head.get("format") in _LEGACY_FORMATS
        sweep_id = self.header["sweep_id"]
        corrupt: list[int] = []
        mismatched: list[str] = []
        unverified = 0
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
            if "sum" in rec or not legacy:
                if rec.get("sum") != line_sum(sweep_id, i, res):
                    mismatched.append(f"line {k} (point {i})")
                    continue
            else:
                unverified += 1
            done[i] = res
        if unverified:
            warnings.warn(f"{self.path}: {unverified} record(s) of a journal written before lines had "
                          "checksums accepted unverified", RuntimeWarning, stacklevel=3)
        if corrupt or duplicates or mismatched:
            what = []
            if corrupt:
                shown = ", ".join(map(str, corrupt[:10])) + (", ..." if len(corrupt) > 10 else "")
                what.append(f"{len(corrupt)} corrupt line(s) skipped (line {shown}); "
                            "their points are recomputed")
            if mismatched:
                shown = ", ".join(mismatched[:10]) + (", ..." if len(mismatched) > 10 else "")
                what.append(f"{len(mismatched)} line(s) not matching their checksum (edited or corrupted: "
                            f"{shown}) skipped; their points are recomputed")
            if duplicates:
                what.append(f"{duplicates} duplicate record(s) dropped, the first of each point kept"
                            + (f" ({len(differing)} differed: points {differing[:10]})" if differing else ""))
            warnings.warn(f"{self.path}: " + "; ".join(what), RuntimeWarning, stacklevel=3)
            self._rewrite(lines[0], done)
        return done

    def _rewrite(self, head: bytes, done: dict[int, dict]) -> None:
        """Replace the journal by its header and the good records, atomically."""
        with atomic_write(self.path, "wb") as fh:
            fh.write(head + b"\n")
            for i in sorted(done):
                fh.write(self._line(i, done[i]).encode() + b"\n")

    def _line(self, i: int, res: dict) -> str:
        return json.dumps({"i": i, "result": res, "sum": line_sum(self.header["sweep_id"], i, res)})

    def append(self, records: Sequence[tuple[int, dict]]) -> None:
        if self._fh is None:
            new = not os.path.exists(self.path) or os.path.getsize(self.path) == 0
            self._fh = open(self.path, "a", encoding="utf-8")
            if new:
                self._fh.write(json.dumps(self.header, sort_keys=True) + "\n")
        for i, res in records:
            self._fh.write(self._line(i, res) + "\n")
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None


def lock_path(out: str | os.PathLike) -> str:
    """The lock file of a sweep writing to ``out``: ``out + ".lock"``."""
    return os.fspath(out) + ".lock"


class SweepLock:
    """Exclusive right to write one ``out``: an ``fcntl.flock`` held on ``out + ".lock"``.

    The file holds the host name and the PID of its owner.  The flock is what decides:
    two runs that find the same stale lock (its owner killed) both try a non-blocking
    flock on it and exactly one gets it; the lock is released by removing the file while
    still holding the flock, and a run that locked a file already removed (its inode is
    no longer the one at the path) starts over.  A lock held by a live process, or
    naming a live process or another host (a run of an earlier version, or a file system
    where flock does not reach the other host), refuses the second run with a
    ValueError naming ``out`` and the lock file.
    """

    def __init__(self, out: str):
        self.path = lock_path(out)
        self.out = out
        self.held = False
        self._fd: int | None = None

    def _owner(self, fd: int | None = None) -> tuple[str, int] | None:
        try:
            if fd is None:
                with open(self.path) as fh:
                    text = fh.read()
            else:
                os.lseek(fd, 0, os.SEEK_SET)
                text = os.read(fd, 4096).decode()
            host, pid = text.split()
            return host, int(pid)
        except (OSError, ValueError, UnicodeDecodeError):
            return None

    def _refuse(self, owner: tuple[str, int] | None) -> ValueError:
        who = f"process {owner[1]} on {owner[0]}" if owner else "another process"
        return ValueError(f"out {self.out!r} is being written by {who} (lock file {self.path}); "
                          "wait for it to finish, or remove the lock file if it is stale")

    def acquire(self) -> None:
        host, me = socket.gethostname(), os.getpid()
        if fcntl is None:  # pragma: no cover - not POSIX
            raise ValueError("out: sweep locks need fcntl.flock (POSIX)")
        for _ in range(20):
            fd = os.open(self.path, os.O_CREAT | os.O_RDWR, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                owner = self._owner(fd)
                os.close(fd)
                raise self._refuse(owner) from None
            try:
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:
                same = False
            if not same:  # removed by its owner between our open and our flock: start over
                os.close(fd)
                continue
            owner = self._owner(fd)
            if owner is not None and owner != (host, me) and (owner[0] != host or pid_alive(owner[1])):
                os.close(fd)
                raise self._refuse(owner)
            # free, new, or left by a run that was killed: ours now
            os.ftruncate(fd, 0)
            os.lseek(fd, 0, os.SEEK_SET)
            os.write(fd, f"{host} {me}\n".encode())
            os.fsync(fd)
            self._fd, self.held = fd, True
            return
        raise ValueError(f"out {self.out!r}: cannot take the lock file {self.path}")

    def release(self) -> None:
        if self.held:
            with contextlib.suppress(FileNotFoundError):
                os.remove(self.path)  # while the flock is held: no one can take this inode meanwhile
            os.close(self._fd)
            self._fd, self.held = None, False

    def __enter__(self) -> SweepLock:
        self.acquire()
        return self

    def __exit__(self, *exc) -> None:
        self.release()
