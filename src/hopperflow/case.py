"""Case files: one hopper and one material in TOML, mapping one-to-one onto
:class:`~hopperflow.domain.Hopper` and :class:`~hopperflow.domain.Material`.

.. code-block:: toml

    [hopper]
    geometry = "cone"               # or "wedge" (then outlet_width_m, slot_length_m)
    half_angle_deg = 30.0
    outlet_diameter_m = 0.032
    r1_over_r0 = 10.0               # or fill_height_m
    wall_friction = 0.3             # tan(phi_w); or wall_friction_angle_deg

    [material]
    particle_diameter_m = 0.004
    particle_density_kg_m3 = 2500.0
    particle_friction = 0.3         # mu
    solids_fraction = 0.6           # optional: phi_c(mu) where not given
    internal_friction_angle_deg = 35.0   # delta; optional
    mu_i_set = "glass-beads-jop2006"     # optional: a material set (name or .toml file)

Units are in the key names (``_m``, ``_deg``, ``_kg_m3``, ``_pa``, ``_s``; none for a
dimensionless number). Both tables are required; every key in them is optional. Optional
tables ``[material.flow_function]``, ``[material.mu_i]``, ``[dem]`` and ``[continuum]``
(the numerics of those solvers) follow the same style; :func:`template` prints them all.
``mu_i_set`` names a material set (:mod:`hopperflow.materials.sets`; a relative path is
taken from the case file's directory) whose mu(I) constants the material takes, and
whose ``phi_max`` becomes its solids fraction where none is given; a case gives it or
``[material.mu_i]``, not both.
An unknown key, a wrong unit suffix, a missing table and a value of the wrong type are
refused, naming the file, the key and what is allowed; values out of range are refused
by the domain objects, naming the file and the key, and values outside the range their
quantity has in practice are warned about the same way (:mod:`hopperflow.plausibility`).
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from ._names import given_as
from .errors import InputError

NUMBER, TEXT, WHOLE = "a number", "a string", "a whole number"


@dataclass(frozen=True)
class Key:
    """One key of a case-file table: the field it sets, its unit and its type."""

    key: str
    field: str
    unit: str  # as spelled in the key's suffix ("" for dimensionless)
    kind: str = NUMBER
    help: str = ""

    @property
    def stem(self) -> str:
        return self.key.removesuffix("_" + self.unit) if self.unit else self.key


HOPPER_KEYS = (
    Key("geometry", "geometry", "", TEXT, '"cone" or "wedge" (default: from the outlet key)'),
    Key("half_angle_deg", "half_angle_deg", "deg", help="half-angle alpha, in (0, 90)"),
    Key("outlet_diameter_m", "outlet_diameter", "m", help="a cone's outlet diameter"),
    Key("outlet_width_m", "outlet_width", "m", help="a wedge's slot width"),
    Key("slot_length_m", "slot_length", "m", help="a wedge's slot length (W is for it)"),
    Key("r1_over_r0", "r1", "", help="where the flat top meets the wall, over r0"),
    Key("fill_height_m", "fill_height", "m", help="or the top's height above the outlet"),
    Key("wall_friction", "wall_friction", "", help="tan(phi_w), >= 0"),
    Key("wall_friction_angle_deg", "wall_friction_angle_deg", "deg", help="or phi_w"),
    Key("gravity_m_s2", "g", "m_s2", help="default 9.80665"),
    Key("bin_diameter_m", "bin_diameter", "m", help="a silo: the cylinder above a cone"),
    Key("bin_width_m", "bin_width", "m", help="a silo: the bin above a wedge"),
    Key("bin_height_m", "bin_height", "m", help="the bin's height above the hopper"),
)
MATERIAL_KEYS = (
    Key("particle_diameter_m", "particle_diameter", "m", help="d"),
    Key("particle_density_kg_m3", "particle_density", "kg_m3", help="rho_p"),
    Key("solids_fraction", "solids_fraction", "", help="phi, in (0, 1) (default phi_c(mu))"),
    Key("bulk_density_kg_m3", "bulk_density", "kg_m3", help="rho_b = phi rho_p"),
    Key("particle_friction", "particle_friction", "", help="mu, >= 0"),
    Key("internal_friction_angle_deg", "internal_friction_angle_deg", "deg", help="delta"),
    Key("stagnant_zone_angle_deg", "stagnant_zone_angle_deg", "deg", help="Rose-Tanaka beta_d"),
    Key("beverloo_c", "beverloo_c", "", help="Beverloo's C (default 0.58)"),
    Key("beverloo_k", "beverloo_k", "", help="Beverloo's k (default 1.5)"),
    Key("mu_i_set", "mu_i_set", "", TEXT, "a material set's name or .toml file (its mu(I))"),
)
FLOW_FUNCTION_KEYS = (
    Key("sigma1_pa", "sigma1", "pa", "a list of numbers", "consolidation stresses"),
    Key("sigma_c_pa", "sigma_c", "pa", "a list of numbers", "unconfined yield strengths"),
    Key("a", "a", "", help="or a line sigma_c = a sigma1 + b: the slope"),
    Key("b_pa", "b", "pa", help="and the intercept"),
)
MU_I_KEYS = (
    Key("mu_s", "mu_s", "", help="friction at I -> 0"),
    Key("mu_2", "mu_2", "", help="friction at I -> infinity"),
    Key("i0", "I0", "", help="I0"),
)
DEM_KEYS = (
    Key("particles", "particles", "", WHOLE, "number of particles (3000)"),
    Key("time_s", "time", "s", help="simulated discharge time (0.5)"),
    Key("protocol", "protocol", "", TEXT, '"rain", "periodic" or "drain"'),
    Key("seed", "seed", "", WHOLE, "random seed (1)"),
    Key("size_spread", "size_spread", "", help="diameters uniform in d(1 +- s) (0)"),
    Key("youngs_modulus_pa", "youngs_modulus", "pa", help="E (5e6)"),
    Key("poisson_ratio", "poisson_ratio", "", help="nu (0.3)"),
    Key("restitution", "restitution", "", help="e (0.5)"),
    Key("timestep_s", "timestep", "s", help="(default: Hertz contact time / 15)"),
    Key("wall_height_m", "height", "m", help="walls above the outlet (from the count)"),
    Key("periodic_depth_m", "periodic_depth", "m", help="a wedge's periodic depth (8 d)"),
    Key(
        "clog_time_s",
        "clog_time",
        "s",
        help="a run discharging nothing this long ends as clogged (1; every protocol)",
    ),
)
CONTINUUM_KEYS = (
    Key("wall", "wall", "", TEXT, '"no-slip" or "coulomb" (default: from the wall friction)'),
    Key("surcharge_pa", "surcharge", "pa", help="normal stress on the top (0)"),
    Key("mesh_size_m", "mesh_size", "m", help="element size at the outlet (half-width / 24)"),
)
#: Every table: its keys and whether a case file must hold it.
TABLES = {
    "hopper": (HOPPER_KEYS, True),
    "material": (MATERIAL_KEYS, True),
    "material.flow_function": (FLOW_FUNCTION_KEYS, False),
    "material.mu_i": (MU_I_KEYS, False),
    "dem": (DEM_KEYS, False),
    "continuum": (CONTINUUM_KEYS, False),
}
SUBTABLES = {"material": ("flow_function", "mu_i")}


@dataclass(frozen=True)
class CaseFields:
    """A case file read and type-checked but not yet built: field values by table, and
    how each field is named in messages (``case.toml: [hopper] half_angle_deg``).

    Attributes
    ----------
    path : str
        The case file read (empty for none).
    tables : dict
        ``{table: {field: value}}``.
    labels : dict
        ``{field: "file: [table] key"}``, how each field is named in messages.
    """

    path: str
    tables: dict = field(default_factory=dict)
    labels: dict = field(default_factory=dict)


def _refuse(path, where, message):
    raise InputError(f"case file {path}: {where}{message}")


def _read_toml(path) -> dict:
    p = Path(path)
    try:
        return tomllib.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"case file {str(p)!r} does not exist") from None
    except IsADirectoryError:
        raise InputError(f"case file {str(p)!r} is a directory; give a .toml file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(
            f"case file {str(p)!r} cannot be read ({exc.__class__.__name__})"
        ) from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"case file {str(p)!r} is not valid TOML: {exc}") from None


def _unknown(path, table, key, keys) -> None:
    """Refuse a key that is not in ``table``; a known quantity in another unit is named."""
    for k in keys:
        if key == k.stem or key.startswith(k.stem + "_"):
            unit = f"in {k.unit.replace('_', '/')}, spelled {k.key}" if k.unit else f"{k.key}"
            _refuse(path, f"[{table}] {key}: ", f"wrong or missing unit; allowed: {unit}")
    allowed = ", ".join(k.key for k in keys)
    _refuse(path, f"[{table}] {key}: ", f"unknown key; allowed in [{table}]: {allowed}")


def _value(path, table, k: Key, value):
    where = f"[{table}] {k.key} = {value!r}: "
    if k.kind == TEXT:
        if not isinstance(value, str):
            _refuse(path, where, f"must be {k.kind} ({k.help})")
        return value
    if k.kind == WHOLE:
        if not isinstance(value, int) or isinstance(value, bool):
            _refuse(path, where, f"must be {k.kind}")
        return value
    if k.kind == NUMBER:
        if isinstance(value, bool) or not isinstance(value, int | float):
            _refuse(path, where, f"must be {k.kind}")
        if not math.isfinite(value):
            _refuse(path, where, "must be a finite number")
        return float(value)
    if not isinstance(value, list) or not all(
        isinstance(v, int | float) and not isinstance(v, bool) for v in value
    ):
        _refuse(path, where, f"must be {k.kind}")
    return [float(v) for v in value]


def _table(path, name, data) -> dict:
    keys, _ = TABLES[name]
    known = {k.key: k for k in keys}
    out = {}
    for key, value in data.items():
        if isinstance(value, dict) and key in SUBTABLES.get(name, ()):
            continue  # a sub-table, read on its own
        if key not in known:
            _unknown(path, name, key, keys)
        out[known[key].field] = _value(path, name, known[key], value)
    return out


def read_case(path) -> CaseFields:
    """The fields of case file ``path``, type-checked, with their labels."""
    data = _read_toml(path)
    path = str(path)
    tables, labels, missing = {}, {}, []
    subtables = {f"{t}.{s}" for t, subs in SUBTABLES.items() for s in subs}
    for name, value in data.items():
        if name not in TABLES or name in subtables:
            allowed = ", ".join(f"[{t}]" for t in TABLES)
            _refuse(path, f"{name}: ", f"unknown table or key; allowed: {allowed}")
        if not isinstance(value, dict):
            _refuse(path, f"{name} = {value!r}: ", f"must be a table [{name}]")
    for name, (keys, required) in TABLES.items():
        head, _, sub = name.partition(".")
        raw = data.get(head, {}) if not sub else data.get(head, {}).get(sub)
        if raw is None or (not sub and head not in data):
            if required:
                missing.append(name)
            continue
        if not isinstance(raw, dict):
            _refuse(path, f"[{head}] {sub} = {raw!r}: ", f"must be a table [{name}]")
        if not raw and not required:
            continue  # an empty optional table (as in the template) is no table
        tables[name] = _table(path, name, raw)
        known = {k.field: k.key for k in keys}
        labels.update({f: f"{path}: [{name}] {known[f]}" for f in tables[name]})
    if missing:  # said after the tables it has are checked: their errors come first
        _refuse(path, "", f"has no [{missing[0]}] table; a case file holds [hopper] and "
                "[material], each possibly empty (see `hopperflow case --template`)")  # fmt: skip
    _check_outlet(path, tables["hopper"])
    _set_path(path, tables["material"])
    return CaseFields(path, tables, labels)


def _set_path(path, material: dict) -> None:
    """A material set given by a relative path is the case file's neighbour."""
    from .materials.sets import is_path

    spec = material.get("mu_i_set")
    if spec is not None and is_path(spec) and not Path(spec).is_absolute():
        material["mu_i_set"] = str(Path(path).parent / spec)


