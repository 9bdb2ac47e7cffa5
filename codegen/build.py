"""``python -m codegen build``: derive -> emit -> compile, and ``--check`` for staleness.

The chain runs per model; derivations of different models run in parallel
processes.  ``build`` writes only files whose content changed, so an unchanged
tree keeps its timestamps and the compile step (content hashed) is skipped.
"""

from __future__ import annotations

import os
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Iterable

from .models import BUILTIN_MODELS, get_model

__all__ = ["REPO_ROOT", "GENERATED", "generate_files", "write_files", "stale_files", "main"]

REPO_ROOT = Path(__file__).resolve().parent.parent
GENERATED = REPO_ROOT / "generated"


def _model_files(name: str) -> dict[str, str]:
    from .derive.formulas import linear_formulas
    from .emit.formulas import formula_files

    model = get_model(name)
    return formula_files(model, linear_formulas(model))


def generate_files(models: Iterable[str] = BUILTIN_MODELS, jobs: int | None = None) -> dict[str, str]:
    """Every generated file (relative path -> content) for ``models``."""
    models = list(models)
    jobs = jobs or min(len(models), os.cpu_count() or 1)
    files: dict[str, str] = {}
    if jobs <= 1:
        parts = [_model_files(m) for m in models]
    else:
        with ProcessPoolExecutor(max_workers=jobs) as ex:
            parts = list(ex.map(_model_files, models))
    for p in parts:
        files.update(p)
    return dict(sorted(files.items()))


def write_files(files: dict[str, str], out: Path) -> list[str]:
    """Write ``files`` under ``out`` where the content differs; return the paths written."""
    written = []
    for rel, text in files.items():
        path = out / rel
        if path.is_file() and path.read_text() == text:
            continue
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        written.append(rel)
    return written


def stale_files(files: dict[str, str], out: Path, models: Iterable[str]) -> list[str]:
    """Paths under ``out`` that differ from ``files``, are missing, or are extra."""
    stale = [rel for rel, text in files.items()
             if not (out / rel).is_file() or (out / rel).read_text() != text]
    for m in models:
        d = out / m / "formulas"
        if d.is_dir():
            for p in sorted(d.iterdir()):
                rel = p.relative_to(out).as_posix()
                if rel not in files:
                    stale.append(rel + " (not produced by the derivation)")
    return stale


def main(argv: list[str] | None = None) -> int:
    import argparse
    import time

    ap = argparse.ArgumentParser(prog="python -m codegen build",
                                 description="derive formulas, emit kernels, compile the extension")
    ap.add_argument("--check", action="store_true",
                    help="exit 1 and name each stale file when generated/ differs from a fresh derivation")
    ap.add_argument("--out", type=Path, default=GENERATED, help="generated/ folder (default: the repo's)")
    ap.add_argument("--jobs", type=int, default=None, help="processes for the derivations")
    args = ap.parse_args(argv)
    if args.jobs is not None and args.jobs < 1:
        ap.error(f"--jobs must be >= 1, got {args.jobs}")
    t0 = time.perf_counter()
    models = list(BUILTIN_MODELS)
    files = generate_files(models, jobs=args.jobs)
    if args.check:
        stale = stale_files(files, args.out, models)
        if stale:
            print(f"generated/ is stale ({len(stale)} files); run `python -m codegen build`:", file=sys.stderr)
            for s in stale:
                print(f"  {s}", file=sys.stderr)
            return 1
        print(f"generated/ is up to date ({len(files)} files, {time.perf_counter() - t0:.1f} s)")
        return 0
    written = write_files(files, args.out)
    print(f"derived {len(files)} formula files for {len(models)} models "
          f"({len(written)} changed) in {time.perf_counter() - t0:.1f} s")
    return 0
