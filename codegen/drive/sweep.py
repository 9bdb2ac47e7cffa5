"""Parameter sweeps: tasks over a grid or a list of points, journaled, resumable, local or on Dask.

:func:`run_sweep` turns parameter points into calls ``task(point) -> {name: scalar}``
and collects the results into a self-describing :class:`xarray.Dataset`.  Points
run on local threads by default (the compiled integrator releases the GIL, so
threads run in parallel and give results identical to serial calls) or on a
Dask cluster.  With ``out=`` every finished point is appended to a journal
(``out + ".partial.jsonl"``, one JSON line per point, flushed and fsynced); a
rerun with the same ``out`` reads the finished points back instead of
recomputing them, and the complete NetCDF file replaces the journal
atomically at the end.

The task protocol
-----------------
A task is any picklable callable ``task(point: dict) -> dict[str, scalar]``
(scalars: ``float``, ``int`` or ``bool``; every point must return the same
names).  Optional attributes make the sweep self-describing and validated:

``model``
    A model name (or :class:`~codegen.model.DDEModel`): point names are
    checked against ``model.param_names`` and values validated by
    ``model.resolve`` before anything runs; the dataset records the model name
    and every fixed parameter value.
``params``
    Fixed parameter overrides that the task applies under each point.
``describe()``
    A JSON-serialisable description of the task; it identifies the sweep in
    the journal and in the dataset.  Without it, a dataclass is described by
    its fields, a function by its qualified name, anything else by ``repr``.
``validate(point)``
    Extra checks, called for every point before anything runs.

:class:`SimulationTask` (amplitudes of a simulation from the equilibrium plus a
perturbation) and :class:`HopfTask` (Hopf points along a parameter) are ready
tasks.  :func:`bifurcation_sweep` is the sequential counterpart: numerical
continuation of the attractor in one parameter, up and down, showing
hysteresis where a stable equilibrium and a cycle coexist.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import hashlib
import itertools
import json
import math
import numbers
import os
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor
from concurrent.futures import wait as _futures_wait
from typing import TYPE_CHECKING, Any

import numpy as np

from ..model import DDEModel
from .integrate import METHODS, _as_model, _positive, integrate

if TYPE_CHECKING:  # pragma: no cover
    import xarray

__all__ = ["HopfTask", "SimulationTask", "bifurcation_sweep", "journal_path", "run_sweep"]

_JOURNAL_FORMAT = "codegen-sweep-journal/1"
_JOURNAL_SUFFIX = ".partial.jsonl"


# -- helpers shared by the tasks and bifurcation_sweep ---------------------------------

def _package_version() -> str:
    from importlib.metadata import PackageNotFoundError, version
    try:
        return version("codegen")
    except PackageNotFoundError:  # pragma: no cover - running from a bare checkout
        return "unknown"


def _import_xarray():
    try:
        import xarray as xr
    except ImportError:  # pragma: no cover - depends on the environment
        raise ImportError("sweeps return xarray Datasets: pip install 'codegen[dask]' "
                          "(or pip install xarray)") from None
    return xr


def _state_offsets(model: DDEModel, perturb: Mapping[str, float] | None, name: str) -> np.ndarray:
    d = np.zeros(model.n)
    for k, v in (perturb or {}).items():
        if k not in model.states:
            raise ValueError(f"{name}: unknown state {k!r}; states: {', '.join(model.states)}")
        try:
            d[model.states.index(k)] = float(v)
        except (TypeError, ValueError):
            raise ValueError(f"{name}[{k!r}] must be a number, got {v!r}") from None
    if not np.all(np.isfinite(d)):
        raise ValueError(f"{name} must be finite")
    return d


def _upward_period(t: np.ndarray, x: np.ndarray) -> float:
    """Mean period from the upward zero crossings of ``x - mean(x)`` (NaN if fewer than two)."""
    if len(x) < 3:
        return math.nan
    mean = float(np.mean(x))
    if float(np.ptp(x)) <= 1e-9 * max(1.0, abs(mean)):
        return math.nan
    d = x - mean
    k = np.nonzero((d[:-1] < 0) & (d[1:] >= 0))[0]
    if len(k) < 2:
        return math.nan
    tc = t[k] - d[k] * (t[k + 1] - t[k]) / (d[k + 1] - d[k])
    return float((tc[-1] - tc[0]) / (len(tc) - 1))


def _window_measures(t: np.ndarray, x: np.ndarray, dx: np.ndarray | None,
                     v_b: float | None) -> dict[str, float]:
    """Peak-to-peak of x, max |x'|, stick fraction (``v_b - x' <= 0``) and period over samples."""
    if len(t) == 0:
        return {"ptp_x": math.nan, "max_abs_v": math.nan, "stick_fraction": math.nan,
                "period": math.nan}
    ok = dx is not None
    return {
        "ptp_x": float(np.ptp(x)),
        "max_abs_v": float(np.max(np.abs(dx))) if ok else math.nan,
        "stick_fraction": float(np.mean(v_b - dx <= 0.0)) if ok and v_b is not None else math.nan,
        "period": _upward_period(t, x),
    }


def _window_times(t0: float, t1: float, dt: float) -> np.ndarray:
    n = max(2, int(math.ceil((t1 - t0) / dt - 1e-9)) + 1)
    return np.linspace(t0, t1, n)


def _dense_eval(sol, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Values and time derivatives (each shape (n, len(t))) of a dense solution."""
    tt = np.clip(np.asarray(t, dtype=float), sol.t_min, sol.t_max)
    i = np.clip(np.searchsorted(sol.t, tt, side="right") - 1, 0, len(sol.t) - 1)
    theta = (tt - sol.t[i]) / sol.h[i]
    c = sol.c[i]
    y = c[:, -1, :].copy()
    dy = np.zeros_like(y)
    for j in range(c.shape[1] - 2, -1, -1):       # Horner for the value and its derivative
        dy = dy * theta[:, None] + y
        y = y * theta[:, None] + c[:, j, :]
    dy /= sol.h[i][:, None]
    return y.T, dy.T


