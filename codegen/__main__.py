"""Command line: ``python -m codegen <command> ...``."""

from .outputs import exit_on_sigterm

exit_on_sigterm()  # SIGTERM unwinds: temporaries of atomic writes removed, locks released

from .cli import main  # noqa: E402

raise SystemExit(main())
