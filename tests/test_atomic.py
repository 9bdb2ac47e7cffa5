"""Atomic outputs and journal integrity.

Before: outputs were written in place, so a kill during ``simulate --out`` left a
truncated CSV ending on a line boundary (and the previous file was gone), Ctrl-C
during ``reproduce`` left a cut PDF and PNG, a kill during a sweep's NetCDF write left
a 0-byte temporary for good; a journal line edited into other valid JSON was taken
into the dataset without a warning.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

import codegen.outputs as outputs
from codegen.outputs import TMP_PREFIX, atomic_path, atomic_write, write_text_atomic
from codegen.sweep import journal_path, run_sweep

OUTPUTS_PY = Path(outputs.__file__)


def _temporaries(folder) -> list[str]:
    return sorted(n for n in os.listdir(folder) if n.startswith(TMP_PREFIX))


def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def test_exception_or_ctrl_c_leaves_the_old_file_and_no_temporary(tmp_path):
    target = tmp_path / "report.md"
    write_text_atomic(target, "old\n")
    for exc in (KeyboardInterrupt, OSError, ValueError):
        with pytest.raises(exc):
            with atomic_write(target) as fh:
                fh.write("new, but cut")
                raise exc("stopped")
        assert target.read_text() == "old\n"
        assert _temporaries(tmp_path) == []
    with atomic_path(target) as tmp:
        assert os.path.dirname(tmp) == str(tmp_path) and tmp.endswith("-report.md")
        Path(tmp).write_text("new\n")
    assert target.read_text() == "new\n" and _temporaries(tmp_path) == []
    assert oct(target.stat().st_mode & 0o777) == oct(0o666 & ~_umask())


def _umask() -> int:
    u = os.umask(0)
    os.umask(u)
    return u


def test_figures_are_replaced_whole(tmp_path):
    """save_figure, as reproduce uses it: Ctrl-C inside savefig leaves the old PNG and PDF."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from codegen.paper.report import save_figure

    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    files: list[str] = []
    save_figure(fig, tmp_path, "fig", files)
    old = {ext: (tmp_path / f"fig.{ext}").read_bytes() for ext in ("png", "pdf")}
    assert old["png"].startswith(b"\x89PNG") and old["pdf"].startswith(b"%PDF")

    def interrupted(*args, **kwargs):
        Path(args[0]).write_bytes(b"\x89PNG cut")   # part of a file, then Ctrl-C
        raise KeyboardInterrupt

    ax.plot([0, 1], [1, 0])
    fig.savefig = interrupted
    with pytest.raises(KeyboardInterrupt):
        save_figure(fig, tmp_path, "fig", files)
    assert {ext: (tmp_path / f"fig.{ext}").read_bytes() for ext in ("png", "pdf")} == old
    assert _temporaries(tmp_path) == []
    plt.close(fig)


WRITER = textwrap.dedent("""
    import importlib.util, sys
    import numpy as np
    spec = importlib.util.spec_from_file_location("outputs", sys.argv[1])
    outputs = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(outputs)
    rows = int(sys.argv[3])
    outputs.exit_on_sigterm()                       # as `python -m codegen` does
    data = np.column_stack([np.arange(rows, dtype=float), np.sin(np.arange(rows) * 0.01)])
    with outputs.atomic_path(sys.argv[2]) as tmp:   # as `simulate --out` writes its CSV
        np.savetxt(tmp, data, delimiter=",", header="t,y", comments="")
""")
ROWS = 400_000


def _write_in_child(target: Path, rows: int) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", WRITER, str(OUTPUTS_PY), str(target), str(rows)])


def killed_writer_trial(tmp_path: Path, trial: int) -> None:
    """SIGKILL a CSV writer mid-write (later for a larger ``trial``): the old file stays, and the
    killed run's temporary is removed by the next run writing there (assertions)."""
    target = tmp_path / "traj.csv"
    target.write_text("t,y\n0,1\n")
    child = _write_in_child(target, ROWS)
    deadline = time.monotonic() + 60
    # SIGKILL once the temporary holds part of the new file (mid-write)
    while time.monotonic() < deadline:
        tmps = _temporaries(tmp_path)
        if tmps and os.path.getsize(tmp_path / tmps[0]) > 1000 * (trial + 1):
            break
        assert child.poll() is None, "the writer finished before it could be killed"
        time.sleep(0.002)
    child.send_signal(signal.SIGKILL)
    child.wait()
    assert target.read_text() == "t,y\n0,1\n"          # the old file, untouched
    assert len(_temporaries(tmp_path)) == 1            # the killed run's temporary ...
    done = _write_in_child(target, 100)
    assert done.wait(60) == 0
    assert _temporaries(tmp_path) == []                 # ... removed by the next run writing there
    lines = target.read_text().splitlines()
    assert len(lines) == 101 and lines[-1].startswith("9.9")


