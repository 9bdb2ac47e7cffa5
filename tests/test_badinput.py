"""Bad input on the command line: a clear ``error:`` naming the argument, exit 2, before any work.

Before, ``simulate --out /nonexistent/dir/traj.csv`` (an existing directory, ``/dev/full``,
``--plot`` likewise) raised a traceback after the whole integration had run.  Every case
here asks for work that would take far longer than the test's timeout (``--t-end 1e9``,
huge grids), so a pass shows the refusal came first.
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

LONG = ["--t-end", "1e9", "--perturb", "x=1"]


def _cases(tmp):
    d = str(tmp)
    cases = [
        (["simulate", *LONG, "--out", "/nonexistent/dir/traj.csv"], "--out"),
        (["simulate", *LONG, "--out", d], "--out"),
        (["simulate", *LONG, "--plot", "/nonexistent/dir/fig.png"], "--plot"),
        (["simulate", *LONG, "--plot", d], "--plot"),
        (["simulate", *LONG, "--out", os.path.join(d, "a.csv"), "--plot", os.path.join(d, "a.csv")],
         "same file"),
        (["chart", "--x", "Kc", "0", "3", "--y", "T", "0.05", "10", "--labels", "1000",
          "--out", "/nonexistent/c.png"], "--out"),
        (["chart", "--x", "Kc", "0", "3", "--y", "T", "0.05", "10", "--labels", "10**9"], "--labels"),
        (["chart", "--x", "Kc", "0", "3", "--y", "T", "0.05", "10", "--labels", "100000"], "--labels"),
        (["surface", "--out", d], "--out"),
        (["surface", "--branches", "1000000"], "--branches"),
        (["simulate", "--model", os.path.join(d, "missing.py")], "does not exist"),
        (["build", "--jobs", "0"], "--jobs"),
        # an extension nothing can write, refused before the work (it failed after it)
        (["simulate", *LONG, "--out", os.path.join(d, "traj.xyz")], "--out"),
        (["simulate", *LONG, "--plot", os.path.join(d, "fig.xyz")], "--plot"),
        (["danger", "--x", "v_b", "0.3", "1.2", "--y", "Kc", "0", "0.5", "--out", os.path.join(d, "d.csv")],
         "figure format"),
        (["chart", "--x", "Kc", "0", "3", "--y", "T", "0.05", "10", "--out", os.path.join(d, "c.txt")],
         "figure format"),
        (["surface", "--out", os.path.join(d, "s")], "figure format"),
    ]
    if os.path.exists("/dev/full"):
        cases.append((["simulate", *LONG, "--out", "/dev/full"], "not a regular file"))
    return cases


def test_bad_command_lines_fail_fast_and_clearly(tmp_path, capsys, monkeypatch):
    from codegen.cli import main
    monkeypatch.chdir(tmp_path)
    for argv, word in _cases(tmp_path):
        try:
            rc = main(argv)
        except SystemExit as e:  # argparse's own errors
            rc = e.code
        err = capsys.readouterr().err
        assert rc == 2, (argv, err[-1500:])
        assert word in err, (argv, err[-500:])
    assert sorted(os.listdir(tmp_path)) == []      # nothing written


def test_bad_output_path_as_a_process(tmp_path):
    r = subprocess.run([sys.executable, "-m", "codegen", "simulate", *LONG, "--out", str(tmp_path)],
                       cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.startswith("error: --out")


def test_model_file_that_exits_is_an_error_not_a_silent_exit(tmp_path):
    """A ``sys.exit(3)`` in a model file ended the command silently with code 3."""
    f = tmp_path / "rz_exits.py"
    f.write_text("import sys\nsys.exit(3)\n")
    r = subprocess.run([sys.executable, "-m", "codegen", "simulate", "--model", str(f)], cwd=tmp_path,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert r.stderr.startswith("error: --model") and "sys.exit(3)" in r.stderr


def test_output_rule_refuses_devices_but_not_devnull(tmp_path):
    from codegen.outputs import check_output_file
    assert check_output_file(os.devnull, "--out") == os.devnull
    if os.path.exists("/dev/full"):
        with pytest.raises(ValueError, match="--out '/dev/full' exists and is not a regular file"):
            check_output_file("/dev/full", "--out")
    with pytest.raises(ValueError, match="is a directory"):
        check_output_file(tmp_path, "--out")