# -- ready tasks ------------------------------------------------------------------------

@dataclasses.dataclass
class SimulationTask:
    """Simulate from the equilibrium plus a perturbation; measure the late oscillation.

    ``task(point)`` integrates ``model`` at ``params`` overridden by ``point`` over
    ``(0, t_end)`` from the constant past ``u* + perturb`` (``u*`` the
    equilibrium) and samples the last ``window`` time units every ``dt_eval``.

    Parameters
    ----------
    model : str or DDEModel
        Model name (``friction_lugre`` by default).
    params : mapping
        Fixed parameter overrides; each point overrides them in turn.
    t_end : float
        Integration time.
    perturb : mapping
        Offsets added to the equilibrium, by state name.
    window : float
        Length of the measured window ``[t_end - window, t_end]``.
    rtol, atol : float
        Integrator tolerances.
    method : str
        Integrator method (see :func:`codegen.integrate`).
    dt_eval : float
        Sample spacing over the window.

    Notes
    -----
    A call returns a dict over the window: ``ptp_x`` (peak-to-peak of the
    first state), ``max_abs_v`` (max ``|v|``, NaN without a state ``v``),
    ``stick_fraction`` (fraction of samples with relative velocity
    ``v_b - v <= 0``, NaN without ``v`` or ``v_b``), ``period`` (mean spacing
    of the upward crossings of the mean; NaN with fewer than two, so make the
    window a few periods long), ``status`` (integrator status, 0 on success;
    on failure the measures use the samples reached, NaN if none).
    """

    model: str | DDEModel = "friction_lugre"
    params: Mapping[str, float] = dataclasses.field(default_factory=dict)
    t_end: float = 100.0
    perturb: Mapping[str, float] = dataclasses.field(default_factory=lambda: {"x": 1.0})
    window: float = 50.0
    rtol: float = 1e-6
    atol: float = 1e-9
    method: str = "auto"
    dt_eval: float = 0.01

    def __post_init__(self):
        m = _as_model(self.model)
        self.params = dict(self.params)
        m.resolve(self.params)
        self.t_end = _positive(self.t_end, "t_end")
        self.window = _positive(self.window, "window")
        if self.window > self.t_end:
            raise ValueError(f"window must be <= t_end, got window={self.window}, t_end={self.t_end}")
        self.dt_eval = _positive(self.dt_eval, "dt_eval")
        self.rtol = _positive(self.rtol, "rtol")
        self.atol = _positive(self.atol, "atol")
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {', '.join(METHODS)}, got {self.method!r}")
        self.perturb = dict(self.perturb)
        _state_offsets(m, self.perturb, "perturb")

    @property
    def model_name(self) -> str:
        return self.model.name if isinstance(self.model, DDEModel) else str(self.model)

    def describe(self) -> dict:
        """JSON-serialisable description (identifies the sweep)."""
        return {"task": "SimulationTask", "model": self.model_name,
                "params": {k: float(v) for k, v in sorted(self.params.items())},
                "t_end": self.t_end, "perturb": {k: float(v) for k, v in sorted(self.perturb.items())},
                "window": self.window, "rtol": float(self.rtol), "atol": float(self.atol),
                "method": self.method, "dt_eval": self.dt_eval}

    def __call__(self, point: Mapping[str, float]) -> dict[str, float]:
        from .equilibrium import equilibrium
        m = _as_model(self.model)
        vals = m.resolve({**self.params, **point})
        u0 = equilibrium(m, vals) + _state_offsets(m, self.perturb, "perturb")
        te = _window_times(self.t_end - self.window, self.t_end, self.dt_eval)
        r = integrate(m, vals, (0.0, self.t_end), u0, method=self.method, rtol=self.rtol,
                      atol=self.atol, t_eval=te)
        v = r.y[m.states.index("v")] if "v" in m.states else None
        out = _window_measures(r.t, r.y[0], v, vals.get("v_b"))
        out["status"] = int(r.status)
        return out


