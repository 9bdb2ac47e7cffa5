"""``python -m codegen build``: derive -> emit -> compile, and ``--check`` for staleness."""

from __future__ import annotations

import sys
from pathlib import Path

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
                    help="generated/ folder (default: the repo's; build/models/NAME for --model)")
    ap.add_argument("--model", type=Path, default=None,
                    help="a Python file defining MODEL or model(): compile it as extension _dde_NAME")
    ap.add_argument("--jobs", type=int, default=None, help="processes for the derivations")
    ap.add_argument("--no-compile", action="store_true", help="derive and emit only")
    ap.add_argument("--force", action="store_true", help="derive and compile even if nothing changed")
    ap.add_argument("--build-dir", type=Path, default=None,
                    help="folder for CMake's build trees (default: build/ in the repository)")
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
        out = args.out or REPO_ROOT / "build" / "models" / user.name
        module = f"_dde_{user.name}"
        stamp = None
    else:
        models = list(BUILTIN_MODELS)
        out = args.out or GENERATED
        module = "_dde"
        stamp = None if args.force else REPO_ROOT / "build" / "derive.stamp"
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
            path, compiled = compile_extension(out, module, build_root=args.build_dir, force=args.force)
        except BuildError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 1
        if args.model is not None:
            record_user_model(user, path.parent)
    shown = path.relative_to(REPO_ROOT) if path.is_relative_to(REPO_ROOT) else path
    print(f"{'compiled' if compiled else 'up to date:'} {shown} in {time.perf_counter() - t1:.1f} s")
    return 0
