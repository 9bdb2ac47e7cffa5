"""`python -m codegen reproduce --quick`: every figure, and findings computed, not written."""

from __future__ import annotations

import json
import os
import pty
import subprocess
import sys
import threading
from concurrent.futures import ThreadPoolExecutor

import matplotlib.image as mpimg
import numpy as np
import pytest

FIGURES = ["friction_hysteresis", "chart_Kc_T", "chart_vb_Kc", "stability_surface", "time_histories",
           "bifurcation_uncontrolled", "bifurcation_controlled", "bifurcation_reentrant",
           "lyapunov_stick_slip"]


def _run(tmp_path, *extra):
    """Run the quick reproduction with stderr on a pseudo-terminal (the progress bar shows on terminals)."""
    out = tmp_path / "res"
    master, slave = pty.openpty()
    chunks: list[bytes] = []

    def drain():
        while True:
            try:
                data = os.read(master, 65536)
            except OSError:          # the terminal closed
                return
            if not data:
                return
            chunks.append(data)

    reader = threading.Thread(target=drain, daemon=True)
    reader.start()
    try:
        r = subprocess.run([sys.executable, "-m", "codegen", "reproduce", "--quick", "--out", str(out),
                            *extra], cwd=tmp_path, stdout=subprocess.PIPE, stderr=slave, text=True)
    finally:
        os.close(slave)
    reader.join(timeout=10)
    os.close(master)
    r.stderr = b"".join(chunks).decode(errors="replace")
    return r, out


def _colours(img: np.ndarray) -> int:
    """Distinct 8-bit RGB colours of an image (each packed into one integer: a 1-D unique, not rows)."""
    q = (img[..., :3] * 255).astype(np.uint8).astype(np.uint32)
    return len(np.unique((q[..., 0] << 16) | (q[..., 1] << 8) | q[..., 2]))


#: the variant without the Stribeck drop (mu_s close to mu_k), quiet
NO_DROP = ("--set", "mu_s=0.26", "--quiet")


@pytest.fixture(scope="module")
def runs(request, tmp_path_factory):
    """P0's reproduction and, when its test is selected, the variant's, at once on two threads.

    The suite runs one test at a time; the two runs are subprocesses independent of each other
    (each in a folder of its own), so they share the two cores.
    """
    selected = {item.originalname for item in request.session.items if item.module is request.module}
    pool = ThreadPoolExecutor(max_workers=2, thread_name_prefix="reproduce")
    futures = {"p0": pool.submit(_run, tmp_path_factory.mktemp("p0"))}
    if "test_report_follows_the_computation" in selected:
        futures["no_drop"] = pool.submit(_run, tmp_path_factory.mktemp("no_drop"), *NO_DROP)
    yield futures
    pool.shutdown(wait=True)


@pytest.fixture(scope="module")
def p0_run(runs):
    return runs["p0"].result()


def test_quick_reproduction_writes_every_figure_and_the_report(p0_run):
    r, out = p0_run
    assert r.returncode == 0, r.stderr[-3000:]
    for name in FIGURES:
        # content, not size: a figure whose plotting failed silently is (nearly) blank
        img = mpimg.imread(out / f"{name}.png")[..., :3]
        assert (img < 0.9).any(axis=2).mean() > 0.03, name
        assert _colours(img) > 20, name
        assert (out / f"{name}.pdf").read_bytes().startswith(b"%PDF"), name
    text = (out / "report.md").read_text()
    assert text.count("**holds**") == 4
    nums = json.loads((out / "report.json").read_text())
    assert nums["findings"] == {"1": True, "2": True, "3": True, "4": True}
    kinds = [k for _, _, k in nums["uncontrolled_hopf"]]
    assert kinds[-1] == "subcritical"
    ly = nums["lyapunov_stick_slip"]
    # what was measured is reported with its errors (the values are findings, checked against JiTCDDE
    # in tests/test_lyapunov.py, never locked in here): where the simulation finds the attractor off
    # period 1, the largest exponent is sampled across that window and each point is called
    # chaotic exactly when it is positive beyond 4 standard errors
    assert len(ly["v_b"]) == len(ly["exponents"]) == len(ly["stderr"])
    if ly["window_simulated"] is not None:
        lo, hi = ly["window_simulated"]
        assert len(ly["dense"]) >= 6 and all(lo <= d["v_b"] <= hi for d in ly["dense"])
        assert "Largest exponent at" in text
    for d in ly["dense"]:
        assert np.isfinite(d["lambda_1"]) and d["stderr"] > 0
        assert (d["v_b"] in ly["chaotic_at"]) == (d["lambda_1"] > 4 * d["stderr"] and d["lambda_1"] > 1e-3)
    assert ("**Chaos at Kc = 0**" in text) == bool(ly["chaotic_at"])
    # the period-doubling sequence by branch switching: each value with its status and accuracy
    dbl = nums["period_doublings"]
    if dbl is not None:
        assert "period-doubling sequence at Kc = 0" in text
        img = mpimg.imread(out / "period_doubling_window.png")[..., :3]
        assert (img < 0.9).any(axis=2).mean() > 0.03
        assert np.all(np.diff(dbl["values"]) > 0) and len(dbl["ratios"]) == max(0, len(dbl["values"]) - 2)
        for st, te, tr, br in zip(dbl["status"], dbl["test_errors"], dbl["trivial_errors"], dbl["brackets"]):
            assert (st == "located") == (br is None)
            if st == "located":
                assert te <= 1e-6 and tr <= 1e-6
    # progress on the terminal: every step counted (6 steps, the orbit branches, 3 diagrams, the
    # subcritical controlled branch, the danger zone, the Lyapunov exponents), and the sweeps' own bars
    assert "reproduce: 100%" in r.stderr and "13/13" in r.stderr
    assert "bifurcation sweep in v_b" in r.stderr


def test_report_follows_the_computation(tmp_path, runs, p0_run):
    """Without the Stribeck drop (mu_s close to mu_k) there is no negative damping: the
    uncontrolled system has no Hopf point and finding 1 must be reported as not holding."""
    r, out = runs["no_drop"].result() if "no_drop" in runs else _run(tmp_path, *NO_DROP)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "reproduce:" not in r.stderr and "bifurcation sweep" not in r.stderr    # --quiet
    text = (out / "report.md").read_text()
    assert "1. No Hopf point of the uncontrolled system found: **does not hold**" in text
    assert text != (p0_run[1] / "report.md").read_text()


def test_unwritable_output_folder(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    r = subprocess.run([sys.executable, "-m", "codegen", "reproduce", "--quick",
                        "--out", str(blocker / "sub")], cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 2 and "--out" in r.stderr and "Traceback" not in r.stderr
