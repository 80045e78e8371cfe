"""Checks of a stored continuum result before anything is read from it.

A ``result.json`` that was damaged or edited is refused with one line naming the file
and the field: every required key present with its type, numbers finite, the physical
ones in range (W and C positive, fractions in [0, 1], counts non-negative), the inputs
a valid :class:`~hopperflow.continuum.ContinuumInputs`, the profiles of equal length,
and the summary consistent with the stages (a converged result has its W).
"""

from __future__ import annotations

import math
import re
from numbers import Real

from ..errors import InputError
from .inputs import ContinuumInputs

STAGE_KINDS = ("stokes", "friction", "transport", "fabric", "eps", "eta_min")


class _Bad(Exception):
    def __init__(self, field, problem):
        super().__init__(field, problem)
        self.field, self.problem = field, problem


#: The status of a solve whose eps continuation or eta_min halvings stopped short (and
#: converged so far).
STOPPED = re.compile(
    r"converged(, eps stopped at [0-9.e+-]+)?"
    r"(, eta_min stopped at [0-9.e+-]+ \(target [0-9.e+-]+\))?"
)


def _number(field, v, *, none=False, positive=False, lo=None, hi=None):
    if v is None and none:
        return
    if isinstance(v, bool) or not isinstance(v, Real):
        raise _Bad(field, f"must be a number{' or null' if none else ''}, not {v!r:.40}")
    if not math.isfinite(v):
        raise _Bad(field, f"must be finite, not {v!r}")
    if positive and v <= 0:
        raise _Bad(field, f"must be > 0, not {v!r}")
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        where = f">= {lo}" if hi is None else (f"<= {hi}" if lo is None else f"in [{lo}, {hi}]")
        raise _Bad(field, f"must be {where}, not {v!r}")


def _int(field, v, least=0):
    if isinstance(v, bool) or not isinstance(v, int) or v < least:
        raise _Bad(field, f"must be an integer >= {least}, not {v!r:.40}")


def _typed(field, v, kind, name):
    if not isinstance(v, kind):
        raise _Bad(field, f"must be {name}, not {type(v).__name__}")


def _columns(field, cols, *, need=()):
    """A dict of equal-length lists of finite numbers."""
    _typed(field, cols, dict, "an object of columns")
    for k in need:
        if k not in cols:
            raise _Bad(f"{field}.{k}", "is missing")
    sizes = set()
    for k, v in cols.items():
        if not isinstance(v, list):
            if isinstance(v, Real) and not isinstance(v, bool):
                _number(f"{field}.{k}", v)
                continue
            raise _Bad(f"{field}.{k}", "must be a list of numbers")
        for i, x in enumerate(v):
            _number(f"{field}.{k}[{i}]", x)
        sizes.add(len(v))
    if len(sizes) > 1:
        raise _Bad(field, f"has columns of different lengths ({sorted(sizes)})")


def _stages(stages):
    _typed("stages", stages, list, "a list")
    for i, st in enumerate(stages):
        f = f"stages[{i}]"
        _typed(f, st, dict, "an object")
        if st.get("kind") not in STAGE_KINDS:
            raise _Bad(f"{f}.kind", f"must be one of {', '.join(STAGE_KINDS)}")
        _typed(f"{f}.converged", st.get("converged"), bool, "true or false")
        for k in ("W", "C"):
            _number(f"{f}.{k}", st.get(k), none=True, positive=True)
        for k in ("eps", "eta_min"):
            _number(f"{f}.{k}", st.get(k), none=True, positive=True)
        _int(f"{f}.newton_iterations", st.get("newton_iterations"))


def _summary(data):
    for k in ("W", "C"):
        _number(k, data.get(k), none=True, positive=True)
    _typed("converged", data.get("converged"), bool, "true or false")
    _typed("status", data.get("status"), str, "a string")
    if data["converged"] and data.get("W") is None:
        raise _Bad("W", "is null in a result marked converged")
    said = data["status"] == "converged" or bool(STOPPED.fullmatch(data["status"]))
    if data["converged"] != said:
        raise _Bad("status", f"{data['status'][:60]!r} contradicts converged = {data['converged']}")
    ex = data.get("eta_min_extrapolated")
    _typed("eta_min_extrapolated", ex, dict, "an object")
    for k in ("W", "C"):
        _number(f"eta_min_extrapolated.{k}", ex.get(k), none=True, positive=True)
    for k in ("mass_balance_rel", "wall_flux_rel"):
        _number(k, data.get(k), none=True)
    for k, least in (("dofs", 0), ("cells", 0), ("ranks", 1)):
        _int(k, data.get(k), least)


