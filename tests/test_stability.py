"""Linear stability: Hopf points, curves and closed forms against independent computations."""

from __future__ import annotations

import math

import matplotlib.image as mpimg
import numpy as np
import pytest

from codegen.analysis import (
    delay_switches,
    gain_delay_curves,
    hopf_curves,
    hopf_points,
    stability_chart,
)
from codegen.analysis.spectrum import count_unstable, rightmost_roots
from codegen.build.extension import load_extension
from codegen.models import get_model

EXT = load_extension()


def test_wright_hopf_at_pi_over_2():
    (h,) = hopf_points("wright", None, "a", (0.5, 6.0))
    assert h.value == pytest.approx(math.pi / 2, abs=1e-12)
    assert h.omega == pytest.approx(math.pi / 2, abs=1e-12)
    assert h.crossing == "+"


@pytest.mark.parametrize("params", [{"Kc": 0.0}, {"Kc": 0.5, "T": 1.0}, {"Kc": 1.2, "T": 2.5}])
@pytest.mark.parametrize("model", ["friction_lugre", "friction_lugre_vdamp", "friction_stribeck"])
def test_hopf_points_agree_with_pseudospectral_roots(model, params):
    """At each Newton Hopf point the rightmost pair is ±i omega (1e-8), and the count of
    unstable roots changes by 2 across it in the direction reported."""
    pts = hopf_points(model, params, "v_b", (0.05, 2.0))
    assert pts, "the friction oscillator has Hopf points in v_b for these controls"
    for h in pts:
        roots = rightmost_roots(model, h.params, 4)
        assert np.min(np.abs(roots - 1j * h.omega)) < 1e-8 * max(1, h.omega)
        d = 1e-4 * max(1, h.value)
        below = count_unstable(model, dict(h.params, v_b=h.value - d))
        above = count_unstable(model, dict(h.params, v_b=h.value + d))
        assert above - below == (2 if h.crossing == "+" else -2)


def test_uncontrolled_flagship_is_stable_above_its_upper_hopf_point():
    pts = hopf_points("friction_lugre", {"Kc": 0.0}, "v_b", (0.05, 3.0))
    assert [h.crossing for h in pts] == ["+", "-"]
    assert count_unstable("friction_lugre", {"Kc": 0.0, "v_b": pts[-1].value + 0.05}) == 0
    assert count_unstable("friction_lugre", {"Kc": 0.0, "v_b": 0.5 * (pts[0].value + pts[1].value)}) == 2


@pytest.mark.parametrize("model", ["wright", "delayed_duffing", "friction_lugre", "linear_dde"])
def test_delay_switches_match_hopf_points_in_T(model):
    params = {"a": 1.0} if model in ("wright", "linear_dde") else (
        {"Kc": 0.8, "v_b": 0.4} if model.startswith("friction") else {"k": 0.4})
    exact = delay_switches(model, params, T_max=12.0)
    found = hopf_points(model, params, "T", (0.05, 12.0))
    assert len(exact) == len(found) > 0
    for a, b in zip(exact, found):
        assert a.value == pytest.approx(b.value, rel=1e-10)
        assert a.omega == pytest.approx(b.omega, rel=1e-10)
        assert a.crossing == b.crossing


def test_wright_delay_switch_is_classic():
    (first, *_), = [delay_switches("wright", {"a": 1.0}, T_max=10.0)]
    assert first.value == pytest.approx(math.pi / 2) and first.omega == pytest.approx(1.0)


@pytest.fixture(scope="module")
def kc_t_curves():
    return hopf_curves("friction_lugre", {"v_b": 0.4}, ("Kc", 0.0, 3.0), ("T", 0.05, 10.0))


KC_T_BOX = (0.0, 3.0, 0.05, 10.0)


