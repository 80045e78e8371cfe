"""``hopperflow figures``: the paper's Figures 2 and 3 and the flow-rate figure."""

from __future__ import annotations

from ..errors import InputError
from ._common import add_geometry_option, geometry_of

HELP = "the paper's Figures 2 and 3 and the flow-rate figure, for a cone or a wedge"


def add_parser(sub) -> None:
    p = sub.add_parser("figures", help=HELP, description=HELP + ".")
    p.add_argument("--out", metavar="DIR", default="figures", help="output directory (figures)")
    p.add_argument("--format", default="png,pdf", help="comma list of png, pdf, svg (png,pdf)")
    add_geometry_option(p)
    p.set_defaults(run=run, references=references)


def references(args) -> list[str]:
    keys = ["sun_sundaresan_2011", "sun_sundaresan_2012", "savage_1965", "potapov_campbell_1996"]
    return keys + list(geometry_of(args).references)


def formats(text: str) -> tuple[str, ...]:
    from ..plotting import FORMATS

    fmts = tuple(f.strip().lower() for f in text.split(","))  # an empty one refused, as
    bad = [f for f in fmts if f not in FORMATS]  # in every other comma list
    if bad:
        raise InputError(f"--format must be a comma list of {', '.join(FORMATS)}; got {text!r}")
    return fmts


def run(args) -> int:
    from ..validation import sun_sundaresan_2012 as paper
    from ..validation.report import build_figures, claim, write_figures

    fmts = formats(args.format)
    geometry = geometry_of(args)
    claimed = claim(args.out)  # a bad path refused before the work
    paths = write_figures(build_figures(paper.solutions(geometry)), claimed, fmts)
    for p in paths:
        print(p)
    return 0