def _mesh_study(data):
    """The mesh study's rows (every model's)."""
    study = data.get("mesh_study", [])
    _typed("mesh_study", study, list, "a list")
    for i, row in enumerate(study):
        f = f"mesh_study[{i}]"
        _typed(f, row, dict, "an object")
        _number(f"{f}.mesh_size", row.get("mesh_size"), positive=True)
        _number(f"{f}.factor", row.get("factor"), none=True, lo=1)
        _typed(f"{f}.converged", row.get("converged", False), bool, "true or false")
        for k in ("W", "eta_min", "eps_last", "eps"):
            _number(f"{f}.{k}", row.get(k), none=True, positive=True)
        if "failure" in row:
            _typed(f"{f}.failure", row["failure"], str, "a string")


def _fabric_parts(data, model):
    rigid = data.get("rigid_fraction")
    if rigid is not None:
        _typed("rigid_fraction", rigid, dict, "an object")
        _number("rigid_fraction.fraction", rigid.get("fraction"), lo=0, hi=1)
    radial = data.get("radial_models", {})
    _typed("radial_models", radial, dict, "an object")
    for name, m in radial.items():
        _columns(f"radial_models.{name}", m, need=("r_hat", "K"))
    prof = data.get("axis_profiles")
    if model != "mu-i" and prof and "A_rr" not in prof:
        raise _Bad("axis_profiles.A_rr", f"is missing from a {model} result")
    nonlocal_ = (data.get("inputs") or {}).get("nonlocal_amplitude") is not None
    for key in ("fluidity", "xi") if nonlocal_ and prof else ():
        if key not in prof:
            raise _Bad(f"axis_profiles.{key}", "is missing from a nonlocal fluidity's result")
    dilatant = (data.get("inputs") or {}).get("delta_phi") is not None
    if dilatant and prof and "phi" not in prof:
        raise _Bad("axis_profiles.phi", "is missing from a dilatant result")
    if prof and "phi" in prof and not dilatant:
        raise _Bad("axis_profiles.phi", "belongs to a dilatant result (inputs.delta_phi)")
    phi = prof.get("phi") if prof else None
    if isinstance(phi, list) and any(isinstance(x, Real) and not 0 < x < 1 for x in phi):
        raise _Bad("axis_profiles.phi", "must lie in (0, 1) (a solids fraction)")


def _uncertainty(u) -> None:
    """The measured errors: each a finite number >= 0, or null where not measured; the
    total their root sum of squares."""
    _typed("uncertainty", u, dict, "an object")
    parts = ("eps", "eta_min", "mesh", "wall_leak")
    for k in (*parts, "total"):
        _number(f"uncertainty.{k}", u.get(k), none=True, lo=0)
    known = [u[k] for k in parts if u.get(k) is not None]
    if u.get("total") is not None and not math.isclose(
        u["total"], math.sqrt(sum(x * x for x in known)), rel_tol=1e-9, abs_tol=1e-15
    ):
        raise _Bad("uncertainty.total", "is not the root sum of squares of its parts")
    mesh = u.get("mesh_study", {})
    _typed("uncertainty.mesh_study", mesh, dict, "an object")
    for k in ("order", "W_richardson", "C_richardson"):
        _number(f"uncertainty.mesh_study.{k}", mesh.get(k), none=True)
    _number("uncertainty.mesh_study.relative", mesh.get("relative"), none=True, lo=0)
    fa = u.get("fabric_axis")
    if fa is not None:
        _typed("uncertainty.fabric_axis", fa, dict, "an object or null")
        for k in ("max_rel_difference", "at_r_hat", "axis_fraction"):
            _number(f"uncertainty.fabric_axis.{k}", fa.get(k), lo=0)


def check_result(data, path):
    """``data``, the parsed JSON of a stored ``result.json``, checked: returned as it is,
    or a one-line :class:`~hopperflow.errors.InputError`."""
    try:
        _typed("(top level)", data, dict, "an object")
        for k in ("inputs", "W", "C", "converged", "status", "stages", "axis_profiles",
                  "eta_min_extrapolated", "dofs", "cells", "ranks"):  # fmt: skip
            if k not in data:
                raise _Bad(k, "is missing")
        _typed("inputs", data["inputs"], dict, "an object")
        try:
            inputs = ContinuumInputs.from_dict(data["inputs"])
        except (InputError, TypeError, ValueError) as exc:
            raise _Bad("inputs", f"are not valid ({' '.join(str(exc).split())})") from None
        if data.get("model", inputs.model) != inputs.model:
            raise _Bad("model", f"{data['model']!r} contradicts inputs.model {inputs.model!r}")
        _summary(data)
        _stages(data["stages"])
        _columns("axis_profiles", data["axis_profiles"])
        for k in ("ill_posed_fraction", "timings", "versions"):
            _typed(k, data.get(k, {}), dict, "an object")
        _typed("notes", data.get("notes", []), list, "a list")
        _mesh_study(data)
        _fabric_parts(data, inputs.model)
        _uncertainty(data.get("uncertainty", {}))
    except _Bad as bad:
        raise InputError(
            f"{str(path)!r} is damaged or was edited: field {bad.field} {bad.problem}; "
            "nothing was read from it (solve again to replace it)"
        ) from None
    return data