@dataclasses.dataclass
class HopfTask:
    """Hopf points of the equilibrium along one parameter, at each sweep point.

    Parameters
    ----------
    model : str or DDEModel
    vary : str
        The parameter searched (must not be swept).
    bounds : (lo, hi)
        Search interval of ``vary``.
    params : mapping
        Fixed parameter overrides; each point overrides them in turn.
    grid : int
        Initial grid of the search (see :func:`codegen.drive.stability.hopf_points`).

    Notes
    -----
    A call returns a dict: ``n_hopf`` (number of Hopf points in ``bounds``),
    ``first_value`` and ``first_omega`` (the lowest one's parameter value and
    frequency, NaN if none), ``first_crossing`` (+1 when the pair enters the
    right half-plane as ``vary`` increases, -1 otherwise, 0 if none).
    """

    model: str | DDEModel
    vary: str
    bounds: Sequence[float]
    params: Mapping[str, float] = dataclasses.field(default_factory=dict)
    grid: int = 400

    def __post_init__(self):
        m = _as_model(self.model)
        if self.vary not in m.param_names:
            raise ValueError(f"unknown parameter {self.vary!r} for vary; known: {', '.join(m.param_names)}")
        self.bounds = tuple(float(b) for b in self.bounds)
        if len(self.bounds) != 2 or not self.bounds[0] < self.bounds[1]:
            raise ValueError(f"bounds must be (lo, hi) with lo < hi, got {self.bounds}")
        self.params = dict(self.params)
        m.resolve(self.params)

    @property
    def model_name(self) -> str:
        return self.model.name if isinstance(self.model, DDEModel) else str(self.model)

    def describe(self) -> dict:
        """JSON-serialisable description (identifies the sweep)."""
        return {"task": "HopfTask", "model": self.model_name, "vary": self.vary,
                "bounds": list(self.bounds), "grid": int(self.grid),
                "params": {k: float(v) for k, v in sorted(self.params.items())}}

    def validate(self, point: Mapping[str, float]) -> None:
        """A sweep point may not set the searched parameter."""
        if self.vary in point:
            raise ValueError(f"parameter {self.vary!r} is searched by HopfTask and cannot be swept")

    def __call__(self, point: Mapping[str, float]) -> dict[str, float]:
        from .stability import hopf_points
        self.validate(point)
        pts = hopf_points(_as_model(self.model), {**self.params, **point}, self.vary, self.bounds,
                          grid=self.grid)
        first = pts[0] if pts else None
        return {"n_hopf": len(pts),
                "first_value": float(first.value) if first else math.nan,
                "first_omega": float(first.omega) if first else math.nan,
                "first_crossing": (1 if first.crossing == "+" else -1) if first else 0}


# -- points, descriptions ---------------------------------------------------------------

def _describe(task: Callable) -> Any:
    """JSON-able description of a task (deterministic across processes)."""
    describe = getattr(task, "describe", None)
    if callable(describe):
        return describe()
    if dataclasses.is_dataclass(task) and not isinstance(task, type):
        d = {f.name: getattr(task, f.name) for f in dataclasses.fields(task)}
        return {"type": f"{type(task).__module__}.{type(task).__qualname__}", **d}
    if isinstance(task, functools.partial):
        return {"partial": _describe(task.func), "args": list(task.args), "keywords": task.keywords}
    qn = getattr(task, "__qualname__", None)
    if qn is not None and callable(task):
        return {"function": f"{getattr(task, '__module__', '')}.{qn}"}
    r = repr(task)
    tname = f"{type(task).__module__}.{type(task).__qualname__}"
    return {"type": tname} if " at 0x" in r else {"type": tname, "repr": r}


def _json_default(o):
    if isinstance(o, DDEModel):
        return o.name
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Mapping):
        return dict(o)
    if isinstance(o, (set, frozenset)):
        return sorted(o)
    return repr(o)


def _canonical(obj) -> str:
    return json.dumps(obj, sort_keys=True, default=_json_default, separators=(",", ":"))


def _real(v, what: str) -> float:
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, (numbers.Real, np.number)):
        raise ValueError(f"{what} must be a real number, got {v!r}")
    fv = float(v)
    if not math.isfinite(fv):
        raise ValueError(f"{what} must be finite, got {v!r}")
    return fv


def _task_model(task) -> DDEModel | None:
    m = getattr(task, "model", None)
    if m is None:
        return None
    if not isinstance(m, (str, DDEModel)):
        raise ValueError(f"task.model must be a model name or a DDEModel, got {type(m).__name__}")
    return _as_model(m)


@dataclasses.dataclass
class _Plan:
    layout: str                       # "grid" or "list"
    points: list[dict[str, float]]
    varied: list[str]
    grid: dict[str, np.ndarray]       # grid layout: coordinate arrays


