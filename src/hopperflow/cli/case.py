"""``hopperflow case``: write, check and resolve case files (one hopper, one material)."""

from __future__ import annotations

from ..errors import InputError
from . import _options
from ._common import print_json

HELP = "case files: print a commented template, or the resolved case of a file and options"


def add_parser(sub) -> None:
    p = sub.add_parser(
        "case",
        help=HELP,
        description=HELP + ". Every other command takes the same file with --case FILE; "
        "options given on the command line override it.",
    )
    p.add_argument("file", nargs="?", metavar="FILE", default=None,
                   help="a case file to check and resolve (or --case FILE)")  # fmt: skip
    p.add_argument("--template", action="store_true", help="print a commented template")
    _options.add_case(p)
    _options.add(p, *_options.OPTIONS)
    p.add_argument("--json", action="store_true", help="print the case as one JSON object")
    p.set_defaults(run=run, references=lambda args: ["hopperflow"])


def run(args) -> int:
    from ..case import template, to_case, to_toml

    if args.template:
        given = [o for o in _options.OPTIONS.values() if getattr(args, o.dest) is not None]
        if args.file or args.case or given or args.json:
            raise InputError("--template takes no file or options; leave them out")
        print(template(), end="")
        return 0
    if args.file is not None:
        if args.case is not None:
            raise InputError("give the case file once: FILE or --case FILE")
        args.case = args.file
    hopper, material, extras = _options.domain_of(args)
    tables = to_case(hopper, material, extras)
    if args.json:
        print_json(tables)
    else:
        print(to_toml(tables), end="")
    return 0
