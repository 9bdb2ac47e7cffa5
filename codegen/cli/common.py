"""What the commands share: ``--model``, ``--set``, ``--perturb``, the output-path checks and the
record of what a command has written (reported when it is interrupted)."""

from __future__ import annotations

import argparse
import os

import numpy as np

from ..model import DDEModel
from ..models import get_model
from ..outputs import check_output_dir, check_output_file
from ..simulate.equilibrium import state_offsets

__all__ = ["KEPT", "add_model_options", "check_figure_file", "check_output_dir", "check_output_file",
           "check_table_file", "has_mms", "kept", "model_from_args", "parse_assignments", "parse_axis",
           "perturbation"]

#: Outputs the running command has finished writing (each written atomically): what an
#: interrupt keeps.  Filled by :func:`kept`, read by ``codegen.cli.main`` on Ctrl-C.
KEPT: list[str] = []
TABLE_EXTENSIONS = (".csv", ".txt", ".dat")


def kept(path: str) -> None:
    """Record that the output ``path`` is complete (reported if the command is interrupted later)."""
    KEPT.append(str(path))


def _extension_ok(path: str, allowed) -> bool:
    return os.path.abspath(path) == os.path.abspath(os.devnull) or \
        os.path.splitext(str(path))[1].lower() in allowed


def check_figure_file(path, argname: str) -> str:
    """:func:`check_output_file` for a figure: the extension must be a format Matplotlib writes."""
    from matplotlib.backend_bases import FigureCanvasBase

    full = check_output_file(path, argname)
    formats = sorted(FigureCanvasBase.get_supported_filetypes())
    if not _extension_ok(path, {f".{f}" for f in formats}):
        raise ValueError(f"{argname} {str(path)!r}: the extension must be a figure format "
                         f"({', '.join(formats)})")
    return full


def check_table_file(path, argname: str) -> str:
    """:func:`check_output_file` for a table written as CSV: extension ``.csv``, ``.txt`` or ``.dat``."""
    full = check_output_file(path, argname)
    if not _extension_ok(path, TABLE_EXTENSIONS):
        raise ValueError(f"{argname} {str(path)!r}: the extension must be one of "
                         f"{', '.join(TABLE_EXTENSIONS)} (the table is written as CSV)")
    return full


def add_model_options(ap: argparse.ArgumentParser) -> None:
    """``--model NAME`` and repeatable ``--set NAME=VALUE``."""
    ap.add_argument("--model", default="friction_lugre",
                    help="a built-in model, a model built with `build --model`, or a file FILE.py defining "
                         "MODEL or model() (compiled on first use); default friction_lugre")
    ap.add_argument("--set", action="append", metavar="NAME=VALUE", help="parameter override")


def parse_assignments(items: list[str] | None, what: str) -> dict[str, float]:
    """``["a=1", "b=2.5"]`` -> ``{"a": 1.0, "b": 2.5}``, ValueError naming the bad item."""
    out: dict[str, float] = {}
    for it in items or []:
        if "=" not in it:
            raise ValueError(f"{what} expects NAME=VALUE, got {it!r}")
        k, v = it.split("=", 1)
        try:
            out[k.strip()] = float(v)
        except ValueError:
            raise ValueError(f"{what} {k.strip()} must be a number, got {v!r}") from None
    return out


def parse_axis(vals: list[str], flag: str, ordered: bool = False) -> tuple[str, float, float]:
    """``NAME LO HI`` of a plane's axis; with ``ordered``, ``LO < HI`` is required too."""
    try:
        axis = (vals[0], float(vals[1]), float(vals[2]))
    except ValueError:
        raise ValueError(f"{flag} expects NAME LO HI with numbers, got {' '.join(vals)}") from None
    if ordered and not axis[1] < axis[2]:
        raise ValueError(f"{flag}: need LO < HI, got {axis[1]} {axis[2]}")
    return axis


def model_from_args(args: argparse.Namespace) -> tuple[DDEModel, dict[str, float]]:
    """The model named by ``--model`` (name or FILE.py) and the ``--set`` overrides.

    The model's extension is found (or, for a file, built when missing or stale) here,
    before any work, so a clash or a stale build is reported up front.
    """
    from ..build.extension import extension_for_model

    try:
        model = get_model(args.model)
    except SystemExit as e:  # a model file that exits while loading must not end the command silently
        raise ValueError(f"--model {args.model!r}: loading it called sys.exit({e.code!r}); a model file "
                         "must define MODEL or model() without exiting") from None
    extension_for_model(model)
    return model, parse_assignments(args.set, "--set")


def perturbation(model: DDEModel, items: list[str] | None) -> np.ndarray:
    """``--perturb STATE=DELTA ...`` as offsets from the equilibrium, shape (n,)."""
    return state_offsets(model, parse_assignments(items, "--perturb"), "--perturb")


def has_mms(model: DDEModel) -> bool:
    """Whether the compiled model carries the MMS kernel (needs a closed-form equilibrium)."""
    from ..build.extension import extension_for_model
    return bool(extension_for_model(model).info(model.name)["has_mms"])
