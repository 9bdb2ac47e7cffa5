"""What a branch of periodic orbits reports: its points, its special points, the branch.

Accuracy is part of every point: ``trivial_error = |mu_trivial - 1|`` on the
orbit's own adapted mesh.  A point whose trivial multiplier does not reach the
branch's ``trivial_tol`` has ``stability = "uncertain"`` (``stable`` is then
``None``), never a stable/unstable verdict it cannot back.  A special point is
``located`` only when its test quantity converged (the multiplier within
``trivial_tol`` of +1, -1 or the unit circle; a grazing switching function at
0), else ``"bracketed"`` between two values.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .collocation import Orbit

__all__ = ["BranchPoint", "OrbitBranch", "SpecialPoint"]


@dataclass
class BranchPoint:
    """One converged orbit of a branch.

    ``trivial_error`` is ``|mu_trivial - 1|`` on the orbit's own mesh, the
    accuracy monitor of the discretisation; ``multipliers`` excludes nothing
    (the trivial one is the one closest to 1).  ``stable`` is ``True``,
    ``False`` or ``None`` (``stability == "uncertain"``: the trivial
    multiplier missed the tolerance, so the count outside the unit circle is
    not trusted).
    """

    value: float
    period: float
    peak_to_peak: dict
    minimum: dict
    maximum: dict
    stable: bool | None
    multipliers: np.ndarray
    trivial_error: float
    orbit: Orbit = field(repr=False)

    @property
    def stability(self) -> str:
        return "uncertain" if self.stable is None else ("stable" if self.stable else "unstable")

    def to_json(self) -> dict:
        return {"value": self.value, "period": self.period, "peak_to_peak": self.peak_to_peak,
                "min": self.minimum, "max": self.maximum, "stable": self.stable,
                "stability": self.stability, "intervals": self.orbit.intervals,
                "multipliers": [[float(z.real), float(z.imag)] for z in self.multipliers],
                "trivial_multiplier_error": self.trivial_error}


@dataclass
class SpecialPoint:
    """A special point: ``kind`` in fold, period_doubling, torus, grazing, hopf, branch_point.

    ``status`` is ``"located"`` (converged: the test quantity within the
    tolerance of its critical value, ``info["test_error"]``) or
    ``"bracketed"`` (it lies in ``[bracket[0], bracket[1]]`` of the
    parameter; ``value`` is then the best estimate).
    """

    kind: str
    value: float
    period: float
    peak_to_peak: dict
    info: dict = field(default_factory=dict)
    orbit: Orbit | None = field(default=None, repr=False)
    status: str = "located"
    bracket: tuple[float, float] | None = None

    @property
    def located(self) -> bool:
        return self.status == "located"

    def to_json(self) -> dict:
        out = {"kind": self.kind, "value": self.value, "period": self.period, "status": self.status,
               "peak_to_peak": self.peak_to_peak}
        if self.bracket is not None:
            out["bracket"] = [float(self.bracket[0]), float(self.bracket[1])]
        out.update({k: v for k, v in self.info.items() if isinstance(v, (int, float, str))})
        return out


@dataclass
class OrbitBranch:
    """A continued branch of periodic orbits.

    ``status`` is ``"ok"`` when the branch ran to a natural end (a bound, a
    Hopf point, the point limit) and ``"failed"`` when the corrector failed
    with the smallest step; ``reason`` says which.
    """

    model: str
    vary: str
    params: dict
    start: dict
    points: list[BranchPoint]
    special_points: list[SpecialPoint]
    status: str
    reason: str
    settings: dict = field(default_factory=dict)

    @property
    def values(self) -> np.ndarray:
        return np.array([p.value for p in self.points])

    @property
    def periods(self) -> np.ndarray:
        return np.array([p.period for p in self.points])

    def peak_to_peak(self, state: str) -> np.ndarray:
        return np.array([p.peak_to_peak[state] for p in self.points])

    @property
    def stable(self) -> np.ndarray:
        """Per point True / False / None (uncertain), object array."""
        return np.array([p.stable for p in self.points], dtype=object)

    def folds(self) -> list[SpecialPoint]:
        return [s for s in self.special_points if s.kind == "fold"]

    def specials(self, kind: str) -> list[SpecialPoint]:
        """The special points of one ``kind``, by parameter value."""
        return [s for s in self.special_points if s.kind == kind]

    def to_json(self) -> dict:
        """The JSON shape of ``python -m codegen orbits``."""
        return {"start": self.start, "vary": self.vary, "status": self.status, "reason": self.reason,
                "points": [p.to_json() for p in self.points],
                "special_points": [s.to_json() for s in self.special_points]}

    def plot(self, ax=None, state: str | None = None, label: str | None = None, color: str = "C0",
             lw: float = 1.8, zorder: float = 3):
        """Peak-to-peak of ``state`` along the branch: stable solid, unstable dashed, uncertain dotted."""
        import matplotlib.pyplot as plt
        if ax is None:
            _, ax = plt.subplots(figsize=(6, 4))
        state = state or next(iter(self.points[0].peak_to_peak)) if self.points else "x"
        if not self.points:
            return ax
        v, a, st = self.values, self.peak_to_peak(state), self.stable
        first = True
        k = 0
        while k < len(v):
            j = k
            while j + 1 < len(v) and st[j + 1] == st[k]:
                j += 1
            seg = slice(k, min(j + 2, len(v)))
            ax.plot(v[seg], a[seg], "-" if st[k] else (":" if st[k] is None else "--"), color=color, lw=lw,
                    zorder=zorder, label=(label if first else None))
            first = False
            k = j + 1
        marks = {"fold": ("o", "fold of cycles"), "period_doubling": ("s", "period doubling"),
                 "torus": ("D", "torus"), "grazing": ("^", "grazing"), "hopf": ("*", "Hopf")}
        seen = set()
        for sp_ in self.special_points:
            mk, lab = marks.get(sp_.kind, ("x", sp_.kind))
            if not sp_.located:
                lab = f"{lab} (bracketed)"
            ax.plot([sp_.value], [sp_.peak_to_peak.get(state, 0.0)], mk, color="k", ms=7, zorder=zorder + 1,
                    mfc="none" if sp_.kind != "fold" else "k", label=None if lab in seen else lab)
            seen.add(lab)
        ax.set_xlabel(self.vary)
        ax.set_ylabel(f"peak-to-peak {state}")
        return ax
