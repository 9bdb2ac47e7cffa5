"""Compile ``csrc/`` + emitted kernels into an extension module with CMake.

``python -m codegen build`` calls :func:`compile_extension` after emitting.  A checkout
compiles the built-in ``_dde`` into ``codegen/_lib/``; user models, and every build of an
installed package, go to the per-user build folder (:func:`codegen.outputs.build_dir`:
``$CODEGEN_BUILD_DIR``, else ``~/.cache/codegen/...``), never into site-packages.  The
C sources and ``CMakeLists.txt`` come from the checkout, or from the copy an installed
package carries in ``codegen/_src/`` (:func:`source_root`).  The inputs are content
hashed: with nothing changed the compile step is skipped; a compile that runs says in one
line what it compiles and why (a new module, or the files that changed).  A failing
compile raises :class:`BuildError` carrying CMake's and the compiler's output.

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
from collections.abc import Callable, Iterator
from pathlib import Path

from ..outputs import LIB_DIR, atomic_path, build_dir, lib_dirs, write_text_atomic

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX: builds are not serialised
    fcntl = None

__all__ = ["BuildError", "LIB_DIR", "build_folders", "build_lock", "compile_extension", "core_changes",
           "input_hash", "is_checkout", "lib_dirs", "source_root"]

PKG = Path(__file__).resolve().parents[1]
REPO_ROOT = PKG.parent


def is_checkout() -> bool:
    """Whether the package runs from a source checkout (an editable install), not an installed copy."""
    return (REPO_ROOT / "CMakeLists.txt").is_file() and (REPO_ROOT / "csrc").is_dir()


def source_root() -> Path:
    """The folder holding ``CMakeLists.txt`` and ``csrc/``: the checkout, or ``codegen/_src`` installed."""
    for root in (REPO_ROOT, PKG / "_src"):
        if (root / "CMakeLists.txt").is_file() and (root / "csrc").is_dir():
            return root
    raise BuildError(f"no C sources to build from: neither {REPO_ROOT} nor {PKG / '_src'} holds "
                     "CMakeLists.txt and csrc/ (reinstall the package)")


def build_folders(build: Path | None = None) -> tuple[Path, Path]:
    """``(lib, trees)`` for a user model: where its module is written, where its generated files
    and CMake trees go.

    ``lib`` is ``$CODEGEN_LIB_DIR`` if set, else the build folder ``build`` (default
    :func:`codegen.outputs.build_dir`); ``trees`` is ``build/build`` (``$CODEGEN_LIB_DIR/build``
    when that is set and ``build`` is not given).
    """
    lib = lib_dirs(build)[0]
    env_lib = bool(os.environ.get("CODEGEN_LIB_DIR"))
    base = lib if env_lib and build is None else (Path(build) if build is not None else build_dir())
    return lib, base / "build"


class BuildError(RuntimeError):
    """CMake configure/build failed; the message holds the tool output."""


def _core_files() -> list[tuple[str, Path]]:
    """The C core's compile inputs (``csrc/*``, ``CMakeLists.txt``) with their labels."""
    src = source_root()
    return [(f"csrc/{f.name}", f) for f in sorted((src / "csrc").glob("*.[ch]"))] + [
        ("CMakeLists.txt", src / "CMakeLists.txt")]


def _files(generated: Path) -> list[tuple[str, Path]]:
    """Every compile input with the label it is reported under."""
    out = _core_files() + [("registry.c", generated / "registry.c")]
    out += [(f.relative_to(generated).as_posix(), f)
            for f in sorted(generated.glob("*/*_casadi.c")) + sorted(generated.glob("*/*_model.c"))]
    return out


def _digests(files: list[tuple[str, Path]]) -> dict[str, str]:
    return {label: hashlib.sha256(f.read_bytes() if f.is_file() else b"<missing>").hexdigest()[:16]
            for label, f in files}


def _file_digests(generated: Path) -> dict[str, str]:
    return _digests(_files(generated))


def _stamp_digests(stamp: Path) -> dict[str, str]:
    """label -> digest recorded in a hash stamp (after its first line, the overall hash)."""
    lines = stamp.read_text().splitlines()[1:]
    return dict(reversed(ln.split(maxsplit=1)) for ln in lines if " " in ln)


def core_changes(module_file: Path) -> list[str]:
    """The C core inputs (``csrc/*``, ``CMakeLists.txt``) that differ from those ``module_file`` was
    built from.

    Read from the hash stamp beside the module (``<module>.hash``, one digest per input);
    empty when they are the same, or when the stamp records no file list (a build older
    than the list: nothing to compare with).
    """
    module_file = Path(module_file)
    try:
        before = _stamp_digests(module_file.with_name(module_file.name.split(".")[0] + ".hash"))
    except OSError:
        return []
    core = _core_files()
    if not any(label in before for label, _ in core):
        return []
    now = _digests(core)
    return [k for k in now if before.get(k) != now[k]] + [
        f"{k} (gone)" for k in before if (k.startswith("csrc/") or k == "CMakeLists.txt") and k not in now]


