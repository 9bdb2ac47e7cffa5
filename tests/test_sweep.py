"""Sweep engine: exactness against serial calls, resume after interruption, Dask, bad input, hysteresis."""

from __future__ import annotations

import io
import json
import math
import os
import threading
import time

import numpy as np
import pytest

xr = pytest.importorskip("xarray")

from codegen.analysis import hopf_points  # noqa: E402
from codegen.sweep import (  # noqa: E402
    HopfTask,
    SimulationTask,
    bifurcation_sweep,
    journal_path,
    run_sweep,
)

# short simulations: a few milliseconds each
TASK = SimulationTask(model="friction_lugre", t_end=60.0, perturb={"x": 1.0}, window=30.0, rtol=1e-6)
GRID = {"v_b": [0.5, 0.6, 0.76, 0.9], "Kc": [0.0, 0.5]}


class Interrupted(Exception):
    """Stands for a crash in the middle of a sweep."""


class CountingTask:
    """Wraps a task: records the points it finished, optionally raises on the k-th call.

    It describes itself as the wrapped task, so that a sweep run with it and one
    run with the plain task are the same sweep.
    """

    def __init__(self, inner, fail_at: int | None = None, exc: type[BaseException] = Interrupted):
        self.inner, self.fail_at, self.exc = inner, fail_at, exc
        self.model, self.params = inner.model, inner.params
        self.calls = 0
        self.finished: list[tuple] = []
        self._lock = threading.Lock()

    def describe(self):
        return self.inner.describe()

    def __call__(self, point):
        with self._lock:
            self.calls += 1
            k = self.calls
        if self.fail_at is not None and k == self.fail_at:
            raise self.exc(f"interrupted at call {k}")
        res = self.inner(point)
        with self._lock:
            self.finished.append(tuple(sorted(point.items())))
        return res


def _grid_points(grid):
    return [(("Kc", kc), ("v_b", vb)) for vb in grid["v_b"] for kc in grid["Kc"]]


def _journal_lines(out):
    with open(journal_path(out)) as fh:
        return [json.loads(ln) for ln in fh]


# -- (1) exactness ---------------------------------------------------------------------

def test_grid_sweep_equals_serial_calls_exactly():
    ds = run_sweep(TASK, GRID, workers=2, progress=False)
    assert ds.sizes == {"v_b": 4, "Kc": 2}
    np.testing.assert_array_equal(ds["v_b"].values, GRID["v_b"])
    np.testing.assert_array_equal(ds["Kc"].values, GRID["Kc"])
    assert set(ds.data_vars) == {"ptp_x", "ptp_v", "ptp_z", "max_abs_v", "stick_fraction", "period", "status"}
    for i, vb in enumerate(GRID["v_b"]):
        for j, kc in enumerate(GRID["Kc"]):
            ref = TASK({"v_b": vb, "Kc": kc})
            for k, v in ref.items():
                got = ds[k].values[i, j]
                assert got == v or (math.isnan(got) and math.isnan(v)), (k, vb, kc, got, v)
    assert (ds["status"] == 0).all()
    # stick-slip at v_b = 0.5 (large amplitude, velocity up to the belt's), a small decay at 0.9
    assert ds["ptp_x"].sel(v_b=0.5, Kc=0.0) > 1.0 and ds["stick_fraction"].sel(v_b=0.5, Kc=0.0) > 0
    assert abs(ds["period"].sel(v_b=0.5, Kc=0.0) - 2 * math.pi) < 0.2
    # self-describing, no dates: two sweeps (any number of workers) are identical
    assert ds.attrs["model"] == "friction_lugre"
    assert ds.attrs["param_xi"] == 0.05 and ds.attrs["param_T"] == 1.0
    assert "param_v_b" not in ds.attrs and "param_Kc" not in ds.attrs
    assert json.loads(ds.attrs["task"]) == json.loads(json.dumps(TASK.describe()))
    assert ds.attrs["codegen_version"]
    assert run_sweep(TASK, GRID, workers=1, progress=False).identical(ds)


