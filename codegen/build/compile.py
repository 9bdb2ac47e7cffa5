"""Compile ``csrc/`` + emitted kernels into an extension module with CMake (in place).

``python -m codegen build`` calls :func:`compile_extension` after emitting; the
module lands in ``codegen/_lib/`` where :mod:`codegen.extension` finds it, so a
fresh build is picked up without reinstalling.  The inputs are content hashed:
with nothing changed the compile step is skipped.  A failing compile raises
:class:`BuildError` carrying CMake's and the compiler's output.
"""

from __future__ import annotations

import hashlib
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

from ..outputs import LIB_DIR, lib_dirs

__all__ = ["BuildError", "LIB_DIR", "compile_extension", "input_hash", "lib_dirs"]

PKG = Path(__file__).resolve().parents[1]
REPO_ROOT = PKG.parent


class BuildError(RuntimeError):
    """CMake configure/build failed; the message holds the tool output."""


def _files(generated: Path) -> list[Path]:
    out = sorted((REPO_ROOT / "csrc").glob("*.[ch]"))
    out += [REPO_ROOT / "CMakeLists.txt", generated / "registry.c"]
    out += sorted(generated.glob("*/*_casadi.c")) + sorted(generated.glob("*/*_model.c"))
    return out


def input_hash(generated: Path, module: str) -> str:
    """SHA-256 of every compile input, the module name and the Python ABI."""
    h = hashlib.sha256()
    h.update(module.encode())
    h.update(str(sysconfig.get_config_var("EXT_SUFFIX")).encode())
    h.update(sys.executable.encode())
    for f in _files(generated):
        h.update(f.name.encode())
        h.update(f.read_bytes() if f.is_file() else b"<missing>")
    return h.hexdigest()


def _run(cmd: list[str], what: str) -> None:
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise BuildError(f"{what} failed (exit {proc.returncode}): {' '.join(cmd)}\n"
                         f"{proc.stdout[-6000:]}\n{proc.stderr[-6000:]}")


def compile_extension(generated: Path, module: str = "_dde", build_root: Path | None = None,
                      force: bool = False, jobs: int = 2) -> tuple[Path, bool]:
    """Build extension ``module`` from ``generated`` into the first of :func:`lib_dirs`.

    Returns
    -------
    (path, compiled) : the module file and whether a compile actually ran.
    """
    generated = Path(generated).resolve()
    lib = lib_dirs()[0]
    lib.mkdir(parents=True, exist_ok=True)
    suffix = sysconfig.get_config_var("EXT_SUFFIX") or ".so"
    target = lib / f"{module}{suffix}"
    stamp = lib / f"{module}.hash"
    digest = input_hash(generated, module)
    if not force and target.is_file() and stamp.is_file() and stamp.read_text().strip() == digest:
        return target, False
    if shutil.which("cmake") is None:
        raise BuildError("cmake not found on PATH (pip install cmake)")
    bdir = (build_root or REPO_ROOT / "build") / f"inplace-{module}"
    _run(["cmake", "-S", str(REPO_ROOT), "-B", str(bdir), "-DCMAKE_BUILD_TYPE=Release",
          f"-DDDE_MODULE_NAME={module}", f"-DDDE_GENERATED_DIR={generated}",
          f"-DPython_EXECUTABLE={sys.executable}"], "CMake configure")
    _run(["cmake", "--build", str(bdir), "--target", module, "-j", str(jobs)], "compile")
    built = sorted(bdir.rglob(f"{module}{suffix}"))
    if not built:
        raise BuildError(f"compile reported success but {module}{suffix} is not in {bdir}")
    tmp = target.with_suffix(".tmp")
    shutil.copy2(built[0], tmp)
    tmp.replace(target)  # atomic: a running process keeps its mapped copy
    stamp.write_text(digest + "\n")
    return target, True