@pytest.mark.parametrize("trial", range(3))
def test_killed_writer_leaves_the_old_file_and_the_next_run_cleans_up(tmp_path, trial):
    killed_writer_trial(tmp_path, trial)


def sigterm_write_trial(tmp_path: Path) -> None:
    """SIGTERM during a write: exit 143, the old file kept, the temporary removed (assertions)."""
    target = tmp_path / "traj.csv"
    target.write_text("old\n")
    child = _write_in_child(target, ROWS)
    deadline = time.monotonic() + 60
    while not _temporaries(tmp_path) or os.path.getsize(tmp_path / _temporaries(tmp_path)[0]) == 0:
        assert child.poll() is None and time.monotonic() < deadline
        time.sleep(0.002)
    child.send_signal(signal.SIGTERM)
    assert child.wait(30) == 128 + signal.SIGTERM
    assert target.read_text() == "old\n" and _temporaries(tmp_path) == []


def test_sigterm_during_a_write_removes_the_temporary(tmp_path):
    sigterm_write_trial(tmp_path)


def test_sigterm_stops_a_command_cleanly(tmp_path):
    """`kill PID` on a running command: exit status 143 at once, the old output kept, nothing left."""
    out = tmp_path / "traj.csv"
    out.write_text("old\n")
    proc = subprocess.Popen([sys.executable, "-m", "codegen", "simulate", "--model", "friction_lugre",
                             "--set", "v_b=0.76", "--perturb", "x=0.1", "--t-end", "1e7", "--out", str(out)],
                            cwd=tmp_path, stderr=subprocess.PIPE, text=True)
    time.sleep(6)        # imports done, integrating (the run takes far longer)
    assert proc.poll() is None
    proc.send_signal(signal.SIGTERM)
    t0 = time.monotonic()
    assert proc.wait(30) == 128 + signal.SIGTERM, proc.stderr.read()
    assert time.monotonic() - t0 < 2
    assert "Traceback" not in proc.stderr.read()
    assert out.read_text() == "old\n" and _temporaries(tmp_path) == []


def test_temporaries_of_live_processes_and_other_files_are_kept(tmp_path):
    live = f"{TMP_PREFIX}{outputs._host_tag()}-{os.getppid()}-abc_12-x.csv"
    dead = f"{TMP_PREFIX}{outputs._host_tag()}-{_dead_pid()}-abc_12-x.csv"
    other_host = f"{TMP_PREFIX}00000000-{_dead_pid()}-abc_12-x.csv"
    for name in (live, dead, other_host, "x.csv.tmp", "notes.txt"):
        (tmp_path / name).write_text("keep?")
    write_text_atomic(tmp_path / "x.csv", "new\n")
    left = sorted(os.listdir(tmp_path))
    assert dead not in left
    assert sorted([live, other_host, "x.csv.tmp", "notes.txt", "x.csv"]) == left


def test_simulate_cli_replaces_its_csv_and_removes_stale_temporaries(tmp_path):
    stale = tmp_path / f"{TMP_PREFIX}{outputs._host_tag()}-{_dead_pid()}-k1-traj.csv"
    stale.write_text("t,x\n0,")                         # what a killed run leaves
    out = tmp_path / "traj.csv"
    out.write_text("old")
    r = subprocess.run([sys.executable, "-m", "codegen", "simulate", "--model", "friction_lugre",
                        "--set", "v_b=0.76", "--perturb", "x=0.1", "--t-end", "5", "--out", str(out)],
                       cwd=tmp_path, capture_output=True, text=True, env=dict(os.environ, MPLBACKEND="Agg"))
    assert r.returncode == 0, r.stderr
    assert not stale.exists() and _temporaries(tmp_path) == []
    data = np.loadtxt(out, delimiter=",", skiprows=5)      # four '#' lines, the column names
    assert out.read_text().splitlines()[4] == "t,x,v,z" and data[-1, 0] == pytest.approx(5.0)


