"""Pieces shared by the command modules: option types, shared options, JSON output, and
the warnings of a command (recorded, printed once each, put into its JSON, escalated
by ``--strict``)."""

from __future__ import annotations

import argparse
import json
import re
import sys
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar

from ..errors import InputError, PlausibilityWarning

#: The warnings recorded so far by the command that is running (:func:`recording`).
_CAUGHT: ContextVar[list | None] = ContextVar("hopperflow_cli_warnings", default=None)


@contextmanager
def recording() -> Iterator[list]:
    """Record every warning of the block (numpy's floating-point RuntimeWarnings are not
    for the user: every result is checked for finiteness, and a non-finite one ends in a
    one-line error); :func:`warning_lines` reads them."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        warnings.simplefilter("ignore", RuntimeWarning)
        token = _CAUGHT.set(caught)
        try:
            yield caught
        finally:
            _CAUGHT.reset(token)


def warning_lines(caught=None) -> list[str]:
    """The recorded warnings, each once and as one line (an input warned about under two
    spellings, by the file's key and by the option, is one warning: its first)."""
    seen, lines = set(), []
    for w in _CAUGHT.get() or () if caught is None else caught:
        text = " ".join(str(w.message).split())
        key = getattr(w.message, "key", None) or text
        if key not in seen:
            seen.add(key)
            lines.append(text)
    return lines


def escalate(args) -> None:
    """``--strict``: from here on a PlausibilityWarning is raised as an error (the command
    ends with exit status 2 before it writes anything)."""
    if getattr(args, "strict", False):
        warnings.simplefilter("error", PlausibilityWarning)


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors (no usage dump) and exit code 2; options are
    spelled out (no abbreviations: ``--phi`` is not ``--phi-w``)."""

    #: What argparse takes for a negative number (a value) rather than an option: its own
    #: rule (-1, -.5) misses -1e-3, -inf and a list or range that starts negative
    #: (-0.1:1:3), which then read as a missing value ("expected one argument") instead of
    #: the value the option refuses with its reason (or takes). A "-" then a digit, as
    #: Python 3.13's argparse has it, or -inf / -nan.
    NEGATIVE_NUMBER = re.compile(r"^-(\.?\d|inf(inity)?$|nan$)", re.I)

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = self.NEGATIVE_NUMBER

    def _print_message(self, message, file=None):
        """argparse's, but a failed write (``--help`` into a full disk) is an error, not
        passed over in silence."""
        if message:
            (file or sys.stderr).write(message)

    def error(self, message):
        raise InputError(f"{self.prog}: error: {message}")


def number(text: str) -> float:
    """A float option; a one-line error for anything else."""
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None


def model_choices() -> tuple[str, ...]:
    from ..radial import MODELS

    return ("all", *MODELS)


def models_of(arg: str) -> list[str]:
    from ..radial import MODELS

    choices = model_choices()
    if arg not in choices:
        raise InputError(f"unknown model {arg!r}; allowed: " + ", ".join(choices))
    return list(MODELS) if arg == "all" else [arg]


def add_model_option(p, default: str = "all", allow_all: bool = True) -> None:
    from ..radial import MODELS

    names = ("all", *MODELS) if allow_all else tuple(MODELS)
    p.add_argument(
        "--model",
        default=default,
        metavar="{" + ",".join(names) + "}",
        help=f"model(s) to use (default: {default})",
    )


def add_geometry_option(p) -> None:
    p.add_argument(
        "--geometry",
        default="cone",
        metavar="{cone,wedge}",
        help="hopper geometry: conical, or a wedge with a slot outlet (default: cone)",
    )


def add_params_option(p) -> None:
    p.add_argument(
        "--params",
        metavar="FILE",
        default=None,
        help="TOML file of material-constant overrides (name = value)",
    )


def add_hgt_options(p) -> None:
    """The mutually exclusive options of the HGT model."""
    g = p.add_mutually_exclusive_group()
    g.add_argument(
        "--hgt-k",
        type=number,
        default=None,
        dest="hgt_K",
        help="HGT constant K (default: mean of the NSD K profile)",
    )
    g.add_argument(
        "--hgt-delta",
        type=number,
        default=None,
        dest="hgt_delta",
        help="HGT internal friction angle [deg], K = (1+sin d)/(1-sin d)",
    )


#: Command-line spelling of each model option.
OPTION_FLAGS = {"hgt_K": "--hgt-k", "hgt_delta": "--hgt-delta"}


def model_options(args, models) -> dict:
    """The model options given on the command line; refuse those no chosen model takes."""
    from ..radial import model_options

    given = {k: getattr(args, k, None) for k in OPTION_FLAGS}
    return model_options(models, given, label=OPTION_FLAGS.get)


def params_of(args):
    if getattr(args, "params", None) is None:
        return None
    from ..materials.sun_sundaresan import load_parameter_file

    return load_parameter_file(args.params)


def geometry_of(args, alpha=None):
    """The geometry object named by ``--geometry``, with the half-angle (commands that
    take a whole hopper build it with :func:`hopperflow.cli._options.domain_of`)."""
    from ..geometry import GEOMETRIES

    name = args.geometry
    if name not in GEOMETRIES:
        raise InputError(f"unknown geometry {name!r}; allowed: cone, wedge")
    return GEOMETRIES[name](**({} if alpha is None else {"half_angle_deg": alpha}))


class NonFiniteOutput(Exception):
    """A result that would print as NaN or inf: the command ends with exit status 3."""


def print_json(obj) -> None:
    """``obj`` as JSON on stdout; a dict gains ``warnings``, the command's warnings so far
    (:func:`warning_lines`, also printed on stderr)."""
    if isinstance(obj, dict) and _CAUGHT.get() is not None:
        obj = {**obj, "warnings": warning_lines()}
    try:
        text = json.dumps(obj, indent=2, allow_nan=False)
    except ValueError:
        raise NonFiniteOutput(
            "a result came out non-finite (NaN or inf); the inputs lie outside the range "
            "where the answer is finite"
        ) from None
    print(text)


def fmt(x) -> str:
    return "-" if x is None else f"{x:.4f}"
