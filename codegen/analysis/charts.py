"""Stability charts with exact region counts, and the stability surface in (v_b, Kc, T)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..build.extension import extension_for_model
from ..model import DDEModel
from ..models import as_model
from ..simulate.validate import check_int, check_memory, check_options, check_pair
from .charfun import HopfCurve, check_range, crossing_rate, default_axis, pq_coefficients
from .chart_check import ChartCertificate, certify_chart
from .curves import gain_delay_curves, hopf_curves
from .hopf import check_engine
from .spectrum import count_unstable

__all__ = ["StabilityChart", "stability_chart", "stability_surface"]


@dataclass
class StabilityChart:
    """Hopf curves of a plane plus the number of unstable roots on a grid (region labels).

    Attributes
    ----------
    x_name, y_name : str
        The chart's parameters.
    curves : list of HopfCurve
        The Hopf curves (those reseeded by the certification included).
    gx, gy : ndarray
        The label grid, shapes ``(nx,)`` and ``(ny,)``; the box is
        ``gx[0]..gx[-1]`` by ``gy[0]..gy[-1]``.
    unstable : ndarray of int, shape ``(ny, nx)``
        Row ``j`` is ``y = gy[j]``, column ``i`` is ``x = gx[i]``: the number
        of characteristic roots with positive real part there (``-1`` when no
        count could be made: the certificate's notes say why).
    unresolved : ndarray of bool, shape ``(ny, nx)``, optional
        Grid points whose count the curves do not explain (labelled by the
        count at the point itself); None when the chart was not certified.
    certificate : ChartCertificate, optional
        What the certification checked (:func:`~codegen.analysis.chart_check.certify_chart`).
    """

    x_name: str
    y_name: str
    curves: list[HopfCurve]
    gx: np.ndarray
    gy: np.ndarray
    unstable: np.ndarray   # shape (len(gy), len(gx))
    unresolved: np.ndarray | None = None
    certificate: ChartCertificate | None = None

    @property
    def certified(self) -> bool:
        """Whether every label is a direct count and every change of count is explained by a curve."""
        return self.certificate is not None and self.certificate.certified

    def to_json(self) -> dict:
        """The chart as JSON-ready data.

        Keys: ``x``, ``y`` (parameter names); ``curves`` (list of ``{x, y,
        omega, message}``, NaN as null); ``grid_x`` (nx), ``grid_y`` (ny);
        ``unstable_roots``: ny lists of nx ints, **rows are y**
        (``unstable_roots[j][i]`` at ``x = grid_x[i], y = grid_y[j]``);
        ``unresolved``: the same layout, booleans (all false when certified;
        null when not certified); ``certificate``: the checks
        (:meth:`ChartCertificate.to_json`: counts, regions, lines scanned,
        edges checked, curves traced and added, disagreements found and left,
        unresolved points, rounds, ``certified`` and notes), or null.
        """
        unres = None if self.unresolved is None else np.asarray(self.unresolved, dtype=bool).tolist()
        return {"x": self.x_name, "y": self.y_name,
                "curves": [{"x": _clean(c.x), "y": _clean(c.y), "omega": _clean(c.omega),
                            "message": c.message} for c in self.curves],
                "grid_x": self.gx.tolist(), "grid_y": self.gy.tolist(),
                "unstable_roots": np.asarray(self.unstable).astype(int).tolist(),
                "unresolved": unres,
                "certificate": None if self.certificate is None else self.certificate.to_json()}

    def plot(self, ax=None, title: str | None = None):
        import matplotlib.pyplot as plt
        if ax is None:
            _, ax = plt.subplots(figsize=(6, 4.5))
        from matplotlib.colors import BoundaryNorm, ListedColormap
        top = int(max(2, np.nanmax(self.unstable)))
        levels = np.arange(-1, top + 2, 2)
        shades = ListedColormap([str(1 - 0.55 * i / max(1, len(levels) - 2)) for i in range(len(levels) - 1)])
        cs = ax.contourf(self.gx, self.gy, self.unstable, levels=levels, cmap=shades,
                         norm=BoundaryNorm(levels, shades.N))
        for c in self.curves:
            ax.plot(c.x, c.y, "k-", lw=1.2)
        if self.unresolved is not None and np.any(self.unresolved):
            # the grid cells of unresolved labels, hatched: their count is not explained by the curves
            ax.contourf(self.gx, self.gy, np.asarray(self.unresolved, dtype=float), levels=[0.5, 1.5],
                        colors="none", hatches=["////"])
        for j in range(0, len(self.gy), max(1, len(self.gy) // 6)):
            for i in range(0, len(self.gx), max(1, len(self.gx) // 6)):
                n = int(self.unstable[j, i])
                ax.text(self.gx[i], self.gy[j], "S" if n == 0 else str(n), fontsize=7,
                        ha="center", va="center", color="tab:blue" if n == 0 else "tab:red")
        ax.set_xlabel(f"{self.x_name} (non-dimensional)")
        ax.set_ylabel(f"{self.y_name} (non-dimensional)")
        ax.set_xlim(self.gx[0], self.gx[-1])
        ax.set_ylim(self.gy[0], self.gy[-1])
        if title:
            ax.set_title(title)
        return ax, cs


def _clean(a: np.ndarray) -> list:
    return [None if not np.isfinite(v) else float(v) for v in np.asarray(a, dtype=float)]


def _row_crossings(curves: list[HopfCurve], yv: float) -> list[tuple[float, float]]:
    """Points ``(x, omega)`` where the polylines cross the horizontal line ``y = yv``."""
    out = []
    for c in curves:
        d = c.y - yv
        k = np.nonzero((d[:-1] * d[1:] <= 0) & (d[:-1] != d[1:]))[0]
        for i in k:
            s = d[i] / (d[i] - d[i + 1])
            out.append((float(c.x[i] + s * (c.x[i + 1] - c.x[i])),
                        float(c.omega[i] + s * (c.omega[i + 1] - c.omega[i]))))
    return out


def _reference_count(ext, m: DDEModel, vals: dict) -> int:
    """Unstable roots at one point: exact polynomial roots when there is no delayed term."""
    if len(m.delays) != 1:
        return int(count_unstable(m, vals))
    p = np.ascontiguousarray(m.param_vector(vals), dtype=float)
    P, Q = pq_coefficients(ext, m.name, p)
    if not np.any(Q):
        r = np.polynomial.polynomial.polyroots(np.trim_zeros(P, "b"))
        return int(np.sum(r.real > 0))
    return int(count_unstable(m, vals))


def _compiled_labels(ext, m: DDEModel, vals: dict, ix: int, iy: int, curves: list[HopfCurve],
                     gx: np.ndarray, gy: np.ndarray) -> np.ndarray:
    p = np.ascontiguousarray(m.param_vector(vals), dtype=float)
    n = [0]
    for c in curves:
        n.append(n[-1] + len(c.x))
    cat = [np.ascontiguousarray(np.concatenate([getattr(c, k) for c in curves]) if curves else np.zeros(0))
           for k in ("x", "y", "omega")]
    args = (m.name, p, ix, iy, *cat, n, gx, gy)
    r = ext.chart_label(*args, -1)
    if r["status"] == _NEED_REF:
        corner = {m.param_names[ix]: float(gx[0]), m.param_names[iy]: float(gy[0])}
        ref = count_unstable(m, dict(vals, **corner))
        r = ext.chart_label(*args, int(ref))
    if r["status"] != 0:
        raise RuntimeError(f"region labels: {r['message']}")
    return np.frombuffer(r["counts"]).reshape(len(gy), len(gx)).copy()


_NEED_REF = -43  # DDE_CHART_NEED_REF (csrc/dde_chart.h)


def stability_chart(model: str | DDEModel, params: Mapping[str, float] | None = None,
                    x: tuple | str | None = None, y: tuple | str | None = None, *,
                    labels: int = 20, engine: str = "compiled", certify: bool = True,
                    rounds: int = 4, **kw) -> StabilityChart:
    """Hopf curves (continuation) and region labels: the number of unstable roots on a grid.

    With ``certify=True`` (the default) the chart checks itself
    (:func:`~codegen.analysis.chart_check.certify_chart`): every label is the
    pseudospectral count of unstable roots at a point of its region (grid
    points joined by grid edges no curve crosses), cross-checked at a second
    interior point; along every grid edge a curve crosses, the counts must
    differ by the sum of the crossing steps (``±2``, the sign of
    ``Re dlam/dq``); along the grid lines where the Hopf points are complete
    and cheap (one delay; a delay entering linearly) every Hopf point must lie
    on a traced curve.  A disagreement is located on one grid edge, that edge
    is scanned for Hopf points and each new point continued into a curve; the
    check is repeated (up to ``rounds`` times).  What still disagrees is
    flagged in ``unresolved`` and counted in ``certificate``, never silently
    labelled.  Curve ends on the box edge are Newton points on the edge.

    With ``certify=False`` the labels are propagated (the previous, cheaper
    method): along each grid row (fixed ``y``) the count at ``x = lo`` is
    computed once (from the roots of ``P`` when the delayed term vanishes
    there, as at ``Kc = 0``; else from the pseudospectral rightmost roots),
    then updated by ``±2`` where the row crosses a Hopf curve; they are only
    as good as the curves are complete.  There ``engine="compiled"`` computes
    the labels in C (``dde_chart_label``) and ``engine="python"`` is the
    reference implementation (a count per row).
    Real roots crossing at ``lam = 0`` have no Hopf curve (they do not occur at
    a sliding equilibrium of the friction oscillator, where ``D(0) != 0``): the
    propagated labels ignore them; the certified chart locates them on the
    grid lines where ``D(0)`` changes sign and steps the count by ``±1``.

    Parameters
    ----------
    model : str or DDEModel
    params : mapping, optional
    x, y : (name, lo, hi), optional
        A bare name takes the parameter's declared ``bounds``; ``None`` the model's
        ``default_plane`` (``Kc``, ``T`` for the friction oscillator; required otherwise).
    labels : int
        Grid points per axis (>= 2).
    engine : {"compiled", "python"}
        Of the first trace of the curves (:func:`hopf_curves`).
    certify : bool
        Labels by direct counts with the completeness check (default), or
        propagated labels.
    rounds : int
        Rounds of check and reseed of the certification (>= 1).
    **kw
        Passed to :func:`hopf_curves` (``lines``, ``h``, ``hmax``, ``tol``,
        ``maxpts``; the continuation options also serve the reseeded curves).

    Returns
    -------
    StabilityChart
        ``unstable`` has shape ``(labels, labels)``, rows ``y``; certified
        charts also carry ``unresolved`` and ``certificate``.

    References
    ----------
    D. Breda, S. Maset, R. Vermiglio, SIAM J. Sci. Comput. 27 (2005) 482-495.
    """
    m = as_model(model)
    check_options(kw, ("lines", "h", "hmax", "tol", "maxpts"), "stability_chart")
    check_int(labels, "labels", 2, 1000, "labels * labels counts of the characteristic roots")
    if len(m.delays) != 1:
        check_engine(engine)
        engine = "python"  # the chart core is one-delay: labels counted per row
    x, y = default_axis(m, x, 0, "x"), default_axis(m, y, 1, "y")
    curves = hopf_curves(m, params, x, y, engine=engine, **kw)
    if not isinstance(labels, int) or isinstance(labels, bool) or labels < 2:
        raise ValueError(f"labels must be an integer >= 2, got {labels!r}")
    if not isinstance(certify, bool):
        raise ValueError(f"certify must be True or False, got {certify!r}")
    if isinstance(rounds, bool) or not isinstance(rounds, (int, np.integer)) or not 1 <= rounds <= 50:
        raise ValueError(f"rounds must be an integer in [1, 50], got {rounds!r}")
    vals = m.resolve(params, scope="equilibrium")
    ext = extension_for_model(m)
    ix = m.param_names.index(x[0])
    iy = m.param_names.index(y[0])
    gx = np.linspace(float(x[1]), float(x[2]), labels)
    gy = np.linspace(float(y[1]), float(y[2]), labels)
    if certify:
        cont = (kw.get("h", 0.01), kw.get("hmax", 0.03), kw.get("tol", 1e-12), kw.get("maxpts", 20000))
        try:
            curves_c, cnt, unres, cert = certify_chart(m, ext, vals, ix, iy, curves, gx, gy, cont=cont,
                                                       rounds=int(rounds))
            return StabilityChart(x[0], y[0], curves_c, gx, gy, cnt, unres, cert)
        except (ValueError, RuntimeError, np.linalg.LinAlgError) as exc:
            # a count or a curve failed numerically: the propagated labels, every one flagged
            failed = ChartCertificate(curves_traced=len(curves), notes=[f"certification failed: {exc}"],
                                      unresolved=labels * labels, disagreements_left=1,
                                      curves_truncated=sum(1 for c in curves if c.truncated))
            try:
                chart = stability_chart(m, params, x, y, labels=labels, engine=engine, certify=False, **kw)
            except (ValueError, RuntimeError, np.linalg.LinAlgError) as exc2:
                # no count anywhere (e.g. no equilibrium over part of the box): -1, the curves kept
                failed.notes.append(f"propagated labels failed too: {exc2}")
                chart = StabilityChart(x[0], y[0], curves, gx, gy, np.full((labels, labels), -1, dtype=int))
            chart.unresolved = np.ones((labels, labels), dtype=bool)
            chart.certificate = failed
            return chart
    if engine == "compiled":
        cnt = _compiled_labels(ext, m, vals, ix, iy, curves, gx, gy)
        return StabilityChart(x[0], y[0], curves, gx, gy, cnt.astype(int))
    cnt = np.zeros((labels, labels), dtype=int)
    base = np.ascontiguousarray(m.param_vector(vals), dtype=float)
    for j, yv in enumerate(gy):
        row = dict(vals, **{y[0]: yv})
        ref = _reference_count(ext, m, dict(row, **{x[0]: gx[0]}))
        steps = np.zeros(labels, dtype=int)
        for xc, wc in _row_crossings(curves, yv):
            p = base.copy()
            p[ix], p[iy] = xc, yv
            r = ext.hopf_newton(m.name, p, ix, wc, 1e-13, 20)  # polish onto the row
            if r["status"] == 0:
                xc, wc = r["value"], r["omega"]
                p[ix] = xc
            d = crossing_rate(ext, m.name, p, wc, ix)
            steps[gx >= xc] += 2 if d > 0 else -2
        cnt[j] = ref + steps
    return StabilityChart(x[0], y[0], curves, gx, gy, cnt)


def stability_surface(model: str | DDEModel = "friction_lugre", params: Mapping[str, float] | None = None,
                      v_b: tuple = (0.05, 1.5), Kc: tuple = (0.0, 3.0), T: tuple = (0.0, 10.0), *,
                      n_vb: int = 60, n_omega: int = 400, branches: int = 10,
                      omega: np.ndarray | None = None) -> dict:
    """The stability surface in ``(v_b, Kc, T)``: the closed-form ``(Kc, T)`` curves at each ``v_b``.

    Returns a dict with ``v_b`` (n_vb), ``omega`` (``omega``, default ``n_omega``
    points on (0, 6]) and, per branch ``k``, arrays ``Kc[k]``, ``T[k]`` of shape
    ``(n_vb, len(omega))`` (NaN outside the box and where ``T <= 0``).
    """
    m = as_model(model)
    missing = [p for p in ("v_b", "Kc", "T") if p not in m.param_names]
    if missing or m.control_gain != "Kc":
        raise ValueError(f"stability_surface needs the friction oscillator's structure (parameters v_b, Kc, "
                         f"T and the closed-form (Kc, T) curves of control_gain Kc); model {m.name} "
                         + (f"has no {', '.join(missing)}" if missing else "declares no control_gain Kc"))
    v_b, Kc, T = check_pair(v_b, "v_b range"), check_pair(Kc, "Kc range"), check_pair(T, "T range")
    vlo, vhi = check_range(*v_b, argname="v_b range")
    klo, khi = check_range(*Kc, argname="Kc range")
    tlo, thi = check_range(*T, argname="T range")
    if vlo <= 0:
        raise ValueError(f"v_b range must be > 0 (pure sliding), got ({vlo}, {vhi})")
    n_vb, n_omega = check_int(n_vb, "n_vb", 2, 10**5), check_int(n_omega, "n_omega", 2, 10**6)
    check_int(branches, "branches", 1, 10**4)
    check_memory(16.0 * branches * n_vb * (n_omega if omega is None else np.size(omega)), "n_vb",
                 "the surface")
    if omega is not None and np.ndim(omega) != 1:
        raise ValueError(f"omega must be a 1-D array of positive frequencies, got {np.ndim(omega)}-D")
    vbs = np.linspace(vlo, vhi, n_vb)
    w = np.linspace(6.0 / n_omega, 6.0, n_omega) if omega is None else np.asarray(omega, dtype=float)
    Ks = np.full((branches, n_vb, len(w)), np.nan)
    Ts = np.full((branches, n_vb, len(w)), np.nan)
    base = m.resolve(params, scope="equilibrium")
    for i, vb in enumerate(vbs):
        for k, c in enumerate(gain_delay_curves(m, dict(base, v_b=vb), w, branches)):
            ok = (c.x >= klo) & (c.x <= khi) & (c.y >= tlo) & (c.y > 0) & (c.y <= thi)
            Ks[k, i] = np.where(ok, c.x, np.nan)
            Ts[k, i] = np.where(ok, c.y, np.nan)
    return {"v_b": vbs, "omega": w, "Kc": Ks, "T": Ts}
