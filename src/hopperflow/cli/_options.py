"""One spelling per quantity: the command-line options of the hopper and the material,
defined once and shared by every command, and how they meet a case file.

A command adds the options it uses (:func:`add`) and ``--case FILE``; :func:`domain_of`
reads the file, lets each option given on the command line override the same quantity
there (one form of a pair, such as ``--fill-height``, replaces the file's other form,
``r1_over_r0``), and builds the :class:`~hopperflow.domain.Hopper` and
:class:`~hopperflow.domain.Material`. Messages name each input as it was given: the
option, or the file and key.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass

from .. import _names
from ..errors import InputError
from ._common import number


def path_arg(text: str) -> str:
    """A file or directory option: anything but an empty path (which would silently mean
    the current directory)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("expected a path, got an empty one")
    return text


#: Metavars that name a path: every such option and argument refuses an empty one.
PATH_METAVARS = ("FILE", "DIR", "FIG", "FILE.csv")


def guard_paths(parser) -> None:
    """The one rule for paths: every file or directory option of ``parser`` takes
    :func:`path_arg` (``--out ""`` is refused, not taken as the current directory)."""
    for action in parser._actions:
        if action.metavar in PATH_METAVARS:
            action.type = path_arg


@dataclass(frozen=True)
class Option:
    flag: str
    table: str  # "hopper" or "material"
    field: str
    help: str
    type: object = number

    @property
    def dest(self) -> str:
        return self.flag.lstrip("-").replace("-", "_")


OPTIONS = {
    o.flag: o
    for o in (
        Option("--geometry", "hopper", "geometry",
               "cone or wedge (default: from the outlet option, else cone)", str),
        Option("--alpha", "hopper", "half_angle_deg", "hopper half-angle [deg]"),
        Option("--outlet-diameter", "hopper", "outlet_diameter", "a cone's outlet diameter [m]"),
        Option("--outlet-width", "hopper", "outlet_width", "a wedge's slot width [m]"),
        Option("--slot-length", "hopper", "slot_length",
               "a wedge's slot length [m] (W in kg/s is for it)"),
        Option("--r1", "hopper", "r1",
               "where the flat top meets the wall, over the arch radius r0 (default 10)"),
        Option("--fill-height", "hopper", "fill_height", "the top's height above the outlet [m]"),
        Option("--wall-friction", "hopper", "wall_friction", "wall friction tan(phi_w) [-]"),
        Option("--phi-w", "hopper", "wall_friction_angle_deg", "wall friction angle [deg]"),
        Option("--g", "hopper", "g", "gravity [m/s^2] (default 9.80665)"),
        Option("--bin-diameter", "hopper", "bin_diameter",
               "a silo: the cylinder's diameter above a cone [m] (with --bin-height)"),
        Option("--bin-width", "hopper", "bin_width",
               "a silo: the bin's width above a wedge [m] (with --bin-height)"),
        Option("--bin-height", "hopper", "bin_height",
               "a silo: the bin's height above the hopper section [m]"),
        Option("--mu", "material", "particle_friction", "particle friction coefficient"),
        Option("--particle-diameter", "material", "particle_diameter", "particle diameter d [m]"),
        Option("--particle-density", "material", "particle_density",
               "particle density rho_p [kg/m^3]"),
        Option("--bulk-density", "material", "bulk_density",
               "bulk density rho_b = phi rho_p [kg/m^3]"),
        Option("--solids-fraction", "material", "solids_fraction", "solids volume fraction phi"),
        Option("--delta", "material", "internal_friction_angle_deg",
               "effective angle of internal friction [deg]"),
        Option("--beta-d", "material", "stagnant_zone_angle_deg",
               "Rose & Tanaka's stagnant-zone angle [deg] (default 45)"),
        Option("--beverloo-c", "material", "beverloo_c", "Beverloo C (default 0.58)"),
        Option("--beverloo-k", "material", "beverloo_k", "Beverloo k (default 1.5)"),
        Option("--flow-function", "material", "flow_function",
               "TOML: sigma1 = [...], sigma_c = [...] [Pa], or a = ..., b = ... "
               "(sigma_c = a sigma1 + b)", path_arg),
        Option("--material", "material", "mu_i_set",
               "a material set, packaged (`hopperflow materials`) or a .toml file: its "
               "mu(I) constants, and its phi_max as the solids fraction where none is given",
               str),
    )
}  # fmt: skip
#: The bin above the hopper (a silo).
SILO = ("--bin-diameter", "--bin-width", "--bin-height")
#: The hopper of a rate: every command that gives one (``discharge``, ``compare``) takes
#: these, so that one hopper is spelled the same in each.
RATE_HOPPER = ("--geometry", "--alpha", "--outlet-diameter", "--outlet-width", "--slot-length",
               "--r1", "--fill-height", "--g", *SILO)  # fmt: skip