def _closed_form_in_box(branches: int = 8) -> list[np.ndarray]:
    """Points (scaled to the unit square) of every closed-form (Kc, T) branch inside the box
    (1 % margin: a curve leaving through an edge ends there), one array per branch met."""
    x0, x1, y0, y1 = KC_T_BOX
    w = np.linspace(1e-3, 6.0, 6000)
    out = []
    for cf in gain_delay_curves("friction_lugre", {"v_b": 0.4}, w, branches=branches):
        u, v = (cf.x - x0) / (x1 - x0), (cf.y - y0) / (y1 - y0)
        inside = (u > 0.01) & (u < 0.99) & (v > 0.01) & (v < 0.99)
        if inside.any():
            out.append(np.c_[u[inside], v[inside]])
    return out


def _distance_to_polylines(pts: np.ndarray, curves) -> np.ndarray:
    x0, x1, y0, y1 = KC_T_BOX
    best = np.full(len(pts), np.inf)
    for c in curves:
        xy = np.c_[(c.x - x0) / (x1 - x0), (c.y - y0) / (y1 - y0)]
        a, ab = xy[:-1], np.diff(xy, axis=0)
        L2 = np.maximum((ab**2).sum(1), 1e-300)
        for i, q in enumerate(pts):
            t = np.clip(((q - a) * ab).sum(1) / L2, 0.0, 1.0)
            best[i] = min(best[i], np.hypot(*(a + t[:, None] * ab - q).T).min())
    return best


def test_continuation_finds_every_closed_form_branch(kc_t_curves):
    """Every closed-form branch k that crosses the box lies on a continuation curve: its
    points within half the longest continuation step of the polylines (the sagitta of a
    chord is at most half its length).  A dropped branch leaves points ~0.6 away."""
    x0, x1, y0, y1 = KC_T_BOX
    branches = _closed_form_in_box()
    assert len(branches) == 3 and len(kc_t_curves) == 3
    steps = [np.hypot(np.diff(c.x) / (x1 - x0), np.diff(c.y) / (y1 - y0)).max() for c in kc_t_curves]
    tol = 0.5 * max(steps)
    assert tol < 0.05
    for pts in branches:
        assert _distance_to_polylines(pts, kc_t_curves).max() < tol


def test_continuation_points_are_hopf_points(kc_t_curves):
    m = get_model("friction_lugre")
    base = m.resolve({"v_b": 0.4})
    for c in kc_t_curves:
        for k in range(1, len(c.x) - 1, 5):   # interior points are corrector-accurate
            p = np.array(m.param_vector(dict(base, Kc=c.x[k], T=c.y[k])))
            D, Dl, _ = EXT.char_eval(m.name, p, 1j * c.omega[k], False)
            assert abs(D) <= 1e-9 * abs(Dl) * max(1, c.omega[k])


def test_closed_form_matches_continuation(kc_t_curves):
    """The (Kc, T) curves from W(omega) in closed form against continuation: 1e-8."""
    base = {"v_b": 0.4}
    for c in kc_t_curves:
        inner = slice(1, len(c.x) - 1)
        w = c.omega[inner]
        closed = gain_delay_curves("friction_lugre", base, w, branches=6)
        err = np.min([np.hypot(cf.x - c.x[inner], cf.y - c.y[inner]) for cf in closed], axis=0)
        assert np.nanmax(err) < 1e-8


def test_chart_labels_agree_with_pseudospectral_counts():
    """Every cell of an 8 x 8 chart with regions of 0, 2 and 4 unstable roots: the counts
    propagated across the curves equal the pseudospectral counts."""
    ch = stability_chart("friction_lugre", {"v_b": 0.4}, ("Kc", 0.0, 3.0), ("T", 0.05, 10.0), labels=8)
    assert {0, 2, 4} <= set(np.unique(ch.unstable).astype(int))
    for i, kc in enumerate(ch.gx):
        for j, t in enumerate(ch.gy):
            n = count_unstable("friction_lugre", {"v_b": 0.4, "Kc": kc, "T": t})
            assert ch.unstable[j, i] == n, (kc, t)


