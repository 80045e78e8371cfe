"""How a message names an input: the way its caller gave it.

A check deep in the library refuses, say, a half-angle of 95 degrees. From Python the
message names the argument (``alpha (hopper half-angle)``); from the command line the
option the user typed (``--alpha``); from a case file the file and the key
(``case.toml: [hopper] half_angle_deg``). The checks ask :func:`name` (the input with a
short description, to start a sentence) or :func:`source` (the bare spelling, for
"needs ... (--wall-friction)"); the command line and :func:`hopperflow.case.load_case`
set the spellings for the duration of a call with :func:`given_as`. Nothing else is
global: outside such a block every message uses the Python names below.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from contextvars import ContextVar

#: What each input is, in a few words (the part of a message in parentheses).
DESCRIPTION = {
    "geometry": "hopper geometry",
    "half_angle_deg": "hopper half-angle",
    "outlet": "outlet size",
    "outlet_diameter": "outlet diameter",
    "outlet_width": "outlet width",
    "slot_length": "slot length",
    "r1": "top radius / arch radius",
    "fill_height": "fill height above the outlet",
    "wall_friction": "wall friction",
    "wall_friction_angle_deg": "wall friction angle",
    "g": "gravity",
    "bin": "bin size",
    "bin_diameter": "bin diameter",
    "bin_width": "bin width",
    "bin_height": "bin height",
    "fill_mass": "fill mass",
    "janssen_K": "Janssen's stress ratio",
    "particle_diameter": "particle diameter",
    "particle_density": "particle density",
    "solids_fraction": "solids volume fraction",
    "bulk_density": "bulk density",
    "particle_friction": "particle friction coefficient",
    "internal_friction_angle_deg": "effective angle of internal friction",
    "stagnant_zone_angle_deg": "Rose & Tanaka's stagnant-zone angle",
    "beverloo_c": "Beverloo C",
    "beverloo_k": "Beverloo k",
    "flow_function": "flow function",
    "mu_i": "mu(I) parameters",
    "mu_i_set": "material set (its mu(I) constants)",
    "hgt_K": "HGT's constant stress ratio",
    "hgt_delta": "HGT's internal friction angle",
    "particles": "particle count",
    "time": "simulated discharge time",
    "seed": "random seed",
    "youngs_modulus": "Young's modulus",
    "poisson_ratio": "Poisson ratio",
    "restitution": "coefficient of restitution",
    "size_spread": "size spread, the relative half-width",
    "measured_C": "measured Beverloo C",
    "strain": "total strain",
    "n_out": "output points",
    "stiffness": "particle stiffness k",
    "Z0": "initial coordination number",
    "mesh_size": "element size at the outlet",
    "surcharge": "normal stress on the top",
}

#: How messages from the Python API name the inputs they start with (the symbol of the
#: argument); an input not here is named by its description alone.
PYTHON = {
    "half_angle_deg": "alpha",
    "r1": "r1",
    "wall_friction": "tan(phi_w)",
    "wall_friction_angle_deg": "phi_w",
    "particle_friction": "mu",
    "internal_friction_angle_deg": "delta",
    "solids_fraction": "phi",
    "hgt_K": "hgt_K",
    "hgt_delta": "hgt_delta",
    "particles": "particles",
    "time": "time",
    "seed": "seed",
    "youngs_modulus": "youngs_modulus",
    "poisson_ratio": "poisson_ratio",
    "restitution": "restitution",
    "size_spread": "size_spread",
    "strain": "strain",
    "n_out": "n_out",
    "stiffness": "stiffness",
    "Z0": "Z0",
    "mesh_size": "mesh_size",
    "surcharge": "surcharge",
}

#: The bare spelling, from Python, of inputs that are not fields of the domain objects.
PYTHON_SOURCE = {"continuum": "continuum=True", "grain_scale": "grain_scale=True",
                 "dem": "dem=[DEMResult, ...]"}  # fmt: skip

_GIVEN: ContextVar[Mapping[str, str] | None] = ContextVar("hopperflow_input_names", default=None)


def source(key: str) -> str:
    """The bare spelling of input ``key`` for the current caller: ``--wall-friction``,
    ``case.toml: [hopper] wall_friction``, or from Python the field's name."""
    given = _GIVEN.get()
    if given is not None and key in given:
        return given[key]
    return PYTHON_SOURCE.get(key, key)


def name(key: str) -> str:
    """Input ``key`` as a message's subject: its spelling and what it is,
    e.g. ``--alpha (hopper half-angle)``; from Python ``alpha (hopper half-angle)``."""
    what = DESCRIPTION.get(key, key)
    given = _GIVEN.get()
    if given is not None and key in given:
        spelled = given[key]
        return spelled if spelled.endswith(")") else f"{spelled} ({what})"
    if key in PYTHON:
        return f"{PYTHON[key]} ({what})"
    return what


@contextmanager
def given_as(spellings: Mapping[str, str]) -> Iterator[None]:
    """Within the block, messages spell the inputs in ``spellings`` (key -> spelling)."""
    merged = {**(_GIVEN.get() or {}), **spellings}
    token = _GIVEN.set(merged)
    try:
        yield
    finally:
        _GIVEN.reset(token)


class Label:
    """``name(key)`` when formatted: a check's label made once, spelled at the moment a
    message is written (no cost when the input is fine)."""

    __slots__ = ("key",)

    def __init__(self, key: str):
        self.key = key

    def __str__(self) -> str:
        return name(self.key)

    __format__ = object.__format__

    def __repr__(self) -> str:
        return f"Label({self.key!r})"


def add(spellings: Mapping[str, str]) -> None:
    """Add ``spellings`` to those in force until the enclosing :func:`given_as` block ends
    (the command line opens one around each command). Outside such a block it does
    nothing: a spelling set there would outlive the call and name the inputs of every
    later message, the Python API's included."""
    given = _GIVEN.get()
    if given is not None:
        _GIVEN.set({**given, **spellings})


def current() -> dict[str, str]:
    """The spellings in force (those set by :func:`given_as`)."""
    return dict(_GIVEN.get() or {})