def test_list_sweep_layout_and_netcdf_roundtrip(tmp_path):
    pts = [{"v_b": 0.6}, {"v_b": 0.76, "Kc": 0.5}, {"Kc": 0.2}]
    out = tmp_path / "list.nc"
    ds = run_sweep(TASK, pts, out=out, workers=2, progress=False)
    assert ds.sizes == {"point": 3}
    # varied parameters are coordinates along `point`, the fixed value where a point omits one
    np.testing.assert_array_equal(ds["v_b"].values, [0.6, 0.76, 0.5])
    np.testing.assert_array_equal(ds["Kc"].values, [0.0, 0.5, 0.2])
    for i, p in enumerate(pts):
        assert ds["ptp_x"].values[i] == TASK(p)["ptp_x"]
    assert out.exists() and not os.path.exists(journal_path(out))
    assert xr.load_dataset(out, engine="scipy").identical(ds)


def test_hopf_task():
    task = HopfTask("friction_lugre", "v_b", (0.05, 3.0))
    ds = run_sweep(task, {"Kc": [0.0, 0.5]}, workers=2, progress=False)
    ref = hopf_points("friction_lugre", {"Kc": 0.0}, "v_b", (0.05, 3.0))
    assert ds["n_hopf"].sel(Kc=0.0) == len(ref) == 2
    assert ds["first_value"].sel(Kc=0.0) == ref[0].value
    assert ds["first_crossing"].sel(Kc=0.0) == 1
    with pytest.raises(ValueError, match="'v_b'"):
        run_sweep(task, {"v_b": [0.5]}, progress=False)


class _Terminal(io.StringIO):
    """A captured stream that says it is a terminal (tqdm draws on terminals only)."""

    def isatty(self) -> bool:
        return True


def test_progress_bar_on_a_terminal_only(capsys, monkeypatch):
    def slow(point):
        time.sleep(0.05)
        return {"y": point["a"] * 2}

    points = {"a": [1.0, 2.0, 3.0, 4.0]}
    tty = _Terminal()
    monkeypatch.setattr("sys.stderr", tty)
    ds = run_sweep(slow, points, workers=1, progress=True)
    np.testing.assert_array_equal(ds["y"].values, [2.0, 4.0, 6.0, 8.0])
    assert "sweep" in tty.getvalue() and "4/4" in tty.getvalue()      # tqdm's bar, finished
    tty.seek(0)
    tty.truncate()
    run_sweep(slow, points, workers=1, progress=False)                  # progress=False: nothing
    assert tty.getvalue() == ""
    monkeypatch.undo()
    run_sweep(slow, points, workers=1, progress=True)                   # stderr not a terminal
    assert capsys.readouterr().err == ""


def test_bifurcation_sweep_progress(monkeypatch):
    tty = _Terminal()
    monkeypatch.setattr("sys.stderr", tty)
    kw = dict(t_settle=0.0, t_max=20.0, window=5.0, parallel=False)
    bd = bifurcation_sweep("wright", None, "a", [1.0, 1.2, 1.4], **kw)
    assert "bifurcation sweep in a" in tty.getvalue() and "6/6" in tty.getvalue()
    tty.seek(0)
    tty.truncate()
    quiet = bifurcation_sweep("wright", None, "a", [1.0, 1.2, 1.4], progress=False, **kw)
    assert tty.getvalue() == ""
    assert quiet.identical(bd)                     # the bar changes nothing in the result
    with pytest.raises(ValueError, match="progress"):
        bifurcation_sweep("wright", None, "a", [1.0, 1.2], progress="yes", **kw)


# -- (2) resume ------------------------------------------------------------------------