def _check_outlet(path, hopper: dict) -> None:
    geometry = hopper.get("geometry")
    for option, shape, other in (("outlet_diameter", "cone", "outlet_width_m"),
                                 ("outlet_width", "wedge", "outlet_diameter_m")):  # fmt: skip
        if option in hopper and geometry not in (None, shape):
            _refuse(path, f"[hopper] {option}_m: ", f'is a {shape}\'s; geometry = "{geometry}" '
                    f"takes {other}")  # fmt: skip
    if "outlet_diameter" in hopper and "outlet_width" in hopper:
        _refuse(path, "[hopper]: ", "gives both outlet_diameter_m and outlet_width_m; give "
                "outlet_diameter_m (a cone) or outlet_width_m (a wedge), not both")  # fmt: skip


def hopper_kwargs(fields: Mapping) -> dict:
    """``Hopper(**...)`` from field values by name (geometry, half_angle_deg and the outlet
    by kind), the geometry inferred from the outlet where it is not given."""
    from .geometry import DEFAULT_HALF_ANGLE, GEOMETRIES

    f = dict(fields)
    geometry = f.pop("geometry", None)
    diameter, width = f.pop("outlet_diameter", None), f.pop("outlet_width", None)
    if geometry is None:
        geometry = "wedge" if width is not None else "cone"
    half = f.pop("half_angle_deg", None)
    if geometry in GEOMETRIES:
        geometry = GEOMETRIES[geometry](DEFAULT_HALF_ANGLE if half is None else half)
    bins = f.pop("bin_diameter", None), f.pop("bin_width", None)
    _check_bin(getattr(geometry, "name", geometry), *bins)
    if bins != (None, None):
        f["bin"] = bins[0] if bins[1] is None else bins[1]
    return {"geometry": geometry, "outlet": diameter if width is None else width, **f}


