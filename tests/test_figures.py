"""Figures checked by content: the chart's shading against exact areas and independent spectra,
one label per region, the legend, and the criticality curve on the surface."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from scipy import ndimage  # noqa: E402

from codegen import stability_chart  # noqa: E402
from codegen.analysis.raster import chart_raster, line_crossings  # noqa: E402
from codegen.analysis.spectrum import count_unstable  # noqa: E402
from codegen.models import get_model  # noqa: E402
from codegen.paper.figures import SHADES, draw_chart, draw_surface  # noqa: E402
from codegen.paper.surface import compute_surface, criticality_segments  # noqa: E402

M = get_model("friction_lugre")
CASES = {"vb_Kc": ({"T": 1.0}, ("v_b", 0.05, 1.5), ("Kc", 0.0, 3.0)),
         "Kc_T": ({"v_b": 0.3}, ("Kc", 0.0, 3.0), ("T", 0.05, 10.0))}


@pytest.fixture(scope="module", params=sorted(CASES))
def chart(request):
    params, x, y = CASES[request.param]
    return params, stability_chart(M, params, x, y, labels=10)


def _interior(counts: np.ndarray, j: int, i: int, r: int = 4) -> bool:
    win = counts[max(0, j - r):j + r + 1, max(0, i - r):i + r + 1]
    return bool(np.all(win == counts[j, i]))


def test_raster_counts_agree_with_independent_spectra(chart):
    """At pixels away from every boundary the raster count equals the pseudospectral count."""
    params, ch = chart
    r = chart_raster(M, params, ch, 240, 160)
    assert r.counts.shape == (160, 240)
    assert len(np.unique(r.counts)) >= 2            # the chart has more than one region
    rng = np.random.default_rng(7)
    checked = 0
    for c in np.unique(r.counts):                   # at least one point in every count present
        js, is_ = np.nonzero(r.counts == c)
        for k in rng.permutation(len(js)):
            if _interior(r.counts, js[k], is_[k]):
                vals = M.resolve({**params, ch.x_name: r.xs[is_[k]], ch.y_name: r.ys[js[k]]})
                assert count_unstable(M, vals) == c, (c, r.xs[is_[k]], r.ys[js[k]])
                checked += 1
                break
    assert checked == len(np.unique(r.counts))


def test_raster_rows_change_exactly_at_the_curves(chart):
    """Each row's count changes only at crossings of the drawn polylines (to a fraction of a pixel)."""
    params, ch = chart
    r = chart_raster(M, params, ch, 300, 120)
    dx = (r.extent[1] - r.extent[0]) / 300
    for j in range(0, 120, 7):
        drawn = sorted(x for x, _ in line_crossings(ch.curves, 1, r.ys[j]))
        exact = [x for x, _ in r.crossings[j]]
        assert len(exact) == len(drawn)
        # the polylines interpolate Newton-accurate points: within one pixel of the polished crossing
        assert np.all(np.abs(np.array(exact) - np.array(drawn)) < dx)
        changes = r.xs[1:][np.diff(r.counts[j]) != 0]
        for xc in changes:
            assert min(abs(xc - e) for e in exact) <= dx


def _render(fig) -> np.ndarray:
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())[..., :3].astype(int)


