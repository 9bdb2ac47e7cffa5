"""``run_sweep``: a task at every point, journaled and resumable, on local threads or Dask."""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import threading
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ..simulate.validate import positive
from .backends import DaskBackend, LocalBackend, connect, is_cluster
from .dataset import build_dataset, check_result, write_dataset
from .describe import canonical, describe_task, import_xarray, package_version, real_number, task_model
from .journal import JOURNAL_FORMAT, Journal, SweepLock, check_out, journal_path
from .plan import make_plan
from .progress import Progress

if TYPE_CHECKING:  # pragma: no cover
    import xarray

__all__ = ["run_sweep"]


def run_sweep(task: Callable[[dict], Mapping[str, float]],
              points: Sequence[Mapping[str, float]] | Mapping[str, Sequence[float]], *,
              out: str | os.PathLike | None = None, scheduler=None, workers: int | None = None,
              progress: bool = True, chunk: int | None = None,
              connect_timeout: float = 5.0) -> xarray.Dataset:
    """Evaluate ``task`` at every parameter point; journaled, resumable, local or on Dask.

    Parameters
    ----------
    task : callable
        ``task(point) -> {name: scalar}``, picklable for Dask (see the module
        docstring for the optional ``model``, ``params``, ``describe`` and
        ``validate`` attributes).  :class:`SimulationTask` and :class:`HopfTask`
        are ready ones.
    points : list of dict, or dict of 1-D arrays
        A list of (full or partial) parameter assignments, or a grid: the
        Cartesian product of ``{"name": values, ...}`` (first name slowest).
    out : path, optional
        NetCDF file for the result.  Finished points go to the journal
        :func:`journal_path` as they complete; a rerun with the same ``out``
        reuses them (and returns an existing complete file without computing).
        The file is written atomically at the end and the journal removed.
        Corrupt journal lines, and lines not matching their checksum (edited),
        are skipped (a warning names them) and their points recomputed; a point
        recorded twice keeps its first record.  A lock file (``out + ".lock"``,
        held with ``fcntl.flock``) refuses a second concurrent run on the same
        ``out``; one left by a killed run is taken over by exactly one new run.
    scheduler : None, dask.distributed.Client, a Dask cluster or str
        None: local threads.  A client, a cluster (``LocalCluster``, ...) or a
        scheduler address ``"tcp://HOST:PORT"`` (for the last two a client is
        created, never made the default one, and closed at the end).
    workers : int, optional
        Local threads (default ``os.cpu_count()``); with a scheduler the
        cluster's workers are used and ``workers`` must be None.
    progress : bool
        Show a progress bar (tqdm) on stderr while the sweep runs; it is only
        drawn when stderr is a terminal.
    chunk : int, optional
        Points per submitted unit of work (journaled when the unit finishes).
        Default 1 locally; on Dask about four units per cluster thread, of at
        most 32 points each.
    connect_timeout : float
        Seconds to reach a scheduler given by address.

    Returns
    -------
    xarray.Dataset
        For a grid: dims and coordinates are the grid parameters; for a list:
        dim ``point``, each varied parameter a coordinate along it (its fixed
        value where a point leaves it out).  One variable per task result
        (float64, int32 for integers, bool).  Attributes: ``model``,
        ``param_<name>`` for every fixed parameter, ``task`` (JSON),
        ``layout``, ``varied`` (JSON), ``codegen_version`` and ``sweep_id`` (a
        hash of all these and the points).  Nothing time-dependent: identical
        sweeps give identical datasets, whatever the scheduler or the number
        of workers.

    Raises
    ------
    ValueError
        Before anything is computed or written: empty points, unknown
        parameter names (named) or invalid values, an unwritable ``out`` (named),
        an ``out`` or journal from a different sweep, bad ``workers``/``chunk``.
        Also when the task returns something other than named scalars.
    ConnectionError
        When the scheduler cannot be reached within ``connect_timeout``.
    Exception
        Whatever the task raises: the sweep stops, finished points stay in the
        journal, and a rerun continues from them.
    """
    lock = SweepLock(check_out(out)) if out is not None else contextlib.nullcontext()
    with lock:
        return _run_sweep(task, points, out=out, scheduler=scheduler, workers=workers, progress=progress,
                          chunk=chunk, connect_timeout=connect_timeout)