# -- sweeps: the NetCDF write and the journal -------------------------------------------

def rl_square(point):
    """A cheap sweep task (module level: it describes itself by its name)."""
    return {"y": point["a"] ** 2, "k": int(point["a"] * 10)}


class Stop(Exception):
    pass


class StopAfter:
    def __init__(self, n: int):
        self.n, self.calls = n, 0

    def describe(self):
        return {"function": f"{__name__}.rl_square"}

    def __call__(self, point):
        self.calls += 1
        if self.calls > self.n:
            raise Stop
        return rl_square(point)


POINTS = {"a": [0.1 * k for k in range(8)]}


def test_sweep_netcdf_write_leaves_no_temporary_behind(tmp_path):
    out = tmp_path / "sweep.nc"
    legacy = tmp_path / f"sweep.nc.{_dead_pid()}-1402.tmp"           # earlier versions' name
    stale = tmp_path / f"{TMP_PREFIX}{outputs._host_tag()}-{_dead_pid()}-q-sweep.nc"
    legacy.write_bytes(b"")
    stale.write_bytes(b"CDF")
    ds = run_sweep(rl_square, POINTS, out=out, workers=1, progress=False)
    assert sorted(os.listdir(tmp_path)) == ["sweep.nc"]
    assert np.allclose(ds["y"].values, np.array(POINTS["a"]) ** 2)


def _interrupted(out) -> list[str]:
    with pytest.raises(Stop):
        run_sweep(StopAfter(5), POINTS, out=out, workers=1, progress=False)
    return open(journal_path(out)).read().splitlines()


def test_journal_line_edited_into_valid_json_is_detected_and_recomputed(tmp_path):
    out = tmp_path / "sweep.nc"
    lines = _interrupted(out)
    assert len(lines) >= 1 + 5
    rec = json.loads(lines[3])
    assert set(rec) == {"i", "result", "sum"}
    edited = dict(rec, result=dict(rec["result"], y=rec["result"]["y"] + 1.0))  # still valid JSON
    lines[3] = json.dumps(edited)
    Path(journal_path(out)).write_text("\n".join(lines) + "\n")
    again = StopAfter(10 ** 6)
    with pytest.warns(RuntimeWarning, match=rf"not matching their checksum .*line 4 \(point {rec['i']}\)"):
        ds = run_sweep(again, POINTS, out=out, workers=1, progress=False)
    assert again.calls == len(POINTS["a"]) - (len(lines) - 2)    # the edited point and the unfinished
    assert np.allclose(ds["y"].values, np.array(POINTS["a"]) ** 2)  # the edit did not get in


def test_record_moved_to_another_point_is_detected(tmp_path):
    """The checksum covers the point index: a record copied under another index is refused."""
    out = tmp_path / "sweep.nc"
    lines = _interrupted(out)
    rec = json.loads(lines[1])
    lines.append(json.dumps(dict(rec, i=len(POINTS["a"]) - 1)))
    Path(journal_path(out)).write_text("\n".join(lines) + "\n")
    with pytest.warns(RuntimeWarning, match="not matching their checksum"):
        ds = run_sweep(rl_square, POINTS, out=out, workers=1, progress=False)
    assert np.allclose(ds["y"].values, np.array(POINTS["a"]) ** 2)


def test_journal_of_the_format_before_checksums_is_accepted_with_one_warning(tmp_path):
    out = tmp_path / "sweep.nc"
    lines = _interrupted(out)
    head = json.loads(lines[0])
    head["format"] = "codegen-sweep-journal/1"
    old = [json.dumps(head, sort_keys=True)] + [
        json.dumps({k: v for k, v in json.loads(ln).items() if k != "sum"}) for ln in lines[1:]]
    Path(journal_path(out)).write_text("\n".join(old) + "\n")
    again = StopAfter(10 ** 6)
    with pytest.warns(RuntimeWarning, match=r"\d record\(s\) of a journal written before lines had check"):
        ds = run_sweep(again, POINTS, out=out, workers=1, progress=False)
    assert again.calls == len(POINTS["a"]) - (len(lines) - 1)
    assert np.allclose(ds["y"].values, np.array(POINTS["a"]) ** 2)