def _check_bin(geometry, diameter, width) -> None:
    """A cone's bin is a cylinder (its diameter), a wedge's a box (its width)."""
    from ._names import name

    for given, shape, other in ((diameter, "cone", "width"), (width, "wedge", "diameter")):
        key = "bin_" + ("diameter" if shape == "cone" else "width")
        if given is not None and geometry != shape:
            raise InputError(f"{name(key)} is a {shape}'s bin; a {geometry}'s bin is given by "
                             f"its {other} (bin_{other}_m, --bin-{other})")  # fmt: skip


def build(fields: CaseFields, overrides: Mapping | None = None, labels: Mapping | None = None):
    """``(Hopper, Material, extras)`` from the fields of a case file, with ``overrides``
    (``{table: {field: value}}``, e.g. from command-line options) taking precedence;
    messages name each input by ``labels`` where given, else by the file and key."""
    from .domain import Hopper, Material

    tables = {t: dict(v) for t, v in fields.tables.items()}
    for table, values in (overrides or {}).items():
        tables.setdefault(table, {}).update(values)
    from .plausibility import check_outlet_grains

    with given_as({**fields.labels, **(labels or {})}):
        hopper = Hopper(**hopper_kwargs(tables.get("hopper", {})))
        material = Material(**_material_kwargs(tables, fields.path))
        check_outlet_grains(hopper, material)
    extras = {t: v for t, v in tables.items() if t in ("dem", "continuum")}
    return hopper, material, extras