def _plan(points) -> _Plan:
    if isinstance(points, Mapping):
        if not points:
            raise ValueError("points: the grid is empty (give at least one parameter with values)")
        grid: dict[str, np.ndarray] = {}
        for k, vs in points.items():
            if not isinstance(k, str):
                raise ValueError(f"points: grid names must be strings, got {k!r}")
            try:
                a = np.asarray(vs, dtype=float)
            except (TypeError, ValueError):
                raise ValueError(f"points: grid values of {k!r} must be real numbers") from None
            if a.ndim != 1:
                raise ValueError(f"points: grid values of {k!r} must be a 1-D array, got shape {a.shape}")
            if a.size == 0:
                raise ValueError(f"points: the grid is empty (no values for {k!r})")
            if not np.all(np.isfinite(a)):
                raise ValueError(f"points: grid values of {k!r} must be finite")
            if len(np.unique(a)) != a.size:
                raise ValueError(f"points: grid values of {k!r} must be distinct")
            grid[k] = a
        names = list(grid)
        pts = [dict(zip(names, map(float, combo))) for combo in itertools.product(*grid.values())]
        return _Plan("grid", pts, names, grid)
    if isinstance(points, (str, bytes)) or not isinstance(points, Iterable):
        raise ValueError("points must be a list of parameter dicts or a dict of 1-D arrays (a grid)")
    pts = []
    for i, p in enumerate(points):
        if not isinstance(p, Mapping):
            raise ValueError(f"points[{i}] must be a dict of parameter values, got {type(p).__name__}")
        q = {}
        for k, v in p.items():
            if not isinstance(k, str):
                raise ValueError(f"points[{i}]: parameter names must be strings, got {k!r}")
            q[k] = _real(v, f"points[{i}][{k!r}]")
        pts.append(q)
    if not pts:
        raise ValueError("points: the list of points is empty")
    varied = []
    for p in pts:
        varied.extend(k for k in p if k not in varied)
    return _Plan("list", pts, varied, {})


def journal_path(out: str | os.PathLike) -> str:
    """The journal of a sweep writing to ``out``: ``out + ".partial.jsonl"``."""
    return os.fspath(out) + _JOURNAL_SUFFIX


def _check_out(out) -> str:
    try:
        name = os.fspath(out)
    except TypeError:
        raise ValueError(f"out must be a path, got {out!r}") from None
    path = os.path.abspath(name)
    folder = os.path.dirname(path)
    if os.path.isdir(path):
        raise ValueError(f"out {name!r} is a directory; give a file path")
    if not os.path.isdir(folder):
        raise ValueError(f"out {name!r}: the folder {folder!r} does not exist or is not a directory")
    try:
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".sweep-probe-")
        os.close(fd)
        os.remove(probe)
    except OSError as e:
        raise ValueError(f"out {name!r}: the folder {folder!r} is not writable ({e.strerror})") from None
    return path


def _fsync_dir(folder: str) -> None:
    if os.name != "posix":  # pragma: no cover
        return
    with contextlib.suppress(OSError):
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _scalar(v, name: str):
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (numbers.Integral, np.integer)):
        return int(v)
    if isinstance(v, (numbers.Real, np.floating)):
        return float(v)
    raise ValueError(f"task result {name!r} must be a real scalar (float, int or bool), got {v!r}")


# -- the journal ----------------------------------------------------------------------

class _Journal:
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
        if not isinstance(head, dict) or head.get("format") != _JOURNAL_FORMAT:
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


# -- progress ---------------------------------------------------------------------------

class _Progress:
    """A progress line on stderr about every ``interval`` seconds once a sweep runs that long."""

    def __init__(self, total: int, done: int, enabled: bool, interval: float = 1.0, stream=None):
        self.total, self.done, self.start_done = total, done, done
        self.enabled, self.interval = enabled, interval
        self.stream = stream if stream is not None else sys.stderr
        self.t0 = self.last = time.monotonic()
        self.printed = False

    def _line(self, now: float) -> str:
        el = max(now - self.t0, 1e-9)
        rate = (self.done - self.start_done) / el
        left = ""
        if rate > 0 and self.done < self.total:
            left = f", ~{(self.total - self.done) / rate:.0f} s left"
        return (f"sweep: {self.done}/{self.total} points ({100.0 * self.done / self.total:.0f}%), "
                f"{rate:.3g} points/s{left}")

    def update(self, n: int) -> None:
        self.done += n
        now = time.monotonic()
        if self.enabled and now - self.last >= self.interval:
            self.last = now
            self.printed = True
            tty = getattr(self.stream, "isatty", lambda: False)()
            self.stream.write(("\r" if tty else "") + self._line(now) + ("" if tty else "\n"))
            self.stream.flush()

    def close(self) -> None:
        if self.enabled and self.printed:
            tty = getattr(self.stream, "isatty", lambda: False)()
            self.stream.write(("\r" if tty else "") + self._line(time.monotonic()) + "\n")
            self.stream.flush()


# -- backends ---------------------------------------------------------------------------

def _run_chunk(task: Callable, points: list[dict]) -> list[dict]:
    """Evaluate ``task`` at each point (the unit of work sent to a thread or a Dask worker)."""
    return [task(dict(p)) for p in points]


class _LocalBackend:
    def __init__(self, workers: int):
        self.pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="sweep")
        self.slots = 2 * workers

    def submit(self, task, pts):
        return self.pool.submit(_run_chunk, task, pts)

    def wait_first(self, futures):
        done, _ = _futures_wait(futures, return_when=FIRST_COMPLETED)
        return done

    def abort(self, futures):
        """Cancel what has not started; wait for the running chunks (they cannot be stopped)."""
        for f in futures:
            f.cancel()
        _futures_wait(futures)

    def close(self):
        self.pool.shutdown(wait=True, cancel_futures=True)


