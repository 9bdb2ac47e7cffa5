"""The report of a reproduction: markdown lines, computed numbers, timings; figure saving."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ..outputs import atomic_path

__all__ = ["Report", "hopf_table", "save_figure"]


@dataclass
class Report:
    """Markdown lines (``h`` for a section, ``p`` for a paragraph), the numbers behind them, timings."""

    lines: list[str] = field(default_factory=list)
    numbers: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)

    def h(self, text: str) -> None:
        self.lines += ["", f"## {text}", ""]

    def p(self, text: str) -> None:
        self.lines.append(text)


def save_figure(fig, out: Path, name: str, files: list[str]) -> None:
    """Write ``fig`` as ``out/name.png`` and ``.pdf``; record the file names in ``files``."""
    for ext in ("png", "pdf"):
        path = out / f"{name}.{ext}"
        with atomic_path(path) as tmp:  # Ctrl-C leaves the old figure, never a cut one
            fig.savefig(tmp, dpi=130)
        files.append(path.name)


def hopf_table(rep: Report, title: str, pts, crit) -> None:
    """A markdown table of Hopf points and their MMS coefficients."""
    rep.p(f"**{title}**")
    rep.p("")
    rep.p("| v_b | omega | crossing | alpha (for v_b) | beta | kind | amplitude coefficient |")
    rep.p("|---|---|---|---|---|---|---|")
    for h, c in zip(pts, crit):
        rep.p(f"| {h.value:.8f} | {h.omega:.6f} | {h.crossing} | {c.alpha.real:.6g} {c.alpha.imag:+.6g}i "
              f"| {c.beta.real:.6g} {c.beta.imag:+.6g}i | {c.kind} | {c.amplitude_coefficient:.4g} |")
    rep.p("")