#: Two options for one quantity: at most one may be given.
PAIRS = (
    ("--outlet-diameter", "--outlet-width"),
    ("--r1", "--fill-height"),
    ("--wall-friction", "--phi-w"),
    ("--bin-diameter", "--bin-width"),
)
#: Spellings of earlier versions, refused with the one to use.
RETIRED = {
    "--density": "--density is ambiguous: give --particle-density (the grains, rho_p) or "
    "--bulk-density (the packed material, rho_b = phi rho_p)",
    "--phi": "--phi is now --solids-fraction (the solids volume fraction)",
    "--length": "--length is now --slot-length (a wedge's slot length [m])",
    "--tan-phi-w": "--tan-phi-w is now --wall-friction (tan phi_w; or --phi-w in degrees)",
    "--height": "--height is now --fill-height (the material's top above the outlet) or, "
    "for dem run, --wall-height (the simulated walls)",
    "--diameter": "--diameter is now --particle-diameter",
}


class _Retired(argparse.Action):
    def __call__(self, parser, namespace, values, option_string=None):
        raise InputError(RETIRED[option_string])


def add_retired(p) -> None:
    """Refuse the retired spellings a command does not define, naming the new ones."""
    have = {s for a in p._actions for s in a.option_strings}
    for flag in RETIRED:
        if flag not in have:
            p.add_argument(flag, nargs="?", action=_Retired, help=argparse.SUPPRESS)


def add_case(p) -> None:
    """``--case FILE`` and ``--strict``: every command that takes the hopper and material
    options takes both."""
    p.add_argument(
        "--case",
        metavar="FILE",
        default=None,
        help="a case file (TOML, `hopperflow case --template`); options override it",
    )
    add_strict(p)


def add_strict(p) -> None:
    """``--strict``: an input outside the range its quantity has in practice is refused
    (exit status 2), not warned about (:mod:`hopperflow.plausibility`)."""
    p.add_argument(
        "--strict",
        action="store_true",
        help="refuse (exit 2) an input outside its usual range, instead of warning",
    )


def add(p, *flags, help=None, type=None) -> None:
    """Add the shared options ``flags`` (``help`` / ``type`` override theirs by flag);
    the two of a pair become mutually exclusive. Nothing is required here: a case file
    may give it; :func:`require` says what is missing."""
    help, type = help or {}, type or {}
    groups = {}
    for a, b in PAIRS:
        if a in flags and b in flags:
            groups[a] = groups[b] = p.add_mutually_exclusive_group()
    for flag in flags:
        o = OPTIONS[flag]
        kind = type.get(flag, o.type)
        metavar = {"--geometry": "{cone,wedge}", "--material": "NAME|FILE"}.get(flag)
        metavar = metavar or ("FILE" if kind is path_arg else None)
        groups.get(flag, p).add_argument(
            flag, type=kind, default=None, metavar=metavar, help=help.get(flag, o.help)
        )


def spellings(args) -> dict:
    """``{field: flag}`` of the shared options this command has."""
    return {o.field: flag for flag, o in OPTIONS.items() if hasattr(args, o.dest)}


def _given(args) -> dict:
    """``{table: {field: value}}`` of the shared options given on the command line."""
    out = {"hopper": {}, "material": {}}
    for flag, o in OPTIONS.items():
        value = getattr(args, o.dest, None)
        if value is not None:
            if flag == "--flow-function":
                from ..stress_field.jenike import FlowFunction

                value = FlowFunction.from_toml(value)
            out[o.table][o.field] = value
    return out


#: How a pair's other form is named when it was computed from the given one.
_AS = {
    "wall_friction": "as tan phi_w",
    "wall_friction_angle_deg": "as the wall friction angle",
    "r1": "as r1",
    "fill_height": "as the fill height",
}


def domain_of(args, defaults=None, required=(), given_out=None):
    """``(Hopper, Material, extras)`` of a command: its ``--case`` file with the options
    given on the command line overriding it, then ``defaults`` (``{field: value}``) where
    neither gives a field. Each of ``required`` (a field, or a tuple of fields one of
    which will do; ``"outlet"`` for either outlet) must be given by one of them; the fields
    given are added to the set ``given_out``. Messages from here on name each input as it
    was given (a pair's computed form by the given one: ``--wall-friction (as the wall
    friction angle)``)."""
    from ..case import CaseFields, build, read_case

    path = getattr(args, "case", None)
    fields = read_case(path) if path else CaseFields("", {"hopper": {}, "material": {}}, {})
    given = _given(args)
    tables, from_file = _merge(fields, given, defaults or {})
    labels = {**spellings(args), **from_file}
    merged = {f: v for t in ("hopper", "material")
              for f, v in {**tables.get(t, {}), **given[t]}.items() if v is not None}  # fmt: skip
    for a, b in PAIRS[1:3]:  # the pairs of one quantity in two forms
        fa, fb = OPTIONS[a].field, OPTIONS[b].field
        for mine, other in ((fa, fb), (fb, fa)):
            if mine in merged and other not in merged:
                labels[other] = f"{labels[mine]} ({_AS[other]})"
    _names.add(labels)
    if given_out is not None:
        given_out.update(merged)
    _check_outlet(tables.get("hopper", {}), given["hopper"], labels)
    if "mu_i_set" in given["material"]:  # --material replaces the file's mu(I) constants
        tables.pop("material.mu_i", None)
    built = build(CaseFields(fields.path, tables, from_file), given, labels)
    _require(args, merged, required)  # after the values given are checked
    return built


