"""Command line: ``hopperflow COMMAND [options]``, one module per command.

A thin layer over the library. Exit status: 0 success; 1 a reproduction missed a
published number; 2 bad input (one line on stderr naming it and what is allowed);
3 a solver failure (one line); 130 interrupted (Ctrl-C, SIGINT), 143 terminated (SIGTERM);
141 output pipe closed. Under ``mpiexec`` only rank 0 prints messages and warnings, so
each is printed once. ``hopperflow --cite COMMAND ...``
prints the BibTeX of what that command would use, without running it.
"""

from __future__ import annotations

import contextlib
import errno
import io
import sys

from .._signals import Terminated, sigterm_raises, swallowed_signals_delivered
from ..errors import InputError, PlausibilityWarning, SolverError
from . import (
    _common,
    case,
    compare,
    continuum,
    continuum_campaign,
    dem,
    discharge,
    empty,
    figures,
    fit,
    jenike,
    materials,
    point,
    reproduce,
    rough,
    solve,
    sweep,
)

#: The command modules, in the order ``--help`` lists them; each has ``add_parser(sub)``.
COMMANDS = (
    solve,
    discharge,
    reproduce,
    figures,
    sweep,
    fit,
    point,
    jenike,
    compare,
    empty,
    rough,
    dem,
    continuum,
    materials,
    case,
)

EPILOG = (
    "exit status: 0 success, 1 a published number missed (reproduce), 2 bad input, "
    "3 solver failure, 130 interrupted, 141 output pipe closed, 143 terminated"
)


def build_parser():
    from .. import __version__

    parser = _common.Parser(
        prog="hopperflow",
        description="Hopper discharge: the Sun & Sundaresan microstructural model in the "
        "radial flow of conical and wedge hoppers, beside hour-glass theory and Beverloo.",
        epilog=EPILOG,
    )
    parser.add_argument("--version", action="version", version=f"hopperflow {__version__}")
    parser.add_argument(
        "--cite",
        action="store_true",
        help="print BibTeX for what the command would use, instead of running it",
    )
    sub = parser.add_subparsers(
        dest="command", parser_class=_common.Parser, metavar="COMMAND", title="commands"
    )
    for module in COMMANDS:
        module.add_parser(sub)
    continuum_campaign.add_parser(sub)  # below the continuum command
    from ._options import add_retired, guard_paths

    for sp in _commands(parser):  # every command documents the exit status
        sp.epilog = EPILOG
        add_retired(sp)
        guard_paths(sp)
    return parser


def _commands(parser):
    """Every (sub)command parser below ``parser``, nested ones (``dem run``) included."""
    import argparse

    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sp in action.choices.values():
                yield sp
                yield from _commands(sp)


def _spellings(args) -> dict:
    """How the inputs of this command are spelled in its messages: its options."""
    from ._common import OPTION_FLAGS
    from ._options import spellings

    model = {k: flag for k, flag in OPTION_FLAGS.items() if hasattr(args, k)}
    return {**spellings(args), **model, **getattr(args, "spellings", {})}


def _run(argv) -> int:
    from .._names import given_as

    parser = build_parser()
    args = parser.parse_args(argv)
    _common.escalate(args)
    with given_as(_spellings(args)):
        return _dispatch(parser, args)


def _dispatch(parser, args) -> int:
    if args.command is None:
        if args.cite:
            from ..citations import bibtex

            sys.stdout.write(bibtex(["sun_sundaresan_2011", "sun_sundaresan_2012"]))
            return 0
        parser.print_help()
        return 0
    if args.cite:
        from ..citations import bibtex

        sys.stdout.write(bibtex(args.references(args)))
        return 0
    return args.run(args)


#: Under ``mpiexec``, after a signal, the ranks other than 0 wait this long [s] before they
#: end: mpiexec (MPICH's) kills the others once one has ended non-zero, and a rank 1
#: ending first had rank 0 killed before it printed its one line (3 in 6 runs).
INTERRUPT_GRACE = 1.0