def test_resume_after_keyboard_interrupt_recomputes_nothing(tmp_path):
    reference = run_sweep(TASK, GRID, out=tmp_path / "ref.nc", workers=2, progress=False)
    out = tmp_path / "sweep.nc"
    first = CountingTask(TASK, fail_at=4, exc=KeyboardInterrupt)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(first, GRID, out=out, workers=1, progress=False)
    assert not out.exists()
    lines = _journal_lines(out)
    assert lines[0]["n_points"] == 8
    # points 0-2 finished before the interrupt at point 3; point 4 may have started
    # before the interrupt was seen, and is then journaled as well
    journaled = sorted(rec["i"] for rec in lines[1:])
    assert journaled in ([0, 1, 2], [0, 1, 2, 4])
    order = _grid_points(GRID)
    assert sorted(order.index(p) for p in first.finished) == journaled

    second = CountingTask(TASK)
    ds = run_sweep(second, GRID, out=out, workers=1, progress=False)
    assert second.calls == 8 - len(journaled)
    assert not set(first.finished) & set(second.finished)
    assert sorted(first.finished + second.finished) == sorted(_grid_points(GRID))
    assert ds.identical(reference)
    assert xr.load_dataset(out, engine="scipy").identical(reference)
    assert out.read_bytes() == (tmp_path / "ref.nc").read_bytes()      # no dates, no paths
    assert not os.path.exists(journal_path(out))

    # a finished sweep is read back, not recomputed
    third = CountingTask(TASK)
    assert run_sweep(third, GRID, out=out, progress=False).identical(reference)
    assert third.calls == 0


def test_resume_parallel_and_after_a_cut_journal_line(tmp_path):
    reference = run_sweep(TASK, GRID, workers=2, progress=False)
    out = tmp_path / "sweep.nc"
    first = CountingTask(TASK, fail_at=5)
    with pytest.raises(Interrupted):
        run_sweep(first, GRID, out=out, workers=2, progress=False)
    # every point that finished is in the journal, even those finishing after the failure
    assert len(_journal_lines(out)) == 1 + len(first.finished)
    # a crash while writing leaves a cut last line: it is dropped and its point recomputed
    with open(journal_path(out), "a") as fh:
        fh.write('{"i": 7, "resu')
    second = CountingTask(TASK)
    ds = run_sweep(second, GRID, out=out, workers=2, progress=False)
    assert not set(first.finished) & set(second.finished)
    assert sorted(first.finished + second.finished) == sorted(_grid_points(GRID))
    assert ds.identical(reference)


def test_journal_or_file_of_another_sweep_is_refused(tmp_path):
    out = tmp_path / "sweep.nc"
    with pytest.raises(Interrupted):
        run_sweep(CountingTask(TASK, fail_at=3), GRID, out=out, workers=1, progress=False)
    other_points = {"v_b": [0.5, 0.6], "Kc": [0.0, 0.5]}
    with pytest.raises(ValueError, match="different sweep.*points"):
        run_sweep(TASK, other_points, out=out, progress=False)
    other_task = SimulationTask(t_end=70.0, window=30.0)
    with pytest.raises(ValueError, match="different sweep.*task"):
        run_sweep(other_task, GRID, out=out, progress=False)
    run_sweep(TASK, GRID, out=out, progress=False)
    with pytest.raises(ValueError, match="different sweep"):
        run_sweep(other_task, GRID, out=out, progress=False)


# -- (3) Dask ----------------------------------------------------------------------------