class _DaskBackend:
    def __init__(self, client, owned: bool):
        self.client, self.owned = client, owned
        nthreads = sum(client.nthreads().values()) if hasattr(client, "nthreads") else 1
        self.slots = max(2, 2 * nthreads)

    def submit(self, task, pts):
        return self.client.submit(_run_chunk, task, pts, pure=False)

    def wait_first(self, futures):
        from dask.distributed import wait
        return wait(futures, return_when="FIRST_COMPLETED").done

    def abort(self, futures):
        for f in futures:
            if not f.done():
                f.cancel()

    def close(self):
        if self.owned:
            self.client.close()


def _connect(scheduler, timeout: float):
    try:
        from dask.distributed import Client
    except ImportError:
        raise ImportError("a Dask scheduler needs dask.distributed: pip install 'codegen[dask]'") from None
    if isinstance(scheduler, Client):
        return scheduler, False
    if not isinstance(scheduler, str):
        raise ValueError("scheduler must be None, a dask.distributed.Client or an address "
                         f"'tcp://HOST:PORT', got {type(scheduler).__name__}")
    try:
        client = Client(scheduler, timeout=timeout, set_as_default=False)
    except Exception as e:  # any failure to connect is reported the same way
        raise ConnectionError(f"cannot connect to the Dask scheduler {scheduler!r} within "
                              f"{timeout:g} s: {type(e).__name__}: {e}") from None
    return client, True


# -- the dataset --------------------------------------------------------------------------

def _column(values: list):
    if all(isinstance(v, bool) for v in values):
        return np.array(values, dtype=bool)
    if all(isinstance(v, int) and not isinstance(v, bool) for v in values) and \
            all(-2 ** 31 <= v < 2 ** 31 for v in values):
        return np.array(values, dtype=np.int32)          # NetCDF 3 has no 64-bit integers
    return np.array([float(v) for v in values], dtype=np.float64)


def _build_dataset(plan: _Plan, results: dict[int, dict], names: list[str], attrs: dict,
                   fixed_base: dict[str, float]):
    xr = _import_xarray()
    n = len(plan.points)
    cols = {k: _column([results[i][k] for i in range(n)]) for k in names}
    if plan.layout == "grid":
        dims = tuple(plan.varied)
        shape = tuple(len(plan.grid[k]) for k in dims)
        coords = {k: (k, plan.grid[k].astype(np.float64)) for k in dims}
        data = {k: (dims, c.reshape(shape)) for k, c in cols.items()}
    else:
        coords = {k: ("point", np.array([p.get(k, fixed_base.get(k, math.nan)) for p in plan.points],
                                        dtype=np.float64)) for k in plan.varied}
        data = {k: (("point",), c) for k, c in cols.items()}
    clash = set(coords) & set(data)
    if clash:
        raise ValueError(f"task result names clash with swept parameters: {', '.join(sorted(clash))}")
    return xr.Dataset(data, coords=coords, attrs=attrs)


def _check_result(res, names: list[str] | None, point: dict) -> dict:
    if not isinstance(res, Mapping) or not res:
        raise ValueError(f"the task must return a non-empty dict of named scalars, got {res!r} "
                         f"at point {point}")
    out = {}
    for k, v in res.items():
        if not isinstance(k, str):
            raise ValueError(f"task result names must be strings, got {k!r}")
        out[k] = _scalar(v, k)
    if names is not None and sorted(out) != sorted(names):
        raise ValueError(f"the task returned results {sorted(out)} at point {point}, "
                         f"but {sorted(names)} elsewhere")
    return out