def test_png_shading_matches_the_exact_areas(chart, tmp_path):
    """The saved figure shows the exact regions, pixel by pixel.

    (a) The raster's share of each count equals the region's exact area (from
    the crossings) to ``crossings / nx``: each row is off by at most one pixel
    per crossing.  (b) A 600 x 400 px figure of a 600 x 400 raster shows every
    pixel not covered by a curve or a label (``hidden``) in the grey of that
    pixel's count (nearest-neighbour, so no resampling error).
    """
    params, ch = chart
    fig, ax = plt.subplots(figsize=(6, 4), dpi=100)
    fig.subplots_adjust(0, 0, 1, 1)
    ax.set_axis_off()
    d = draw_chart(ax, ch, M, params, raster=(600, 400), legend=False)
    fig.savefig(tmp_path / "chart.png", dpi=100)
    img = plt.imread(tmp_path / "chart.png")[..., :3]
    plt.close(fig)
    r = d["raster"]
    areas = r.areas()
    assert abs(sum(areas.values()) - 1.0) < 1e-12
    worst = max(len(c) for c in r.crossings)
    for count, a in areas.items():
        assert abs(float(np.mean(r.counts == count)) - a) <= worst / 600, count
    px = np.round(img * 255).astype(int)
    assert px.shape[:2] == (400, 600)
    rgb = np.array([[int(s[k:k + 2], 16) for k in (1, 3, 5)] for s in SHADES])
    which = np.full(px.shape[:2], -1)
    for k, c in enumerate(rgb):
        which[np.all(np.abs(px - c) <= 1, axis=-1)] = k
    shown = which >= 0
    hidden = 1.0 - shown.mean()
    assert hidden < 0.05                                   # curves and labels cover little
    truth = chart_raster(M, params, ch, 600, 400).counts       # computed apart from the drawing
    expected = np.clip(truth[::-1] // 2, 0, len(SHADES) - 1)    # image rows run top down
    assert np.mean(which[shown] != expected[shown]) < 1e-3
    for count, a in areas.items():                         # and so the figure's areas are exact
        assert abs(float(np.mean(which[shown] == count // 2)) - a) <= hidden + worst / 600


def test_one_label_per_region_inside_it(chart):
    params, ch = chart
    fig, ax = plt.subplots()
    d = draw_chart(ax, ch, M, params, raster=(300, 200))
    r = d["raster"]
    texts = [t for t in ax.texts]
    assert len(texts) == len(d["labels"]) >= 2
    regions = set()
    for (x, y, c), t in zip(d["labels"], texts):
        assert t.get_text() == str(c)
        i = int(np.argmin(np.abs(r.xs - x)))
        j = int(np.argmin(np.abs(r.ys - y)))
        assert r.counts[j, i] == c and _interior(r.counts, j, i, 2)   # inside, off the boundary
        comp, _ = ndimage.label(r.counts == c)
        regions.add((c, int(comp[j, i])))
    assert len(regions) == len(d["labels"])        # no region labelled twice
    big = sum(int(np.sum(ndimage.label(r.counts == c)[0] == k) >= 0.002 * r.counts.size)
              for c in np.unique(r.counts) for k in range(1, ndimage.label(r.counts == c)[1] + 1))
    assert big == len(d["labels"])                 # and every region of visible size labelled
    names = [h.get_label() for h in ax.get_legend().legend_handles]
    for c in np.unique(r.counts):
        assert any(n.startswith(f"{c} unstable roots") for n in names)
    assert any("subcritical" in n for n in names) and any("supercritical" in n for n in names)
    assert any("generalised Hopf" in n for n in names) == bool(d["generalised_hopf"])
    plt.close(fig)


def test_vb_kc_chart_marks_the_generalised_hopf_point():
    params, x, y = CASES["vb_Kc"]
    ch = stability_chart(M, params, x, y, labels=10)
    fig, ax = plt.subplots()
    d = draw_chart(ax, ch, M, params, raster=(200, 100))
    assert len(d["generalised_hopf"]) >= 1
    stars = [ln for ln in ax.lines if ln.get_marker() == "*"]
    assert len(stars) == len(d["generalised_hopf"])
    plt.close(fig)


def test_criticality_segments_follow_the_zero_level():
    """Synthetic surface: Re beta = v - 0.45 vanishes on v = 0.45, K = omega, T = v + omega (exact
    under bilinear interpolation); a NaN hole splits the curve in two."""
    v = np.linspace(0.0, 1.0, 21)
    w = np.linspace(0.5, 3.0, 26)
    V, W = np.meshgrid(v, w, indexing="ij")
    RB, K, T = V - 0.45, W.copy(), V + W
    segs = criticality_segments(v, w, K, T, RB)
    assert len(segs) == 1
    x, y, z = segs[0]
    np.testing.assert_allclose(x, 0.45, atol=1e-12)
    np.testing.assert_allclose(z, x + y, atol=1e-12)
    assert y.min() == pytest.approx(0.5) and y.max() == pytest.approx(3.0)
    K[:, 12:14] = np.nan
    assert len(criticality_segments(v, w, K, T, RB)) == 2
    assert criticality_segments(v, w, K, T, np.full_like(RB, np.nan)) == []


def test_surface_figure_shows_the_criticality_curve():
    surf = compute_surface(M, 16, 90)
    segs = surf["criticality_segments"]
    assert segs and sum(len(s[0]) for s in segs) >= 10
    fig = draw_surface(surf)
    px = _render(fig)
    plt.close(fig)
    black = np.all(px < 40, axis=-1).sum()
    red = ((px[..., 0] > 200) & (px[..., 2] < 150)).sum()
    blue = ((px[..., 2] > 200) & (px[..., 0] < 150)).sum()
    # the curve is a thick line of many pixels; both kinds of faces are in view
    assert black > 400 and red > 2000 and blue > 2000


# -- the danger-zone chart -------------------------------------------------------------------

@pytest.fixture(scope="module")
def danger():
    from codegen.analysis.orbits import danger_zone
    return danger_zone(M, {"T": 1.0}, ("v_b", 0.3, 1.2), ("Kc", 0.0, 0.5), labels=8, intervals=12)


def test_danger_raster_bistable_band_runs_from_hopf_point_to_fold(danger):
    """On each row the bistable pixels span exactly [subcritical Hopf point, fold of cycles]: the Hopf
    point located independently by hopf_points on that row, the fold from the fold curve."""
    from codegen import hopf_points
    from codegen.paper.figures import danger_raster

    r, codes = danger_raster(danger, M, (450, 150))
    dx = (r.extent[1] - r.extent[0]) / 450
    assert set(np.unique(codes)) == {0, 1, 2}
    rows = [j for j in range(150) if np.any(codes[j] == 1)]
    assert len(rows) > 20                                  # the band is tens of rows high
    fold = danger.fold_curves[0]
    assert np.all(np.diff(fold.y) < 0) or np.all(np.diff(fold.y) > 0)
    for j in rows[::6]:
        kc = float(r.ys[j])
        band = r.xs[codes[j] == 1]
        hopf = [h.value for h in hopf_points(M, {"T": 1.0, "Kc": kc}, "v_b", (0.3, 1.2))]
        pts = fold.at(y=kc)                                 # Newton on the fold system at this Kc
        assert len(pts) == 1 and pts[0].converged           # the fold curve is monotone in Kc here
        xf = pts[0].x
        assert min(abs(band[0] - h) for h in hopf) <= dx   # starts at a Hopf point
        assert abs(band[-1] - xf) <= dx                     # ends at the fold of cycles
        assert np.all(np.diff(band) < 1.5 * dx)             # one contiguous band
    fr = {k: float(np.mean(codes == k)) for k in (0, 1, 2)}
    assert abs(sum(fr.values()) - 1) < 1e-12 and 0.005 < fr[1] < 0.05


def test_danger_png_shows_the_regions(danger, tmp_path):
    from codegen.paper.figures import DANGER_COLOURS, DANGER_NAMES, danger_raster, draw_danger_chart

    fig, ax = plt.subplots(figsize=(6, 4), dpi=100)
    fig.subplots_adjust(0, 0, 1, 1)
    ax.set_axis_off()
    d = draw_danger_chart(ax, danger, M, raster=(600, 400), legend=False)
    fig.savefig(tmp_path / "danger.png", dpi=100)
    plt.close(fig)
    px = np.round(plt.imread(tmp_path / "danger.png")[..., :3] * 255).astype(int)
    which = np.full(px.shape[:2], -1)
    for k, c in DANGER_COLOURS.items():
        which[np.all(np.abs(px - [int(c[i:i + 2], 16) for i in (1, 3, 5)]) <= 1, axis=-1)] = k
    shown = which >= 0
    assert shown.mean() > 0.9
    truth = danger_raster(danger, M, (600, 400))[1][::-1]
    assert np.mean(which[shown] != truth[shown]) < 1e-3
    assert sorted(c for _, _, c in d["labels"]) == [0, 1, 2]           # one name per region
    names = [t.get_text() for t in ax.texts]
    assert sorted(names) == sorted(DANGER_NAMES.values())


def test_surface_command_refuses_a_grid_too_small(tmp_path):
    import subprocess
    import sys

    out = tmp_path / "s.png"
    r = subprocess.run([sys.executable, "-m", "codegen", "surface", "--n-vb", "1", "--out", str(out)],
                       capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 2 and "error: --n-vb must be >= 2" in r.stderr and not out.exists()


def test_surface_follows_the_set_parameters():
    """It used the model defaults whatever --set said (noticed in review)."""
    base = compute_surface(M, 8, 40)
    other = compute_surface(M, 8, 40, params={"mu_s": 0.5})
    both = np.isfinite(base["Kc"]) & np.isfinite(other["Kc"])
    assert both.any() and not np.allclose(base["Kc"][both], other["Kc"][both])
    again = compute_surface(M, 8, 40, params={})
    np.testing.assert_array_equal(np.nan_to_num(again["re_beta"]), np.nan_to_num(base["re_beta"]))