def _merge(fields, given: dict, defaults: dict):
    """The file's tables less what the options override (one form of a pair replacing the
    other), the defaults added to ``given`` where nothing gives a field, and the labels of
    what the file still gives."""
    tables = {t: dict(v) for t, v in fields.tables.items()}
    from_file = dict(fields.labels)
    for a, b in PAIRS:
        fa, fb = OPTIONS[a].field, OPTIONS[b].field
        table = OPTIONS[a].table
        for mine, other in ((fa, fb), (fb, fa)):
            if mine in given[table]:
                tables.get(table, {}).pop(other, None)
                from_file.pop(other, None)
    hopper = tables.get("hopper", {})
    shape = {"geometry", "half_angle_deg", "outlet_diameter", "outlet_width"}
    if shape & set(given["hopper"]) and {"r1", "fill_height"} <= set(hopper):
        # a resolved file's two forms of the fill agree only for its own hopper: a changed
        # hopper keeps r1 and the fill height follows (as Hopper.replace does)
        hopper.pop("fill_height")
        from_file.pop("fill_height", None)
    for field in (f for t in given.values() for f in t):
        from_file.pop(field, None)
    for field, value in defaults.items():
        table = "hopper" if field in _HOPPER_FIELDS else "material"
        have = {**tables.get(table, {}), **given[table]}
        partners = _DERIVED_FROM.get(field, ())
        if have.get(field) is None and not (partners and all(have.get(p) for p in partners)):
            given[table][field] = value
    return tables, from_file


_HOPPER_FIELDS = {o.field for o in OPTIONS.values() if o.table == "hopper"}
#: What else gives a field (a default does not apply where these are given).
_DERIVED_FROM = {
    "particle_density": ("bulk_density", "solids_fraction"),
    "solids_fraction": ("bulk_density", "particle_density"),
    "bulk_density": ("particle_density", "solids_fraction"),
    "r1": ("fill_height",),
    "fill_height": ("r1",),
    "wall_friction": ("wall_friction_angle_deg",),
    "wall_friction_angle_deg": ("wall_friction",),
}


def _check_outlet(from_file: dict, from_options: dict, labels: dict) -> None:
    """The outlet option must be the geometry's: a cone's diameter, a wedge's width."""
    merged = {**from_file, **from_options}
    geometry = merged.get("geometry")
    if geometry is None:
        return
    for field, shape, other in (("outlet_diameter", "cone", "outlet_width"),
                                ("outlet_width", "wedge", "outlet_diameter")):  # fmt: skip
        if merged.get(field) is not None and geometry != shape:
            where = labels.get("geometry", "--geometry")
            raise InputError(
                f"{labels.get(field, field)} is a {shape}'s; a {geometry} ({where}) takes "
                f"{labels.get(other, other) if other in labels else other}"
            )


def _require(args, merged: dict, required) -> None:
    """Refuse a command that lacks one of ``required``, naming how to give it."""
    command = " ".join(getattr(args, "command_path", None) or [args.command])
    for need in required:
        alternatives = need if isinstance(need, tuple) else (need,)
        if need == "outlet":
            alternatives = ("outlet_diameter", "outlet_width")
        if any(a in merged for a in alternatives):
            continue
        what = "the outlet" if need == "outlet" else f"the {_names.DESCRIPTION[alternatives[0]]}"
        flags, keys = zip(*(_needed(a) for a in alternatives), strict=True)
        raise InputError(
            f"{command} needs {what}: give {' or '.join(flags)} (or {' or '.join(keys)} in a "
            "case file)"
        )


def _needed(field: str) -> tuple[str, str]:
    """How the command line and a case file give ``field``: ``(option, key)``."""
    from ..case import HOPPER_KEYS, MATERIAL_KEYS

    flag = next(f for f, o in OPTIONS.items() if o.field == field)
    key = next(k.key for k in (*HOPPER_KEYS, *MATERIAL_KEYS) if k.field == field)
    return flag, key


def dem_runs(given) -> list:
    """The run directories of ``--dem`` (repeated or not: ``--dem A --dem B`` is ``--dem
    A B``), each once: a run given twice would be counted twice, so it is refused."""
    from pathlib import Path

    seen = {}
    for d in given or ():
        key = d if str(d).startswith("reference:") else str(Path(d).resolve())
        if key in seen:
            raise InputError(f"--dem {d} is given twice (as {seen[key]}); give each run once")
        seen[key] = d
    return list(seen.values())


def add_dem_runs(parser, help: str) -> None:
    """``--dem DIR ...``: DEM run directories (or ``reference:NAME``), repeatable; read
    with :func:`dem_runs`."""
    parser.add_argument("--dem", metavar="DIR", nargs="+", action="extend", default=None,
                        help=help)  # fmt: skip
