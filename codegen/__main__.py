"""Command line: ``python -m codegen <command> ...``."""

import sys

try:
    from .outputs import exit_on_sigterm
    from .startup import MESSAGE, restore_signals

    restore_signals()  # the package's imports are done: each command reports what Ctrl-C stopped
    exit_on_sigterm()  # SIGTERM unwinds: temporaries of atomic writes removed, locks released

    from .cli import main
except KeyboardInterrupt:  # Ctrl-C while starting up: one line, as during a command
    print(MESSAGE, file=sys.stderr)
    raise SystemExit(130) from None

raise SystemExit(main())