def _material_kwargs(tables, path) -> dict:
    from .materials.mu_i import JOP_2006_GLASS_BEADS, MuIParameters

    kw = dict(tables.get("material", {}))
    ff = tables.get("material.flow_function")
    if ff is not None:
        from .stress_field.jenike import FlowFunction  # scipy: only where it is needed

        if set(ff) == {"sigma1", "sigma_c"}:
            kw["flow_function"] = FlowFunction.table(ff["sigma1"], ff["sigma_c"])
        elif set(ff) == {"a", "b"}:
            kw["flow_function"] = FlowFunction.line(ff["a"], ff["b"])
        else:
            _refuse(path, "[material.flow_function]: ", "takes sigma1_pa = [...] and "
                    "sigma_c_pa = [...], or a = ... and b_pa = ...; got "
                    + ", ".join(sorted(ff)))  # fmt: skip
    mi = tables.get("material.mu_i")
    if "mu_i_set" in kw:
        if mi is not None:
            _refuse(path, "[material] mu_i_set: ", "a case gives a material set (mu_i_set) "
                    "or its constants ([material.mu_i]), not both")  # fmt: skip
        kw.update(material_set_kwargs(kw.pop("mu_i_set"), kw))
    elif mi is not None:
        if set(mi) != {"mu_s", "mu_2", "I0"}:
            _refuse(path, "[material.mu_i]: ", "takes all of mu_s, mu_2 and i0")
        jop = JOP_2006_GLASS_BEADS
        same = (mi["mu_s"], mi["mu_2"], mi["I0"]) == (jop.mu_s, jop.mu_2, jop.I0)
        kw["mu_i"] = jop if same else MuIParameters(mi["mu_s"], mi["mu_2"], mi["I0"], "case file")
    return kw


def material_set_kwargs(spec, given: Mapping) -> dict:
    """The :class:`~hopperflow.domain.Material` fields a material set ``spec`` gives beside
    the fields ``given``: its mu(I) constants, and its ``phi_max`` as the solids fraction
    where ``given`` sets none (neither the solids fraction nor both densities)."""
    from ._names import source
    from .materials.sets import load

    try:
        s = load(spec)
    except InputError as exc:
        raise InputError(f"{source('mu_i_set')}: {exc}") from None
    out = {"mu_i": s.mu_i, "phi_i": s.phi_i}
    has_phi = given.get("solids_fraction") is not None or all(
        given.get(k) is not None for k in ("bulk_density", "particle_density")
    )
    if s.phi_i is not None and not has_phi:
        out.update(solids_fraction=s.phi_i.phi_max, solids_fraction_source=s.phi_note)
    return out


