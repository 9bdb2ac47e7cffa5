"""Command line: ``python -m codegen <command> ...``."""

import sys

try:
    from .outputs import exit_on_sigterm

    exit_on_sigterm()  # SIGTERM unwinds: temporaries of atomic writes removed, locks released

    from .cli import main
except KeyboardInterrupt:  # Ctrl-C while starting up: one line, as during a command
    print("interrupted: stopped by Ctrl-C while starting; nothing was written", file=sys.stderr)
    raise SystemExit(130) from None

raise SystemExit(main())