@pytest.mark.parametrize("call, match", [
    (lambda: hopf_points("friction_lugre", None, "v_b", (1.0, 1.0)), "hi > lo"),
    (lambda: hopf_points("friction_lugre", None, "v_b", (2.0, 1.0)), "hi > lo"),
    (lambda: hopf_points("friction_lugre", None, "vb", (0.1, 1.0)), "no parameter 'vb'"),
    (lambda: hopf_points("friction_lugre", None, "v_b", (0.1, np.inf)), "finite"),
    (lambda: hopf_points("friction_lugre", None, "v_b", (-1.0, 1.0)), "v_b must be > 0"),
    (lambda: hopf_curves("friction_lugre", None, ("Kc", 0, 1), ("Kc", 0, 2)), "different parameters"),
    (lambda: hopf_curves("friction_lugre", None, ("Kc", 0, 1), ("Tau", 0, 2)), "no parameter 'Tau'"),
    (lambda: hopf_curves("friction_lugre", None, ("Kc", 1, 0), ("T", 0.1, 2)), "hi > lo"),
    (lambda: hopf_points("friction_lugre", {"Kc": np.nan}, "v_b", (0.1, 1.0)), "Kc must be finite"),
])
def test_bad_input(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_continuation_reports_where_it_stopped():
    m = get_model("friction_lugre")
    (h,) = [q for q in hopf_points(m, {"v_b": 0.4, "T": 1.0}, "Kc", (0.0, 3.0))][:1]
    p = np.array(m.param_vector(h.params))
    r = EXT.hopf_continue(m.name, p, m.param_names.index("Kc"), m.param_names.index("T"),
                          (0.0, 3.0, 0.05, 10.0), h.omega, 1, (0.01, 1e-7, 0.03), 1e-12, 8, 5)
    assert r["status"] == 3 and "buffer full" in r["message"]
    assert len(np.frombuffer(r["x"])) == 5


def _cli(args, cwd):
    import subprocess
    import sys
    return subprocess.run([sys.executable, "-m", "codegen", *args], cwd=cwd, capture_output=True, text=True)


def test_hopf_cli_json(tmp_path):
    import json
    r = _cli(["hopf", "--vary", "v_b", "--range", "0.05", "3", "--set", "Kc=0.5", "--set", "T=1", "--json"],
             tmp_path)
    assert r.returncode == 0, r.stderr
    pts = json.loads(r.stdout)["hopf_points"]
    api = hopf_points("friction_lugre", {"Kc": 0.5, "T": 1.0}, "v_b", (0.05, 3.0))
    assert [(p["param"], p["crossing"]) for p in pts] == [("v_b", h.crossing) for h in api]
    assert [p["value"] for p in pts] == pytest.approx([h.value for h in api], rel=1e-12)


def test_chart_and_surface_cli_write_files(tmp_path):
    import json
    r = _cli(["chart", "--x", "Kc", "0", "3", "--y", "T", "0.05", "10", "--set", "v_b=0.4",
              "--labels", "8", "--out", "chart.png"], tmp_path)
    assert r.returncode == 0, r.stderr
    js = json.loads((tmp_path / "chart.json").read_text())
    assert js["x"] == "Kc" and len(js["curves"]) == len(_closed_form_in_box())
    # the shading against the exact areas: tests/test_figures.py; here, the command drew it
    img = mpimg.imread(tmp_path / "chart.png")[..., :3]
    assert (img < 0.9).any(axis=2).mean() > 0.3
    r = _cli(["surface", "--out", "surface.png"], tmp_path)
    assert r.returncode == 0, r.stderr
    img = mpimg.imread(tmp_path / "surface.png")[..., :3]
    drawn = np.ptp(img, axis=2) > 0.1          # coloured (not grey or white) pixels: the surface
    assert drawn.mean() > 0.05
    bad = _cli(["chart", "--x", "Kc", "0", "3", "--y", "Kc", "0", "1"], tmp_path)
    assert bad.returncode == 2 and "different parameters" in bad.stderr