def load_case(path):
    """``(Hopper, Material, extras)`` from case file ``path``; ``extras`` holds the
    ``[dem]`` and ``[continuum]`` tables (``{table: {field: value}}``, the numerics'
    field names of :class:`~hopperflow.dem.DEMInputs` and
    :class:`~hopperflow.continuum.ContinuumInputs`)."""
    return build(read_case(path))


def to_case(hopper, material, extras: Mapping | None = None) -> dict:
    """The case-file tables (``{table: {key: value}}``) of a hopper and a material: what
    every JSON output echoes as ``inputs.case``, loadable again with :func:`load_case`."""
    out = {"hopper": {}, "material": {}}
    values = {
        "geometry": hopper.name,
        "half_angle_deg": hopper.half_angle_deg,
        hopper.geometry.outlet_option: hopper.outlet,
        "bin_diameter": hopper.bin_diameter,
        "bin_width": hopper.bin_width,
    }
    fields = ("slot_length", "r1", "fill_height", "wall_friction", "wall_friction_angle_deg", "g",
              "bin_height")  # fmt: skip
    for f in fields:
        values[f] = getattr(hopper, f)
    out["hopper"] = {k.key: values[k.field] for k in HOPPER_KEYS if values.get(k.field) is not None}
    out["material"] = {
        k.key: getattr(material, k.field)
        for k in MATERIAL_KEYS
        if getattr(material, k.field, None) is not None  # a set is echoed as its constants
    }
    ff = material.flow_function
    if ff is not None:
        out["material"]["flow_function"] = {"sigma1_pa": list(ff.sigma1),
                                            "sigma_c_pa": list(ff.sigma_c)}  # fmt: skip
    mi = material.mu_i
    out["material"]["mu_i"] = {"mu_s": mi.mu_s, "mu_2": mi.mu_2, "i0": mi.I0}
    for table, keys in (("dem", DEM_KEYS), ("continuum", CONTINUUM_KEYS)):
        given = (extras or {}).get(table) or {}
        rows = {k.key: given[k.field] for k in keys if given.get(k.field) is not None}
        if rows:
            out[table] = rows
    return out


def _toml_value(v) -> str:
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return repr(int(v)) if isinstance(v, int) and not isinstance(v, bool) else repr(float(v))


def to_toml(tables: Mapping) -> str:
    """TOML text of :func:`to_case`'s tables (values written to round-trip exactly)."""
    lines = []
    for table, rows in tables.items():
        subs = {k: v for k, v in rows.items() if isinstance(v, dict)}
        lines += [f"[{table}]", *(f"{k} = {_toml_value(v)}" for k, v in rows.items()
                                  if k not in subs), ""]  # fmt: skip
        for sub, sub_rows in subs.items():
            lines += [f"[{table}.{sub}]", *(f"{k} = {_toml_value(v)}" for k, v in sub_rows.items()),
                      ""]  # fmt: skip
    return "\n".join(lines)


def template() -> str:
    """A commented case file with every table and key (``hopperflow case --template``)."""
    example = {
        "geometry": '"cone"', "half_angle_deg": "30.0", "outlet_diameter_m": "0.032",
        "r1_over_r0": "10.0", "wall_friction": "0.3", "particle_diameter_m": "0.004",
        "particle_density_kg_m3": "2500.0", "particle_friction": "0.3",
        "internal_friction_angle_deg": "35.0",
    }  # fmt: skip
    lines = [
        "# hopperflow case file: one hopper and one material (SI units, in the key names).",
        "# Every key is optional (the [hopper] and [material] tables are not, but may be empty);",
        "# a theory that needs a missing key says so. Command-line",
        "# options override the file. Remove the leading '# ' of a key to set it.",
        "",
    ]
    for table, (keys, _) in TABLES.items():
        lines.append(f"[{table}]")
        for k in keys:
            value = example.get(k.key)
            text = f"{k.key} = {value}" if value is not None else f"# {k.key} = "
            lines.append(f"{text:<40} # {k.help}" if k.help else text)
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"


__all__ = ["CaseFields", "build", "load_case", "read_case", "template", "to_case", "to_toml"]
