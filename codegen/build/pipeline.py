"""The build chain: derive -> emit for every model, written only where content changed; staleness.

The chain runs per model; derivations of different models run in parallel
processes.  ``build`` writes only files whose content changed, so an unchanged
tree keeps its timestamps and the compile step (content hashed) is skipped.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from ..emit.kernels import registry_file
from ..model import DDEModel
from ..models import BUILTIN_MODELS, get_model
from ..outputs import write_text_atomic

__all__ = ["REPO_ROOT", "GENERATED", "derive_and_emit", "generate_files", "write_files", "stale_files"]

REPO_ROOT = Path(__file__).resolve().parents[2]
GENERATED = REPO_ROOT / "generated"


def _model_files(name: str | DDEModel) -> dict[str, str]:
    from ..derive.formulas import linear_formulas, mms_formulas
    from ..derive.linear import derive_linear
    from ..derive.mms import derive_mms
    from ..emit.formulas import formula_files
    from ..emit.kernels import kernel_files

    model = get_model(name)
    la = derive_linear(model, gain=model.control_gain)
    mms = derive_mms(model, la) if model.n <= 5 else None
    files = formula_files(model, linear_formulas(model, la) + (mms_formulas(model, mms) if mms else []))
    files.update(kernel_files(model, la, mms))
    return files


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
    files.update(registry_file([get_model(m).name for m in models]))
    return dict(sorted(files.items()))


def write_files(files: dict[str, str], out: Path) -> list[str]:
    """Write ``files`` under ``out`` where the content differs; return the paths written."""
    written = []
    for rel, text in files.items():
        path = out / rel
        if path.is_file() and path.read_text() == text:
            continue
        path.parent.mkdir(parents=True, exist_ok=True)
        write_text_atomic(path, text)  # a concurrent reader or compile never sees half a file
        written.append(rel)
    return written


def stale_files(files: dict[str, str], out: Path, models: Iterable[str]) -> list[str]:
    """Paths under ``out`` that differ from ``files``, are missing, or are extra."""
    stale = [rel for rel, text in files.items()
             if not (out / rel).is_file() or (out / rel).read_text() != text]
    for m in models:
        d = out / m
        if d.is_dir():
            for p in sorted(d.rglob("*")):
                rel = p.relative_to(out).as_posix()
                if p.is_file() and rel not in files:
                    stale.append(rel + " (not produced by the derivation)")
    return stale


def _source_hash() -> str:
    """Hash of everything the derivation and emission depend on (sources + tool versions)."""
    import hashlib
    import importlib.metadata as md

    pkg = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for dist in ("sympy", "casadi", "jinja2"):
        h.update(f"{dist}={md.version(dist)};".encode())
    srcs = [pkg / "model.py"] + sorted((pkg / "models").rglob("*.py")) + sorted(
        (pkg / "derive").rglob("*.py")) + sorted((pkg / "emit").rglob("*.py")) + sorted(
        (pkg / "emit" / "templates").glob("*"))
    for f in srcs:
        h.update(f.relative_to(pkg).as_posix().encode())
        h.update(f.read_bytes())
    return h.hexdigest()


def _tree_hash(out: Path, models: Iterable[str]) -> str:
    import hashlib

    h = hashlib.sha256()
    paths = [out / "registry.c"] + [p for m in models if (out / m).is_dir()
                                    for p in sorted((out / m).rglob("*")) if p.is_file()]
    for p in paths:
        h.update(p.relative_to(out).as_posix().encode())
        h.update(p.read_bytes() if p.is_file() else b"<missing>")
    return h.hexdigest()


def derive_and_emit(out: Path, models: list, jobs: int | None = None,
                    stamp: Path | None = None) -> tuple[int, int, bool]:
    """Write every generated file for ``models`` into ``out``.

    With ``stamp``, the derivation is skipped when neither the sources nor the
    files in ``out`` changed since the stamp was written.  Returns
    ``(n_files, n_changed, derived)``.
    """
    names = [get_model(m).name for m in models]
    if stamp is not None and stamp.is_file():
        src, tree, count = stamp.read_text().split()
        if src == _source_hash() and tree == _tree_hash(out, names):
            return int(count), 0, False
    files = generate_files(models, jobs=jobs)
    written = write_files(files, out)
    if stamp is not None:
        stamp.parent.mkdir(parents=True, exist_ok=True)
        write_text_atomic(stamp, f"{_source_hash()} {_tree_hash(out, names)} {len(files)}\n")
    return len(files), len(written), True
