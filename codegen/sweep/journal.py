"""The journal of a sweep: one fsynced JSON line per finished point, read back on resume."""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Sequence

from ..outputs import check_output_file

__all__ = ["JOURNAL_FORMAT", "Journal", "check_out", "fsync_dir", "journal_path"]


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
        for k, ln in enumerate(lines[1:], start=2):
            try:
                rec = json.loads(ln)
                i, res = rec["i"], rec["result"]
            except (ValueError, KeyError, TypeError):
                raise ValueError(f"{self.path}: line {k} is corrupt; remove the journal to recompute") \
                    from None
            if not (isinstance(i, int) and 0 <= i < n and isinstance(res, dict)):
                raise ValueError(f"{self.path}: line {k} is corrupt; remove the journal to recompute")
            done[i] = res
        return done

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
