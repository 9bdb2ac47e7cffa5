"""Compile ``csrc/`` + emitted kernels into an extension module with CMake (in place).

``python -m codegen build`` calls :func:`compile_extension` after emitting; the
module lands in ``codegen/_lib/`` where :mod:`codegen.extension` finds it, so a
fresh build is picked up without reinstalling.  The inputs are content hashed:
with nothing changed the compile step is skipped.  A failing compile raises
:class:`BuildError` carrying CMake's and the compiler's output.

Builds are serialised across processes by :func:`build_lock`: an exclusive
``fcntl.flock`` on ``.build.lock`` in the build folder (blocking, released by the
kernel when its holder exits, however it exits).  A process that waited re-checks the
content hash once it holds the lock, so it uses the build the other one finished
instead of compiling again.  The module and its hash stamp are replaced atomically.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import shutil
import subprocess
import sys
import sysconfig
from collections.abc import Iterator
from pathlib import Path

from ..outputs import LIB_DIR, atomic_path, lib_dirs, write_text_atomic

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX: builds are not serialised
    fcntl = None

__all__ = ["BuildError", "LIB_DIR", "build_lock", "compile_extension", "input_hash", "lib_dirs"]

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


@contextlib.contextmanager
def build_lock(folder: Path, name: str = ".build.lock") -> Iterator[Path]:
    """Hold an exclusive lock on the build folder ``folder`` (created if missing) across processes.

    ``fcntl.flock`` on ``folder/name``, waiting for a holder to finish (Ctrl-C
    interrupts the wait).  The lock file stays (removing it could let two processes
    lock two different files); it holds the PID of the last holder, for a reader.
    Threads of one process are serialised by the callers' own lock.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    if fcntl is None:  # pragma: no cover
        yield path
        return
    fd = os.open(path, os.O_CREAT | os.O_RDWR, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        with contextlib.suppress(OSError):
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield path
    finally:
        os.close(fd)  # drops the flock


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
    if not force and _current(target, stamp, digest):
        return target, False
    if shutil.which("cmake") is None:
        raise BuildError("cmake not found on PATH (pip install cmake)")
    bdir = (build_root or REPO_ROOT / "build") / f"inplace-{module}"
    # the module's file in lib (whatever the build tree) and the CMake tree: fixed order
    with build_lock(lib, f".{module}.build.lock"), build_lock(bdir):
        # another process may have finished this very build while we waited
        digest = input_hash(generated, module)
        if not force and _current(target, stamp, digest):
            return target, False
        return _compile(generated, module, bdir, target, stamp, digest, jobs)


def _current(target: Path, stamp: Path, digest: str) -> bool:
    try:
        return target.is_file() and stamp.read_text().strip() == digest
    except OSError:
        return False


def _compile(generated: Path, module: str, bdir: Path, target: Path, stamp: Path, digest: str,
             jobs: int) -> tuple[Path, bool]:
    suffix = sysconfig.get_config_var("EXT_SUFFIX") or ".so"
    _run(["cmake", "-S", str(REPO_ROOT), "-B", str(bdir), "-DCMAKE_BUILD_TYPE=Release",
          f"-DDDE_MODULE_NAME={module}", f"-DDDE_GENERATED_DIR={generated}",
          f"-DPython_EXECUTABLE={sys.executable}"], "CMake configure")
    _run(["cmake", "--build", str(bdir), "--target", module, "-j", str(jobs)], "compile")
    built = sorted(bdir.rglob(f"{module}{suffix}"))
    if not built:
        raise BuildError(f"compile reported success but {module}{suffix} is not in {bdir}")
    with atomic_path(target) as tmp:  # atomic: a running process keeps its mapped copy
        shutil.copy2(built[0], tmp)
    write_text_atomic(stamp, digest + "\n")
    return target, True