def _run_sweep(task, points, *, out, scheduler, workers, progress, chunk, connect_timeout):
    if not callable(task):
        raise ValueError(f"task must be callable, got {type(task).__name__}")
    plan = make_plan(points)
    model = task_model(task)
    base = dict(getattr(task, "params", None) or {})
    validate = getattr(task, "validate", None)
    if model is not None:
        known = model.param_names
        for p in plan.points:
            for k in p:
                if k not in known:
                    raise ValueError(f"unknown parameter {k!r} in points (model {model.name}); "
                                     f"known: {', '.join(known)}")
            model.resolve({**base, **p}, argname="points")
        fixed_all = model.resolve(base)
    else:
        fixed_all = {k: real_number(v, f"task.params[{k!r}]") for k, v in base.items()}
    if callable(validate):
        for p in plan.points:
            validate(dict(p))
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, (int, np.integer))
                                or workers < 1):
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    if chunk is not None and (isinstance(chunk, bool) or not isinstance(chunk, (int, np.integer))
                              or chunk < 1):
        raise ValueError(f"chunk must be a positive integer, got {chunk!r}")
    if scheduler is not None and not isinstance(scheduler, str) and not hasattr(scheduler, "submit") \
            and not is_cluster(scheduler):
        raise ValueError("scheduler must be None, a dask.distributed.Client, a cluster or an address "
                         f"'tcp://HOST:PORT', got {type(scheduler).__name__}")
    if scheduler is not None and workers is not None:
        raise ValueError("workers applies to local runs; with a scheduler the cluster's workers are used")
    connect_timeout = positive(connect_timeout, "connect_timeout")

    desc = json.loads(canonical(describe_task(task)))
    version = package_version()
    fixed = {k: float(v) for k, v in fixed_all.items() if k not in plan.varied}
    points_id = hashlib.sha256(canonical(
        {"layout": plan.layout, "grid": {k: a.tolist() for k, a in plan.grid.items()},
         "points": plan.points if plan.layout == "list" else None}).encode()).hexdigest()
    ident = {"task": desc, "model": model.name if model is not None else None, "fixed": fixed,
             "points": points_id, "version": version}
    sweep_id = hashlib.sha256(canonical(ident).encode()).hexdigest()
    attrs: dict[str, Any] = {}
    if model is not None:
        attrs["model"] = model.name
    for k in sorted(fixed):
        attrs[f"param_{k}"] = fixed[k]
    attrs.update({"task": canonical(desc), "layout": plan.layout, "varied": json.dumps(plan.varied),
                  "codegen_version": version, "sweep_id": sweep_id})

    n = len(plan.points)
    path = journal = None
    done: dict[int, dict] = {}
    if out is not None:
        path = check_out(out)
        journal = Journal(journal_path(path), {"format": JOURNAL_FORMAT, "sweep_id": sweep_id,
                                                "task": desc, "points_id": points_id, "n_points": n})
        if os.path.exists(path):
            xr = import_xarray()
            try:
                existing = xr.load_dataset(path, engine="scipy")
            except Exception:  # any unreadable file is foreign
                raise ValueError(f"out {os.fspath(out)!r} exists and is not a sweep result; remove it "
                                 "or choose another out") from None
            if existing.attrs.get("sweep_id") != sweep_id:
                raise ValueError(f"out {os.fspath(out)!r} holds a different sweep (task or points "
                                 "differ); remove it or choose another out")
            with contextlib.suppress(FileNotFoundError):
                os.remove(journal.path)
            return existing
        done = journal.read()
        for i, res in done.items():
            check_result(res, None, plan.points[i])

    names: list[str] | None = None
    if done:
        names = list(done[min(done)])
        for i, res in done.items():
            check_result(res, names, plan.points[i])
    todo = [i for i in range(n) if i not in done]

    if todo:
        if scheduler is None:
            w = int(workers) if workers is not None else (os.cpu_count() or 1)
            backend = LocalBackend(max(1, min(w, len(todo))))
            size = int(chunk) if chunk is not None else 1
        else:
            client, owned = connect(scheduler, connect_timeout)
            backend = DaskBackend(client, owned)
            size = int(chunk) if chunk is not None else max(1, min(32, len(todo) // (2 * backend.slots)))
        chunks = iter([todo[k:k + size] for k in range(0, len(todo), size)])
        prog = Progress(n, n - len(todo), progress)
        inflight: dict = {}
        lock = threading.Lock()

        def record(idx: list[int], res: list) -> None:
            nonlocal names
            with lock:
                recs = []
                for i, r in zip(idx, res):
                    r = check_result(r, names, plan.points[i])
                    if names is None:
                        names = list(r)
                    done[i] = r
                    recs.append((i, r))
                if journal is not None:
                    journal.append(recs)
                prog.update(len(recs))

        def fill() -> None:
            while len(inflight) < backend.slots:
                idx = next(chunks, None)
                if idx is None:
                    return
                inflight[backend.submit(task, [plan.points[i] for i in idx])] = idx

        try:
            fill()
            while inflight:
                for f in sorted(backend.wait_first(list(inflight)), key=lambda f: inflight[f][0]):
                    idx = inflight.pop(f)
                    record(idx, f.result())
                fill()
        except BaseException:
            # keep what has finished: a rerun continues from the journal
            backend.abort(list(inflight))
            for f, idx in inflight.items():
                if f.done() and not f.cancelled() and f.exception() is None:
                    with contextlib.suppress(Exception):
                        record(idx, f.result())
            raise
        finally:
            if journal is not None:
                journal.close()
            prog.close()
            backend.close()

    names = list(done[0])      # in the order point 0 returned them (deterministic)
    ds = build_dataset(plan, done, names, attrs, fixed_all)
    if path is not None:
        write_dataset(ds, path)  # atomic: a kill leaves no cut file, its temporary is cleaned later
        with contextlib.suppress(FileNotFoundError):
            os.remove(journal.path)
    return ds


# -- bifurcation_sweep -------------------------------------------------------------------