def input_hash(generated: Path, module: str) -> str:
    """SHA-256 of every compile input, the module name and the Python ABI."""
    h = hashlib.sha256()
    h.update(module.encode())
    h.update(str(sysconfig.get_config_var("EXT_SUFFIX")).encode())
    h.update(sys.executable.encode())
    for label, f in _files(generated):
        h.update(Path(label).name.encode())
        h.update(f.read_bytes() if f.is_file() else b"<missing>")
    return h.hexdigest()


def _why(target: Path, stamp: Path, generated: Path, force: bool) -> str:
    """Why ``target`` is compiled: a new module, the inputs that changed, or ``--force``."""
    if force:
        return "forced"
    if not target.is_file():
        return "new module"
    try:
        before = _stamp_digests(stamp)
    except OSError:
        return "no record of the previous build"
    if not before:
        return "inputs changed (the previous build recorded no file list)"
    now = _file_digests(generated)
    changed = [k for k in now if before.get(k) != now[k]] + [f"{k} (gone)" for k in before if k not in now]
    if not changed:
        return "the Python or the module name changed"
    more = f" and {len(changed) - 4} more" if len(changed) > 4 else ""
    return "changed " + ", ".join(changed[:4]) + more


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
                      force: bool = False, jobs: int = 2, lib: Path | None = None,
                      report: Callable[[str], None] | None = None) -> tuple[Path, bool]:
    """Build extension ``module`` from the emitted kernels in ``generated``.

    Parameters
    ----------
    generated : path
        Folder of emitted kernels (``registry.c``, ``<model>/*_casadi.c``, ``*_model.c``).
    module : str
        Extension name (``_dde``, ``_dde_<model>``).
    build_root : path, optional
        Folder for CMake's tree ``inplace-<module>`` (default ``lib/build``).
    force : bool
        Compile even when the content hash says nothing changed.
    jobs : int
        Compiler processes.
    lib : path, optional
        Folder the module is written to (default: the first of :func:`lib_dirs`).
    report : callable, optional
        Receives the one line saying what is compiled and why (default: printed on stderr).

    Returns
    -------
    (path, compiled) : the module file and whether a compile actually ran.
    """
    generated = Path(generated).resolve()
    lib = Path(lib) if lib is not None else lib_dirs()[0]
    try:
        lib.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise BuildError(f"cannot create the build folder {lib} ({e.strerror}); "
                         "set CODEGEN_BUILD_DIR to a writable folder") from None
    suffix = sysconfig.get_config_var("EXT_SUFFIX") or ".so"
    target = lib / f"{module}{suffix}"
    stamp = lib / f"{module}.hash"
    digest = input_hash(generated, module)
    if not force and _current(target, stamp, digest):
        return target, False
    if shutil.which("cmake") is None:
        raise BuildError("cmake not found on PATH (pip install cmake)")
    bdir = Path(build_root or lib / "build") / f"inplace-{module}"
    # the module's file in lib (whatever the build tree) and the CMake tree: fixed order
    with build_lock(lib, f".{module}.build.lock"), build_lock(bdir):
        # another process may have finished this very build while we waited
        digest = input_hash(generated, module)
        if not force and _current(target, stamp, digest):
            return target, False
        line = f"codegen: compiling {module} into {lib} ({_why(target, stamp, generated, force)})"
        (report or (lambda text: print(text, file=sys.stderr, flush=True)))(line)
        return _compile(generated, module, bdir, target, stamp, digest, jobs)


def _current(target: Path, stamp: Path, digest: str) -> bool:
    try:
        return target.is_file() and stamp.read_text().split("\n", 1)[0].strip() == digest
    except OSError:
        return False


def _compile(generated: Path, module: str, bdir: Path, target: Path, stamp: Path, digest: str,
             jobs: int) -> tuple[Path, bool]:
    suffix = sysconfig.get_config_var("EXT_SUFFIX") or ".so"
    _run(["cmake", "-S", str(source_root()), "-B", str(bdir), "-DCMAKE_BUILD_TYPE=Release",
          f"-DDDE_MODULE_NAME={module}", f"-DDDE_GENERATED_DIR={generated}",
          f"-DPython_EXECUTABLE={sys.executable}"], "CMake configure")
    _run(["cmake", "--build", str(bdir), "--target", module, "-j", str(jobs)], "compile")
    built = sorted(bdir.rglob(f"{module}{suffix}"))
    if not built:
        raise BuildError(f"compile reported success but {module}{suffix} is not in {bdir}")
    with atomic_path(target) as tmp:  # atomic: a running process keeps its mapped copy
        shutil.copy2(built[0], tmp)
    # the digest, then each input's own hash: the next build names the files that changed
    files = "".join(f"{h} {label}\n" for label, h in _file_digests(generated).items())
    write_text_atomic(stamp, digest + "\n" + files)
    return target, True
