"""``python -m codegen build``: derive -> emit -> compile, and ``--check`` for staleness.

Where things go: a checkout compiles the built-in models into ``codegen/_lib``; a user
model (``--model FILE``), and a rebuild of an installed package's built-in models, go to
the per-user build folder (``--build-dir``, else ``$CODEGEN_BUILD_DIR``, else
``~/.cache/codegen/...``); ``$CODEGEN_LIB_DIR``, when set, takes the compiled module.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from ..build.compile import LIB_DIR, build_folders, is_checkout, lib_dirs
from ..build.pipeline import GENERATED, REPO_ROOT, derive_and_emit, generate_files, stale_files
from ..models import BUILTIN_MODELS, check_builtin_name, get_model
from ..models.user import load_user_model, record_user_model

__all__ = ["main"]


def main(argv: list[str] | None = None) -> int:
    import argparse
    import contextlib
    import time

    from ..build.compile import BuildError, build_lock, compile_extension

    ap = argparse.ArgumentParser(prog="python -m codegen build",
                                 description="derive formulas, emit kernels, compile the extension")
    ap.add_argument("--check", action="store_true",
                    help="exit 1 and name each stale file when generated/ differs from a fresh derivation")
    ap.add_argument("--out", type=Path, default=None,
                    help="generated/ folder (default: the repo's; BUILD_DIR/build/models/NAME for --model)")
    ap.add_argument("--model", type=Path, default=None,
                    help="a Python file defining MODEL or model(): compile it as extension _dde_NAME")
    ap.add_argument("--jobs", type=int, default=None, help="processes for the derivations")
    ap.add_argument("--no-compile", action="store_true", help="derive and emit only")
    ap.add_argument("--force", action="store_true", help="derive and compile even if nothing changed")
    ap.add_argument("--build-dir", type=Path, default=None,
                    help="build folder: compiled user models and CMake's trees (default: $CODEGEN_BUILD_DIR, "
                         "else ~/.cache/codegen/...; a module built elsewhere is found when "
                         "CODEGEN_BUILD_DIR names the folder)")
    args = ap.parse_args(argv)
    if args.jobs is not None and args.jobs < 1:
        ap.error(f"--jobs must be >= 1, got {args.jobs}")
    t0 = time.perf_counter()
    if args.model is not None:
        user = load_user_model(args.model)
        check_builtin_name(user)
        if user.name in BUILTIN_MODELS:
            raise ValueError(f"--model {args.model} defines built-in model {user.name!r}; "
                             "`python -m codegen build` builds the built-in models")
        models: list = [user]
        lib, trees = build_folders(args.build_dir)
        out = args.out or trees / "models" / user.name
        module = f"_dde_{user.name}"
        stamp = None
    else:
        models = list(BUILTIN_MODELS)
        module = "_dde"
        if is_checkout():
            lib = lib_dirs()[0] if os.environ.get("CODEGEN_LIB_DIR") else LIB_DIR
            trees = args.build_dir / "build" if args.build_dir is not None else REPO_ROOT / "build"
            out = args.out or GENERATED
            stamp = REPO_ROOT / "build" / "derive.stamp"
        else:  # an installed package: its own extension holds the built-in models
            if not (args.force or args.check or args.out or args.no_compile) and _installed_is_current():
                print(f"up to date: the installed package's extension holds the {len(models)} built-in "
                      "models (--force rebuilds them into the build folder)")
                return 0
            lib, trees = build_folders(args.build_dir)
            out = args.out or trees.parent / "generated"
            stamp = trees / "derive.stamp"
        stamp = None if args.force else stamp
    if args.check:
        files = generate_files(models, jobs=args.jobs)
        stale = stale_files(files, out, [get_model(m).name for m in models])
        if stale:
            print(f"{out} is stale ({len(stale)} files); run `python -m codegen build`:", file=sys.stderr)
            for s in stale:
                print(f"  {s}", file=sys.stderr)
            return 1
        print(f"{out.name}/ is up to date ({len(files)} files, {time.perf_counter() - t0:.1f} s)")
        return 0
    if args.out is not None and args.model is None:
        stamp = None  # the stamp describes the repo's generated/
    # one build of a user model at a time across processes (flock on its generated folder)
    with build_lock(out) if args.model is not None else contextlib.nullcontext():
        nfiles, nchanged, derived = derive_and_emit(out, models, jobs=args.jobs, stamp=stamp)
        t1 = time.perf_counter()
        print(f"{'derived and emitted' if derived else 'unchanged since last build:'} {nfiles} files "
              f"for {len(models)} model(s) ({nchanged} changed) in {t1 - t0:.1f} s")
        if args.no_compile:
            return 0
        try:
            path, compiled = compile_extension(out, module, build_root=trees, force=args.force, lib=lib)
        except BuildError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 1
        if args.model is not None:
            record_user_model(user, path.parent)
    shown = path.relative_to(REPO_ROOT) if path.is_relative_to(REPO_ROOT) else path
    print(f"{'compiled' if compiled else 'up to date:'} {shown} in {time.perf_counter() - t1:.1f} s")
    return 0


def _installed_is_current() -> bool:
    """Whether the extension found for the built-in models holds their current equations."""
    from ..build.extension import extension_for_model

    try:
        for name in BUILTIN_MODELS:
            extension_for_model(name)
    except (ImportError, ValueError):
        return False
    return True