@pytest.mark.parametrize("processes", [False, True])
def test_dask_cluster_equals_local_sweep(processes):
    distributed = pytest.importorskip("dask.distributed")
    local = run_sweep(TASK, GRID, workers=2, progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=processes,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        assert run_sweep(TASK, GRID, scheduler=client, progress=False).identical(local)
        by_address = run_sweep(TASK, GRID, scheduler=cluster.scheduler_address, chunk=3, progress=False)
        assert by_address.identical(local)


# -- (4) bad input -----------------------------------------------------------------------

def test_unknown_parameter_and_empty_points():
    with pytest.raises(ValueError, match="'bogus'"):
        run_sweep(TASK, {"v_b": [0.5], "bogus": [1.0]}, progress=False)
    with pytest.raises(ValueError, match="'vb'"):
        run_sweep(TASK, [{"v_b": 0.5}, {"vb": 0.6}], progress=False)
    with pytest.raises(ValueError, match="empty"):
        run_sweep(TASK, {}, progress=False)
    with pytest.raises(ValueError, match="empty"):
        run_sweep(TASK, {"v_b": []}, progress=False)
    with pytest.raises(ValueError, match="empty"):
        run_sweep(TASK, [], progress=False)
    with pytest.raises(ValueError, match="delay T"):
        run_sweep(TASK, {"T": [1.0, -1.0]}, progress=False)          # a delay must be > 0
    with pytest.raises(ValueError, match="1-D"):
        run_sweep(TASK, {"v_b": 0.5}, progress=False)
    with pytest.raises(ValueError, match="workers"):
        run_sweep(TASK, {"v_b": [0.5]}, workers=0, progress=False)
    with pytest.raises(ValueError, match="scalar"):
        run_sweep(lambda p: {"y": "text"}, [{"a": 1.0}], progress=False)


def test_unreachable_scheduler_fails_fast_and_writes_nothing(tmp_path):
    pytest.importorskip("dask.distributed")
    task = CountingTask(TASK)
    t0 = time.monotonic()
    with pytest.raises((ConnectionError, ValueError), match="127.0.0.1:1"):
        run_sweep(task, GRID, out=tmp_path / "sweep.nc", scheduler="tcp://127.0.0.1:1",
                  connect_timeout=2.0, progress=False)
    assert time.monotonic() - t0 < 10.0
    assert os.listdir(tmp_path) == [] and task.calls == 0


def test_unwritable_out_folder_fails_before_computing(tmp_path):
    task = CountingTask(TASK)
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    for out in (blocker / "sweep.nc", tmp_path / "missing" / "sweep.nc"):
        with pytest.raises(ValueError, match="out") as info:
            run_sweep(task, GRID, out=out, progress=False)
        assert str(out) in str(info.value)
    with pytest.raises(ValueError, match="directory"):
        run_sweep(task, GRID, out=tmp_path, progress=False)
    assert task.calls == 0 and sorted(os.listdir(tmp_path)) == ["a_file"]


# -- (5) hysteresis ----------------------------------------------------------------------

def test_bifurcation_sweep_shows_hysteresis_around_subcritical_hopf():
    """Kc = 0: the equilibrium loses stability below v_b ~ 0.7386 (subcritical Hopf).

    Above it the stable equilibrium coexists with the large stick-slip cycle.  The
    up sweep starts on the unstable equilibrium at 0.68, reaches the cycle and stays
    on it up to 0.80; the down sweep starts near the equilibrium at 0.80 and stays
    there down to the Hopf point, leaving it only below.
    """
    (hopf,) = [h for h in hopf_points("friction_lugre", {"Kc": 0.0}, "v_b", (0.6, 0.9))]
    assert hopf.crossing == "-" and 0.73 < hopf.value < 0.745
    values = np.linspace(0.68, 0.80, 7)
    ds = bifurcation_sweep("friction_lugre", {"Kc": 0.0}, "v_b", values, perturb={"x": 0.05},
                           t_settle=50.0, window=20.0, t_max=400.0, tol=1e-2)
    assert ds.sizes == {"direction": 2, "v_b": 7}
    assert list(ds["direction"].values) == ["up", "down"]
    assert (ds["status"] == 0).all()
    up, down = ds.sel(direction="up"), ds.sel(direction="down")
    above = values > hopf.value + 0.005
    # bistable range: the cycle on the way up, the equilibrium on the way down
    assert np.all(up["ptp_x"].values[above] > 1.2)
    assert np.all(down["ptp_x"].values[above] < 0.05)
    assert np.all(up["max_abs_v"].values[above] > 0.95 * values[above])   # slips up to the belt speed
    at = {"v_b": 0.76}
    assert up["ptp_x"].sel(at) > 30 * down["ptp_x"].sel(at)
    # near the equilibrium: the frequency of the Hopf pair
    assert abs(down["period"].sel(at) - 2 * math.pi / hopf.omega) < 0.02
    # the up sweep converged at every point; the cycle's amplitude grows with v_b
    assert not up["capped"].any() and np.all(np.diff(up["ptp_x"].values) > 0)
    # below the Hopf point both sweeps end on the same cycle
    assert abs(up["ptp_x"].sel(v_b=0.68) - down["ptp_x"].sel(v_b=0.68)) < 1e-2
    assert np.all(ds["t_used"].values <= 400.0)
    assert ds.attrs["model"] == "friction_lugre" and ds.attrs["vary"] == "v_b"


# -- (5b) along a delay; never settled on an unstable equilibrium -------------------------

WRIGHT_OPTS = dict(t_settle=50.0, t_max=400.0, window=20.0, tol=1e-2, amp_tol=1e-6, rtol=1e-6, atol=1e-9,
                   method="auto", dt_eval=0.01, dt_hist=0.01)


def _wright_cycle_ptp(alpha: float) -> float:
    """Peak-to-peak of Wright's cycle near its Hopf point alpha = pi/2 (Chow & Mallet-Paret 1977):
    y ~ A cos(pi s / 2), A^2 = 40 (alpha - pi/2) / (3 pi - 2); relative error O(alpha - pi/2)."""
    return 2 * math.sqrt(40 * (alpha - math.pi / 2) / (3 * math.pi - 2))


def test_bifurcation_sweep_along_a_delay_across_the_hopf_point():
    """Wright's y' = -a y(t - T)(1 + y), T swept across its Hopf point a T = pi/2.

    Each step up in T needs a longer past than the previous point hands on (it is
    extended); the linear count is 0 below T* = pi/(2a) and 2 above (closed form); no
    point is settled on the equilibrium above T*, and the cycle matches the asymptotic
    amplitude near T* and is the same going up and down away from it.
    """
    a = 1.5
    t_star = math.pi / (2 * a)
    (h,) = hopf_points("wright", {"a": a}, "T", (0.5, 1.45))
    assert h.value == pytest.approx(t_star, rel=1e-9) and h.crossing == "+"
    values = np.linspace(0.8, 1.4, 7)
    ds = bifurcation_sweep("wright", {"a": a}, "T", values, perturb={"y": 0.05}, t_settle=50.0,
                           window=20.0, t_max=400.0, tol=1e-2, progress=False)
    assert (ds["status"] == 0).all()
    assert list(ds["unstable_roots"].values) == [2 if t > t_star else 0 for t in values]
    for d in ("up", "down"):
        r = ds.sel(direction=d)
        settled = ~r["capped"].values
        eq = r["ptp_x"].values <= 1e-6
        assert not np.any(settled & eq & (values > t_star)), f"{d}: settled on an unstable equilibrium"
        assert not np.any(settled & ~eq & (values < t_star)), f"{d}: a cycle below the Hopf point"
    down = ds.sel(direction="down")
    at = values[3]   # T = 1.1, just past T*: the small cycle, to the O(alpha - pi/2) of the asymptotics
    eps = a * at - math.pi / 2
    assert not down["capped"].sel(T=at)
    assert float(down["ptp_x"].sel(T=at)) == pytest.approx(_wright_cycle_ptp(a * at), rel=eps)
    far = values >= 1.2   # the up chain continues the cycle with its past extended by whole periods
    up = ds.sel(direction="up")
    assert not up["capped"].values[far].any() and not down["capped"].values[far].any()
    np.testing.assert_allclose(up["ptp_x"].values[far], down["ptp_x"].values[far], rtol=2e-2)


def test_a_growing_oscillation_on_an_unstable_equilibrium_is_not_settled():
    """At a T = 1.65 > pi/2 a past of 1e-9 grows at Re lam ~ 0.03: two windows stay below amp_tol,
    which settle alone takes for an equilibrium; settle_point follows it to the cycle."""
    import codegen
    from codegen.models import get_model
    from codegen.simulate.settle import settle
    from codegen.sweep.points import settle_point

    m = get_model("wright")
    vals = m.resolve({"a": 1.5, "T": 1.1})
    n_unstable = codegen.count_unstable(m, vals)
    assert n_unstable == 2                       # 1.65 > pi/2: one pair past the Hopf point
    past = np.array([1e-9])
    plain, _ = settle(m, vals, past, **WRIGHT_OPTS)
    assert not plain["capped"] and plain["ptp_x"] < 1e-6      # the trap: an "equilibrium"
    for count in (n_unstable, -1):               # by the linear count, or (unknown) by the growth seen
        short, _ = settle_point(m, vals, past, WRIGHT_OPTS, count)
        assert short["capped"] and short["t_used"] <= WRIGHT_OPTS["t_max"]
        # the amplitude grew at the rate of the rightmost root over the extra time
        lam = max(codegen.rightmost_roots(m, vals, k=2).real)
        grown = math.log(short["ptp_x"] / plain["ptp_x"]) / (short["t_used"] - plain["t_used"])
        # (one window's peak-to-peak against another's: the decayed modes and the sampled peaks
        # leave a few per cent at most)
        assert grown == pytest.approx(lam, rel=0.05)
    res, nxt = settle_point(m, vals, past, {**WRIGHT_OPTS, "t_max": 3000.0}, n_unstable)
    assert not res["capped"] and nxt is not None
    assert res["ptp_x"] == pytest.approx(_wright_cycle_ptp(1.65), rel=1.65 - math.pi / 2)


def test_past_extended_to_a_longer_delay():
    """A cycle's past is continued by whole periods (against the exact sinusoid, to the linear
    interpolation error max|y''| dt^2 / 8); without a period the earliest value is held; the
    result is a history the integrator takes at the longer delay."""
    import codegen
    from codegen.sweep.points import Past, cover

    P, dt = 3.0, 0.01
    ts = np.round(np.arange(-1000, 1) * dt, 12)            # [-10, 0]
    w = 2 * math.pi / P
    ys, dys = np.sin(w * ts)[None, :], (w * np.cos(w * ts))[None, :]
    t2, y2, dy2 = cover(Past((ts, ys, dys), P), 12.0)
    assert t2[0] <= -12.0 and np.all(np.diff(t2) > 0) and t2[-1] == 0.0
    np.testing.assert_array_equal(y2[:, -len(ts):], ys)   # the samples handed on are kept
    assert np.max(np.abs(y2[0] - np.sin(w * t2))) <= w ** 2 * dt ** 2 / 8 * 1.01
    assert np.max(np.abs(dy2[0] - w * np.cos(w * t2))) <= w ** 3 * dt ** 2 / 8 * 1.01
    t3, y3, dy3 = cover(Past((ts, ys, dys), math.nan), 12.0)
    assert np.all(y3[0, t3 < ts[0]] == ys[0, 0]) and np.all(dy3[0, t3 < ts[0]] == 0.0)
    assert cover(Past((ts, ys, dys), P), 9.0)[0] is ts      # already long enough: as it is
    r = codegen.integrate("wright", {"T": 12.0, "a": 0.1}, (0.0, 5.0), (t2, y2, dy2))
    assert r.status == 0


def test_datasets_say_what_each_variable_is(tmp_path):
    """long_name (and units where known) on the measures and on the swept parameters, kept in NetCDF."""
    from codegen.model import DDEModel, Param, delayed_symbol, param_symbol
    from codegen.sweep.dataset import MEASURES, annotate

    ds = bifurcation_sweep("wright", {"a": 1.5}, "T", [1.2, 1.3], direction="up", progress=False)
    path = tmp_path / "b.nc"
    ds.to_netcdf(path, engine="scipy")
    back = xr.open_dataset(path, engine="scipy")
    for name in ("ptp_x", "period", "capped", "status", "unstable_roots", "stick_fraction"):
        assert back[name].attrs["long_name"] == MEASURES[name][0]
    assert back["unstable_roots"].attrs["units"] == "1" and "units" not in back["ptp_x"].attrs
    assert back["T"].attrs["long_name"] == "delay"         # Param("T", doc="delay") of wright
    back.close()
    m = DDEModel("pk_units", states=["y"], params=[Param("k", 1.0, doc="gain", units="N/m"),
                                                   Param("T", 1.0, doc="delay", units="s")],
                 delays=["T"], rhs=[-param_symbol("k") * delayed_symbol("y", "T")])
    tiny = annotate(xr.Dataset({"ptp_x": (("k",), [0.0])}, coords={"k": ("k", [1.0])}), m)
    assert tiny["k"].attrs == {"long_name": "gain", "units": "N/m"}


# -- (5) a journal that went wrong, and two runs on one out ------------------------------

def _interrupted_journal(out):
    with pytest.raises(Interrupted):
        run_sweep(CountingTask(TASK, fail_at=6), GRID, out=out, workers=1, progress=False)
    return _journal_lines(out)


def test_corrupt_middle_line_costs_only_its_point(tmp_path):
    """Before: 'line 6 is corrupt; remove the journal to recompute' and every point was lost."""
    reference = run_sweep(TASK, GRID, workers=2, progress=False)
    out = tmp_path / "sweep.nc"
    lines = _interrupted_journal(out)
    # header + the five points before the failing one; a point of the second slot may finish
    # before the failure stops the run (timing), and is journaled like the others
    finished = len(lines) - 1
    assert finished >= 5
    raw = open(journal_path(out)).read().split("\n")
    lost = json.loads(raw[3])["i"]
    raw[3] = raw[3][:10] + "#garbage#" + raw[3][10:]
    open(journal_path(out), "w").write("\n".join(raw))
    again = CountingTask(TASK)
    with pytest.warns(RuntimeWarning, match=r"1 corrupt line\(s\) skipped \(line 4\)"):
        ds = run_sweep(again, GRID, out=out, workers=1, progress=False)
    assert ds.identical(reference)
    # only the corrupt point and those never finished were computed again
    assert again.calls == len(_grid_points(GRID)) - (finished - 1)
    assert dict(_grid_points(GRID)[lost]) in [dict(p) for p in again.finished]


def test_duplicate_records_keep_the_first(tmp_path):
    reference = run_sweep(TASK, GRID, workers=2, progress=False)
    out = tmp_path / "sweep.nc"
    lines = _interrupted_journal(out)
    dup = dict(lines[1])
    forged = {"i": dup["i"], "result": {k: 12345.0 for k in dup["result"]}}
    with open(journal_path(out), "a") as fh:
        fh.write(json.dumps(dup) + "\n" + json.dumps(forged) + "\n")
    with pytest.warns(RuntimeWarning, match=r"2 duplicate record\(s\) dropped.*1 differed"):
        ds = run_sweep(TASK, GRID, out=out, workers=1, progress=False)
    assert ds.identical(reference)


def test_second_run_on_the_same_out_is_refused_while_the_first_runs(tmp_path):
    out = tmp_path / "sweep.nc"
    started, release = threading.Event(), threading.Event()

    class Slow(CountingTask):
        def __call__(self, point):
            started.set()
            release.wait(30)
            return super().__call__(point)

    box = {}
    th = threading.Thread(target=lambda: box.setdefault(
        "ds", run_sweep(Slow(TASK), GRID, out=out, workers=1, progress=False)))
    th.start()
    try:
        assert started.wait(30)
        second = CountingTask(TASK)
        with pytest.raises(ValueError, match=r"is being written by process \d+ .*lock file"):
            run_sweep(second, GRID, out=out, workers=1, progress=False)
        assert second.calls == 0
    finally:
        release.set()
        th.join(60)
    assert box["ds"].identical(run_sweep(TASK, GRID, workers=2, progress=False))
    assert not os.path.exists(str(out) + ".lock")


def test_lock_left_by_a_killed_run_is_taken_over(tmp_path):
    import socket
    import subprocess
    import sys
    out = tmp_path / "sweep.nc"
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True).stdout.strip()
    (tmp_path / "sweep.nc.lock").write_text(f"{socket.gethostname()} {dead}\n")
    grid = {"v_b": [0.6], "Kc": [0.0]}
    assert run_sweep(TASK, grid, out=out, progress=False)["status"].size == 1
    assert not (tmp_path / "sweep.nc.lock").exists()
