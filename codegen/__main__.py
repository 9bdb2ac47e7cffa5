"""Command line: ``python -m codegen <command> ...``."""

from .cli import main

raise SystemExit(main())