# -- run_sweep --------------------------------------------------------------------------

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
    scheduler : None, dask.distributed.Client or str
        None: local threads.  A client, or a scheduler address
        ``"tcp://HOST:PORT"`` (a client is created, and closed at the end).
    workers : int, optional
        Local threads (default ``os.cpu_count()``); with a scheduler the
        cluster's workers are used and ``workers`` must be None.
    progress : bool
        Print a progress line on stderr about every second while a sweep runs
        for longer than a second.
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
    if not callable(task):
        raise ValueError(f"task must be callable, got {type(task).__name__}")
    plan = _plan(points)
    model = _task_model(task)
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
        fixed_all = {k: _real(v, f"task.params[{k!r}]") for k, v in base.items()}
    if callable(validate):
        for p in plan.points:
            validate(dict(p))
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, (int, np.integer))
                                or workers < 1):
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    if chunk is not None and (isinstance(chunk, bool) or not isinstance(chunk, (int, np.integer))
                              or chunk < 1):
        raise ValueError(f"chunk must be a positive integer, got {chunk!r}")
    if scheduler is not None and not isinstance(scheduler, str) and not hasattr(scheduler, "submit"):
        raise ValueError("scheduler must be None, a dask.distributed.Client or an address "
                         f"'tcp://HOST:PORT', got {type(scheduler).__name__}")
    if scheduler is not None and workers is not None:
        raise ValueError("workers applies to local runs; with a scheduler the cluster's workers are used")
    connect_timeout = _positive(connect_timeout, "connect_timeout")

    desc = json.loads(_canonical(_describe(task)))
    version = _package_version()
    fixed = {k: float(v) for k, v in fixed_all.items() if k not in plan.varied}
    points_id = hashlib.sha256(_canonical(
        {"layout": plan.layout, "grid": {k: a.tolist() for k, a in plan.grid.items()},
         "points": plan.points if plan.layout == "list" else None}).encode()).hexdigest()
    ident = {"task": desc, "model": model.name if model is not None else None, "fixed": fixed,
             "points": points_id, "version": version}
    sweep_id = hashlib.sha256(_canonical(ident).encode()).hexdigest()
    attrs: dict[str, Any] = {}
    if model is not None:
        attrs["model"] = model.name
    for k in sorted(fixed):
        attrs[f"param_{k}"] = fixed[k]
    attrs.update({"task": _canonical(desc), "layout": plan.layout, "varied": json.dumps(plan.varied),
                  "codegen_version": version, "sweep_id": sweep_id})

    n = len(plan.points)
    path = journal = None
    done: dict[int, dict] = {}
    if out is not None:
        path = _check_out(out)
        journal = _Journal(journal_path(path), {"format": _JOURNAL_FORMAT, "sweep_id": sweep_id,
                                                "task": desc, "points_id": points_id, "n_points": n})
        if os.path.exists(path):
            xr = _import_xarray()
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
            _check_result(res, None, plan.points[i])

    names: list[str] | None = None
    if done:
        names = list(done[min(done)])
        for i, res in done.items():
            _check_result(res, names, plan.points[i])
    todo = [i for i in range(n) if i not in done]

    if todo:
        if scheduler is None:
            w = int(workers) if workers is not None else (os.cpu_count() or 1)
            backend = _LocalBackend(max(1, min(w, len(todo))))
            size = int(chunk) if chunk is not None else 1
        else:
            client, owned = _connect(scheduler, connect_timeout)
            backend = _DaskBackend(client, owned)
            size = int(chunk) if chunk is not None else max(1, min(32, len(todo) // (2 * backend.slots)))
        chunks = iter([todo[k:k + size] for k in range(0, len(todo), size)])
        prog = _Progress(n, n - len(todo), progress)
        inflight: dict = {}
        lock = threading.Lock()

        def record(idx: list[int], res: list) -> None:
            nonlocal names
            with lock:
                recs = []
                for i, r in zip(idx, res):
                    r = _check_result(r, names, plan.points[i])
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
    ds = _build_dataset(plan, done, names, attrs, fixed_all)
    if path is not None:
        folder = os.path.dirname(path)
        tmp = f"{path}.{os.getpid()}-{threading.get_ident()}.tmp"
        try:
            ds.to_netcdf(tmp, engine="scipy")
            with open(tmp, "rb+") as fh:
                os.fsync(fh.fileno())
            os.replace(tmp, path)
        except BaseException:
            with contextlib.suppress(OSError):
                os.remove(tmp)
            raise
        _fsync_dir(folder)
        with contextlib.suppress(FileNotFoundError):
            os.remove(journal.path)
    return ds


# -- bifurcation_sweep -------------------------------------------------------------------

def _tail_history(sol, t_end: float, tau: float, dt: float):
    """Samples ``(ts, ys, dys)`` of the last ``tau`` time units, shifted to end at t = 0."""
    ts = _window_times(-tau, 0.0, dt)
    y, dy = _dense_eval(sol, ts + t_end)
    return ts, y, dy


def _continue_point(m: DDEModel, vals: dict, history, *, t_settle: float, t_max: float,
                    window: float, tol: float, amp_tol: float, rtol: float, atol: float,
                    method: str, dt_eval: float, dt_hist: float) -> tuple[dict, Any]:
    """One point of a continuation: settle, then windows until the amplitude converges."""
    tau = max((vals[d] for d in m.delays), default=0.0)
    t_used = 0.0
    hist = history

    def run(length: float):
        nonlocal hist, t_used
        r = integrate(m, vals, (0.0, length), hist, method=method, rtol=rtol, atol=atol,
                      dense_output=True)
        t_used += length
        if r.status != 0 or r.sol is None or not len(r.sol.t):
            return r, None
        hist = _tail_history(r.sol, length, tau, dt_hist) if tau > 0 else r.y_final.copy()
        return r, r.sol

    def fail(r):
        res = _window_measures(np.zeros(0), np.zeros(0), None, None)
        res.update(capped=False, t_used=t_used, status=int(r.status))
        return res, None

    if t_settle > 0:
        r, _ = run(t_settle)
        if r.status != 0:
            return fail(r)
    prev = None
    v_b = vals.get("v_b")
    while True:
        r, sol = run(window)
        if r.status != 0:
            return fail(r)
        ts = _window_times(0.0, window, dt_eval)
        y, dy = _dense_eval(sol, ts)
        meas = _window_measures(ts, y[0], dy[0], v_b)
        a = meas["ptp_x"]
        converged = prev is not None and (max(a, prev) <= amp_tol or abs(a - prev) <= tol * max(a, prev))
        capped = not converged and t_used + window > t_max * (1 + 1e-12)
        if converged or capped:
            meas.update(capped=bool(capped), t_used=t_used, status=0)
            return meas, hist
        prev = a


def _segment_count(segments, n: int, parallel: bool) -> int:
    if segments is None:
        return 1 if not parallel else max(1, min(n, max(4, round(n / 25))))
    if not isinstance(segments, int) or isinstance(segments, bool) or not 1 <= segments <= n:
        raise ValueError(f"segments must be an integer in [1, {n}] (the number of values), got {segments!r}")
    return segments


def _run_segments(m: DDEModel, all_vals: list[dict], pert: np.ndarray, dirs: list[str], nseg: int,
                  workers: int, opts: dict) -> list[list[dict]]:
    """Both directions as coarse chains through the segment starts plus segments (see bifurcation_sweep)."""
    from .equilibrium import equilibrium

    n = len(all_vals)
    starts = [round(k * n / nseg) for k in range(nseg)] + [n]
    rows = {d: [None] * n for d in dirs}

    def order(d: str) -> list[int]:
        return list(range(n)) if d == "up" else list(range(n - 1, -1, -1))

    def chain(d: str, positions: range, hist) -> None:
        """Sequential continuation over order(d)[positions], from hist (None: equilibrium + perturb)."""
        idx = order(d)
        for pos in positions:
            j = idx[pos]
            if hist is None:
                hist = equilibrium(m, all_vals[j]) + pert
            res, hist = _continue_point(m, all_vals[j], hist, **opts)
            rows[d][j] = res

    def coarse(d: str, submit) -> None:
        idx = order(d)
        hist = None
        for k in range(nseg):
            j = idx[starts[k]]
            if hist is None:
                hist = equilibrium(m, all_vals[j]) + pert
            res, hist = _continue_point(m, all_vals[j], hist, **opts)
            rows[d][j] = res
            submit(chain, d, range(starts[k] + 1, starts[k + 1]), hist)

    if workers == 1:
        for d in dirs:
            coarse(d, lambda fn, *a: fn(*a))
    else:
        with ThreadPoolExecutor(max_workers=workers, thread_name_prefix="bifurcation") as pool:
            futures = []

            def submit(fn, *a):
                futures.append(pool.submit(fn, *a))

            heads = [pool.submit(coarse, d, submit) for d in dirs]
            for f in heads:
                f.result()
            # every segment has been submitted once the coarse chains are done
            for f in list(futures):
                f.result()
    return [rows[d] for d in dirs]


def bifurcation_sweep(model: str | DDEModel, params: Mapping[str, float] | None, vary: str,
                      values: Sequence[float], *, direction: str = "both", t_settle: float = 50.0,
                      t_max: float = 1000.0, window: float = 20.0, tol: float = 1e-2,
                      amp_tol: float = 1e-6, perturb: Mapping[str, float] | None = None,
                      rtol: float = 1e-6, atol: float = 1e-9, method: str = "auto",
                      dt_eval: float = 0.01, parallel: bool = True,
                      segments: int | None = None, workers: int = 2) -> xarray.Dataset:
    """Continuation of the attractor in one parameter, sweeping up and down (hysteresis).

    Each direction starts at its first value (the lowest for ``up``, the
    highest for ``down``) from the equilibrium plus ``perturb`` as constant
    past.  Each later point continues from the previous point's final
    trajectory: the last ``max delay`` time units of its dense output, as
    history samples with exact derivatives, shifted to end at ``t = 0`` (a
    constant past would only approximate the continuation of a DDE).

    At every point the model is integrated for ``t_settle``, then in windows of
    ``window`` time units; it stops when the peak-to-peak of the first state
    over two successive windows differs by at most ``tol`` relative, or both
    are at most ``amp_tol`` (an equilibrium), or when the next window would
    exceed ``t_max`` (then ``capped`` is True).  The measures are those of the
    last window.  A failed integration records its status (measures NaN) and
    the next point restarts from the equilibrium plus ``perturb``.

    Parallel work: each direction is split into ``segments`` runs of
    consecutive values.  A coarse pass continues each direction through the
    first value of every segment (each from the previous segment's first
    value, by the same rules); segment ``k`` then continues from the coarse
    state at its first value through the rest of its values, exactly as the
    sequential sweep does.  The coarse chains and the segments run on
    ``workers`` threads (a segment starts as soon as its coarse state is
    known; the extension releases the GIL).  With one segment per direction
    this is the sequential sweep.  With more, a point whose continuation
    starts a segment continues from a state further away in the parameter:
    where the attractor is unique the measures agree with the sequential
    sweep to the convergence tolerance ``tol``; where two attractors
    coexist the coarse chain stays on the branch it continues (as the
    sequential sweep does), so the hysteresis loop is the same.  Results
    depend on ``segments`` only, never on ``parallel`` or ``workers``.

    Parameters
    ----------
    model : str or DDEModel
    params : mapping or None
        Fixed parameter overrides.
    vary : str
        The continuation parameter.
    values : 1-D array
        Its values (distinct; sorted ascending in the result).
    direction : {"both", "up", "down"}
    t_settle, t_max, window : float
        Transient before the first window, cap on the time per point
        (``t_settle + 2 window <= t_max``), window length (>= the largest delay).
    tol, amp_tol : float
        Relative convergence tolerance on the peak-to-peak amplitude, and the
        amplitude below which the motion counts as an equilibrium.
    perturb : mapping, optional
        Offsets from the equilibrium at the start of each direction, by state
        (default ``{first state: 0.05}``).
    rtol, atol, method
        Integrator settings (see :func:`codegen.integrate`).
    dt_eval : float
        Sample spacing over the measured window and of the history samples.
    parallel : bool
        Run on ``workers`` threads (else one after the other).
    segments : int, optional
        Segments per direction (>= 1, at most the number of values).  Default:
        one when not ``parallel``, else about one per 25 values (at least 4).
    workers : int
        Threads when ``parallel`` (>= 1).

    Returns
    -------
    xarray.Dataset
        Dims ``("direction", vary)``, coordinates ``direction`` (``"up"``,
        ``"down"``, as requested) and ``vary`` (ascending).  Variables:
        ``ptp_x`` (peak-to-peak of the first state), ``max_abs_v`` (max ``|x'|``
        of the first state, from the dense output), ``stick_fraction``
        (fraction of samples with ``v_b - x' <= 0``; NaN without a parameter
        ``v_b``), ``period`` (upward crossings of the mean; NaN for an
        equilibrium), ``capped`` (bool), ``t_used`` (time integrated at the
        point), ``status`` (int32, 0 on success).  Attributes: ``model``,
        ``vary``, ``param_<name>`` of the fixed parameters, ``settings``
        (JSON), ``codegen_version``.
    """
    xr = _import_xarray()
    m = _as_model(model)
    base = dict(params or {})
    if vary not in m.param_names:
        raise ValueError(f"unknown parameter {vary!r} for vary; known: {', '.join(m.param_names)}")
    try:
        vs = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise ValueError("values must be an array of real numbers") from None
    if vs.ndim != 1 or vs.size == 0:
        raise ValueError(f"values must be a non-empty 1-D array, got shape {vs.shape}")
    if not np.all(np.isfinite(vs)) or len(np.unique(vs)) != vs.size:
        raise ValueError("values must be finite and distinct")
    vs = np.sort(vs)
    if direction not in ("both", "up", "down"):
        raise ValueError(f"direction must be 'both', 'up' or 'down', got {direction!r}")
    dirs = ["up", "down"] if direction == "both" else [direction]
    t_settle = float(t_settle)
    if not (math.isfinite(t_settle) and t_settle >= 0):
        raise ValueError(f"t_settle must be >= 0, got {t_settle!r}")
    window = _positive(window, "window")
    t_max = _positive(t_max, "t_max")
    if t_settle + 2 * window > t_max * (1 + 1e-12):
        raise ValueError(f"t_max must be >= t_settle + 2 window = {t_settle + 2 * window:g}, got {t_max:g}")
    tol = _positive(tol, "tol")
    amp_tol = _positive(amp_tol, "amp_tol")
    dt_eval = _positive(dt_eval, "dt_eval")
    pert = _state_offsets(m, perturb if perturb is not None else {m.states[0]: 0.05}, "perturb")
    all_vals = [m.resolve({**base, vary: float(q)}, scope="equilibrium") for q in vs]
    for vals in all_vals:
        tau = max((vals[d] for d in m.delays), default=0.0)
        if window < tau:
            raise ValueError(f"window must be >= the largest delay ({tau:g}), got {window:g}")
    opts = dict(t_settle=t_settle, t_max=t_max, window=window, tol=tol, amp_tol=amp_tol,
                rtol=float(rtol), atol=float(atol), method=method, dt_eval=dt_eval, dt_hist=dt_eval)

    if not isinstance(workers, int) or isinstance(workers, bool) or workers < 1:
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    nseg = _segment_count(segments, len(vs), bool(parallel))
    rows = _run_segments(m, all_vals, pert, dirs, nseg, workers if parallel else 1, opts)
    names = ["ptp_x", "max_abs_v", "stick_fraction", "period", "capped", "t_used", "status"]
    data = {}
    for k in names:
        a = np.array([[r[k] for r in row] for row in rows])
        a = a.astype(bool) if k == "capped" else a.astype(np.int32) if k == "status" else a.astype(float)
        data[k] = (("direction", vary), a)
    fixed = {k: float(v) for k, v in m.resolve(base).items() if k != vary}
    attrs: dict[str, Any] = {"model": m.name, "vary": vary}
    attrs.update({f"param_{k}": fixed[k] for k in sorted(fixed)})
    attrs["settings"] = _canonical({**opts, "perturb": dict(zip(m.states, pert.tolist())),
                                    "direction": direction})
    attrs["codegen_version"] = _package_version()
    return xr.Dataset(data, coords={"direction": ("direction", np.array(dirs)), vary: (vary, vs)},
                      attrs=attrs)