def main(argv=None) -> int:
    """Entry point of the ``hopperflow`` command; returns the exit status.

    Warnings are held back until the command has succeeded and then printed once each,
    one line apiece (and put into its JSON as ``warnings``); a command that fails prints
    only its one-line error. With ``--strict`` an implausible input
    (:class:`~hopperflow.errors.PlausibilityWarning`) is such an error, exit status 2.
    Under ``mpiexec`` only rank 0 prints them."""
    from .._parallel import is_root

    with (
        sigterm_raises(),
        swallowed_signals_delivered(),
        _whole_writes(),
        _common.recording() as caught,
    ):
        code, message = _guarded(argv)
    if not is_root():
        if code in (130, 143):  # a signal: rank 0 says so and ends first
            import time

            time.sleep(INTERRUPT_GRACE)
        return code
    if message:
        print(message, file=sys.stderr)
    if code in (0, 1):
        for text in _common.warning_lines(caught):
            print(f"hopperflow: warning: {text}", file=sys.stderr)
    return code


#: The errors of writing standard output that say it cannot take the output (a full
#: disk, a file-size limit, a quota, a failing device): one line, exit status 2.
_OUTPUT_ERRNOS = frozenset(
    getattr(errno, name) for name in ("ENOSPC", "EFBIG", "EDQUOT", "EIO") if hasattr(errno, name)
)


@contextlib.contextmanager
def _whole_writes():
    """Standard output through a buffer while the command runs, where it has none (Python
    run unbuffered, ``-u`` or ``PYTHONUNBUFFERED``): there a write the device takes only
    in part (a file-size limit, a full disk) is cut off without an error, and the
    command would end with status 0 on a truncated file. Flushed at every newline, as
    unbuffered output is seen to be; the original stream is put back afterwards."""
    out = sys.stdout
    raw = getattr(out, "buffer", None)
    if type(raw) is not io.FileIO:
        yield
        return
    wrapped = io.TextIOWrapper(
        io.BufferedWriter(raw), encoding=out.encoding, errors=out.errors, line_buffering=True
    )
    sys.stdout = wrapped
    try:
        yield
    finally:
        try:
            wrapped.flush()
        except OSError:
            pass  # said by the command already, or the output is gone
        sys.stdout = out
        wrapped.detach().detach()  # the raw stream stays open: it is still stdout's


def _stdout_to_devnull() -> None:
    """Standard output pointed at devnull: what is still buffered goes nowhere, and the
    interpreter's final flush does not complain."""
    import os

    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())


def _guarded(argv) -> tuple[int, str | None]:
    """The exit status and the one line to print for it (None for none)."""
    try:
        try:
            code = _run(argv)
        except SystemExit:  # argparse's --help, --version and usage errors print first
            sys.stdout.flush()
            raise
        # what the command printed written out here: standard output's failure is then the
        # command's (one line, exit status 2), not the interpreter's at exit
        sys.stdout.flush()
        return code, None
    except KeyboardInterrupt as exc:
        return 130, "hopperflow: interrupted" + (f"; {exc}" if str(exc) else "")
    except Terminated as exc:
        return 143, "hopperflow: terminated" + (f"; {exc}" if str(exc) else "")
    except ImportError as exc:
        # a signal during a C extension's import (matplotlib's, say) surfaces as the
        # import's failure caused by it: the interrupt, said as one
        cause = exc.__cause__ or exc.__context__
        if isinstance(cause, KeyboardInterrupt):
            return 130, "hopperflow: interrupted"
        if isinstance(cause, Terminated):
            return 143, "hopperflow: terminated"
        raise
    except BrokenPipeError:
        # the reader went away (| head): quiet, like the usual Unix tools
        _stdout_to_devnull()
        return 141, None
    except OSError as exc:
        if exc.errno not in _OUTPUT_ERRNOS:
            raise
        # standard output (or a file the command writes) cannot take the output: what
        # reached a redirected stdout is cut off, and the status says so
        _stdout_to_devnull()
        why = exc.strerror or str(exc)
        return 2, f"hopperflow: error: cannot write the output: {why}"
    except InputError as exc:
        msg = " ".join(str(exc).split())  # one line, whatever the message held
        return 2, msg if msg.startswith("hopperflow") else f"hopperflow: error: {msg}"
    except PlausibilityWarning as exc:  # escalated by --strict
        return 2, f"hopperflow: error: {' '.join(str(exc).split())} (refused: --strict)"
    except (SolverError, FloatingPointError, OverflowError, _common.NonFiniteOutput) as exc:
        detail = (
            str(exc)
            if isinstance(exc, (SolverError, _common.NonFiniteOutput))
            else (
                f"floating-point {exc.__class__.__name__}: the inputs lie outside the range "
                "the solver handles"
            )
        )
        return 3, f"hopperflow: error: {' '.join(detail.split())}"


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
