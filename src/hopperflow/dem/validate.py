"""Checks of a stored DEM result before anything is drawn or compared from it.

Every file of a run directory (or of a reference run) is read whole and checked: the
keys ``result.json`` must have, their types, finite and physical values (a rate and a
Beverloo coefficient above zero, a solids fraction in (0, 1), a free surface above the
outlet, errors not negative, a steady window inside the record), the columns of the
tables, finite numbers in them and consistent sizes. A damaged or edited result is
refused with one line naming the file and the field.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ..errors import InputError
from .inputs import DEMInputs
from .rundir import FILES, PROFILES, TIMESERIES, TIMESERIES_OPTIONAL, read_csv

_NUMBER = (int, float)


def _bad(path: Path, what: str):
    return InputError(f"{str(path)!r}: {what}; the run directory is damaged or was edited")


def read_run_directory(d: Path):
    """``(result.json data, timeseries, profiles, fields, outlet profiles)`` of the run
    directory ``d`` (the last ``{"across": ..., "axis": ...}``, empty for a run made
    before they were measured)."""
    d = Path(d)
    if not d.is_dir():
        raise InputError(f"{str(d)!r} is not a directory; give a run directory of `dem run`")
    missing = [f for f in FILES if not (d / f).is_file()]
    if missing:
        raise InputError(
            f"{str(d)!r} is not a complete run directory (missing {', '.join(missing)})"
        )
    data = check_result_json(d / "result.json")
    ts = check_timeseries(d / "timeseries.csv")
    _check_clog_in_record(d / "result.json", data, ts)
    prof = check_profiles(d / "profiles.csv", data)
    flds = check_fields(d / "fields.csv") if (d / "fields.csv").is_file() else {}
    return data, ts, prof, flds, check_outlet(d, data)


def _check_clog_in_record(path: Path, data: dict, ts: dict) -> None:
    """A clog's time lies in the record, and not before the end of the rate's window (the
    window ends at the last exit)."""
    c, t = data.get("clogged_at"), ts.get("t")
    if c is None or t is None or not len(t):
        return
    win = data.get("steady_window_s")
    if c > float(t[-1]) + 1e-9 or (win is not None and c < win[1] - 1e-9):
        raise _bad(path, f"clogged_at = {c!r} lies outside the record's flow (t up to "
                         f"{float(t[-1]):.4g} s, the rate's window ending at "
                         f"{'-' if win is None else f'{win[1]:.4g}'} s)")  # fmt: skip


def _number(path, data, key, *, low=None, high=None, strict=True, optional=True):
    v = data.get(key)
    if v is None:
        if optional:
            return None
        raise _bad(path, f"{key} is missing or null")
    if isinstance(v, bool) or not isinstance(v, _NUMBER) or not math.isfinite(v):
        raise _bad(path, f"{key} = {v!r} is not a finite number")
    if low is not None and (v <= low if strict else v < low):
        raise _bad(path, f"{key} = {v!r} is not {'above' if strict else 'at least'} {low:g}")
    if high is not None and not v < high:
        raise _bad(path, f"{key} = {v!r} is not below {high:g}")
    return v


#: The measured quantities that come together: a rate (and its error), and the bulk
#: density with every C made from it. A finished run has its rate, and the second group
#: unless it had no bulk region (a small fill); any run may lack a whole group, never
#: part of one.
MEASURED_GROUPS = (("W", "W_err"), ("phi_bulk", "bulk_density", "C", "C_err", "C_no_annulus"))


def _check_measured(path: Path, data: dict) -> None:
    """Every measured quantity a finite number of the right sign; a finished run (and any
    run for a group it holds part of) has all of each group, else refused naming it."""
    limits = {"W_err": (0, False), "C_err": (0, False), "phi_bulk": (0, True)}
    for i, group in enumerate(MEASURED_GROUPS):
        # a finished run has its rate; the density group too unless its fill had no bulk
        # region to measure phi in (then none of that group: a small run)
        # (a run that clogged before it had a rate is finished without one)
        rated = data["complete"] and data.get("clogged_at") is None
        some = (rated and i == 0) or any(data.get(k) is not None for k in group)
        for key in group:
            low, strict = limits.get(key, (0, True))
            high = 1 if key == "phi_bulk" else None
            _number(path, data, key, low=low, high=high, strict=strict, optional=not some)


def check_result_json(path: Path) -> dict:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, UnicodeDecodeError) as exc:
        raise _bad(path, f"not readable JSON ({exc})") from None
    if not isinstance(data, dict):
        raise _bad(path, "not a JSON object")
    for key, kind in (("inputs", dict), ("complete", bool), ("status", str),
                      ("timings", dict), ("versions", dict)):  # fmt: skip
        if not isinstance(data.get(key), kind):
            raise _bad(path, f"{key} is missing or not a {kind.__name__}")
    try:
        DEMInputs.from_dict(data["inputs"])
    except (InputError, TypeError) as exc:
        raise _bad(path, f"inputs: {' '.join(str(exc).split())}") from None
    _check_measured(path, data)
    _number(path, data, "r1_hat", low=1)
    _number(path, data, "trend_sigma", low=0, strict=False)
    _number(path, data, "clogged_at", low=0, strict=False)
    for key in ("steady",):
        if data.get(key) is not None and not isinstance(data[key], bool):
            raise _bad(path, f"{key} = {data[key]!r} is not true, false or null")
    win = data.get("steady_window_s")
    if win is not None:
        ok = (
            isinstance(win, list)
            and len(win) == 2
            and all(
                isinstance(x, _NUMBER) and not isinstance(x, bool) and math.isfinite(x) for x in win
            )
        )
        if not ok or not 0 <= win[0] < win[1]:
            raise _bad(path, f"steady_window_s = {win!r} is not a window [t0, t1], 0 <= t0 < t1")
    for key in ("notes", "history"):
        if not all(isinstance(n, str) for n in data.get(key, [])):
            raise _bad(path, f"{key} is not a list of strings")
    _check_drain(path, data.get("drain"))
    return data


def _check_drain(path: Path, block) -> None:
    """A drain run's block: an object whose numbers, at any depth, are finite."""
    if block is None:
        return
    if not isinstance(block, dict):
        raise _bad(path, "drain is not an object")

    def walk(x, where):
        if isinstance(x, dict):
            for k, v in x.items():
                walk(v, f"{where}.{k}")
        elif isinstance(x, list):
            for i, v in enumerate(x):
                walk(v, f"{where}[{i}]")
        elif isinstance(x, _NUMBER) and not isinstance(x, bool) and not math.isfinite(x):
            raise _bad(path, f"{where} is not finite")
        elif not (x is None or isinstance(x, (bool, _NUMBER))):
            raise _bad(path, f"{where} is not a number")

    walk(block, "drain")
    for key in ("fill_mass", "mass_left"):
        if not isinstance(block.get(key), _NUMBER) or block[key] < 0:
            raise _bad(path, f"drain.{key} is missing or negative")
    for key in ("time_to_empty", "clogged_at", "filled_surface"):
        if block.get(key) is not None and block[key] < 0:
            raise _bad(path, f"drain.{key} = {block[key]!r} is negative")
    if block.get("emptied") and block.get("time_to_empty") is None:
        raise _bad(path, "drain: emptied, but no time_to_empty")


def _table(path: Path, required) -> dict:
    cols = read_csv(path)
    missing = [c for c in required if c not in cols]
    if missing:
        raise _bad(path, f"column {missing[0]!r} is missing")
    return cols


def _finite(path, cols, names):
    for n in names:
        bad = ~np.isfinite(cols[n])
        if bad.any():
            raise _bad(
                path, f"{n} holds a blank or non-finite value (row {int(np.argmax(bad)) + 2})"
            )


def check_timeseries(path: Path) -> dict:
    cols = _table(path, TIMESERIES)
    _finite(path, cols, TIMESERIES)
    if len(cols["t"]) < 1:
        raise _bad(path, "the table has no rows")
    if np.any(np.diff(cols["t"]) <= 0):
        raise _bad(path, "t does not increase")
    if np.any(np.diff(cols["discharged_mass"]) < 0) or np.any(cols["discharged_mass"] < 0):
        raise _bad(path, "discharged_mass falls or is negative")
    extra = [k for k in TIMESERIES_OPTIONAL if k in cols]
    _finite(path, cols, extra)
    if "surface_height" in cols and np.any(cols["surface_height"] < 0):
        raise _bad(path, "surface_height is negative")
    return {k: cols[k] for k in (*TIMESERIES, *extra)}


def check_profiles(path: Path, data: dict) -> dict:
    cols = _table(path, ())
    if not cols:  # an incomplete run measured no profile
        return {}
    names = ["r_over_r0", *(n for q in PROFILES for n in (q, q + "_err"))]
    cols = _table(path, names)
    _finite(path, cols, names)
    r = cols["r_over_r0"]
    if len(r) and (np.any(np.diff(r) <= 0) or r[0] <= 0):
        raise _bad(path, "r_over_r0 is not positive and increasing")
    for q in PROFILES:
        if np.any(cols[q + "_err"] < 0):
            raise _bad(path, f"{q}_err is negative")
    if np.any((cols["phi"] <= 0) | (cols["phi"] >= 1)):
        raise _bad(path, "phi lies outside (0, 1)")
    if data["complete"] and data.get("r1_hat") is not None and not len(r):
        raise _bad(path, "the table has no rows, though result.json reports a free surface")
    return cols


def check_fields(path: Path) -> dict:
    from .fields import CELL_COLUMNS, QUANTITIES

    names = [*CELL_COLUMNS, *(n for q in QUANTITIES for n in (q, q + "_err"))]
    cols = _table(path, names)
    _finite(path, cols, CELL_COLUMNS)
    for q in QUANTITIES:  # blank where undefined (no contacts, no stress), else finite
        for n in (q, q + "_err"):
            if np.isinf(cols[n]).any():
                raise _bad(path, f"{n} holds an infinite value")
    phi = cols["phi"]
    if np.any(np.isfinite(phi) & ((phi <= 0) | (phi >= 1))):
        raise _bad(path, "phi lies outside (0, 1)")
    if np.any(cols["r_hi_over_r0"] <= cols["r_lo_over_r0"]) or np.any(
        cols["theta_hi_deg"] <= cols["theta_lo_deg"]
    ):
        raise _bad(path, "a cell's upper edge is not above its lower edge")
    return cols


def check_outlet(d: Path, data: dict) -> dict:
    """``outlet.csv`` and ``axis.csv`` of run directory ``d`` (both or neither, with the
    ``outlet`` summary of ``result.json``: :func:`check_outlet_summary`): at least one bin
    each, the bins' edges in order and touching, each quantity finite or blank (an empty
    bin), the solids fraction in [0, 1)."""
    from .outlet import ACROSS_COLUMNS, AXIS_COLUMNS

    have = [(d / f).is_file() for f in ("outlet.csv", "axis.csv")]
    if not any(have) and not data.get("outlet"):
        return {}
    if not all(have) or not data.get("outlet"):
        missing = [f for f, h in zip(("outlet.csv", "axis.csv"), have, strict=True) if not h]
        what = ", ".join(missing) if missing else "result.json's outlet summary"
        raise _bad(d / "result.json", f"the outlet profiles are incomplete (missing {what})")
    check_outlet_summary(d / "result.json", data["outlet"])
    out = {}
    for key, name, cols, edge in (("across", "outlet.csv", ACROSS_COLUMNS, "x"),
                                  ("axis", "axis.csv", AXIS_COLUMNS, "z")):  # fmt: skip
        path = d / name
        t = _table(path, list(cols))
        if not len(t[cols[0]]):
            raise _bad(path, "holds no bins")
        _finite(path, t, cols[:3])
        for c in cols[3:]:
            if np.isinf(t[c]).any():
                raise _bad(path, f"{c} holds an infinite value")
        phi = t["phi"]
        if np.any(np.isfinite(phi) & ((phi < 0) | (phi >= 1))):
            raise _bad(path, "phi lies outside [0, 1)")
        lo, hi = t[f"{edge}_lo_over_R"], t[f"{edge}_hi_over_R"]
        if np.any(hi <= lo) or np.any(np.abs(lo[1:] - hi[:-1]) > 1e-6 * np.abs(hi).max()):
            raise _bad(path, "the bins' edges are not in order (each bin's upper edge the "
                       "next one's lower)")  # fmt: skip
        out[key] = t
    return out


#: The keys of ``result.json``'s outlet summary (:func:`hopperflow.dem.outlet.summary`)
#: that must be finite numbers, and those that may be null.
_OUTLET_NUMBERS = ("slab_d", "across_bin_d", "axis_half_width_d", "axis_bin_d", "R",
                   "W_profile", "radial_arch_over_R")  # fmt: skip
_OUTLET_OPTIONAL = ("W_profile_err", "fall_height_over_R")
_OUTLET_PARTS = {
    "self_similar": ("v0", "v0_err", "a", "a_err", "v_chi2_dof", "phi0", "phi0_err", "b",
                     "b_err", "phi_chi2_dof"),
    "free_fall": ("fraction", "z_top_over_R", "z_arch_over_R", "a_over_g_max",
                  "z_at_a_max_over_R"),
}  # fmt: skip


def check_outlet_summary(path: Path, s) -> None:
    """The ``outlet`` block of ``result.json``: its numbers finite (those that may be
    undefined, null), ``snapshots`` a count, the fit and the arch complete."""

    def number(where, key, optional, label=None):
        v = where.get(key)
        if v is None and optional and key in where:
            return
        if isinstance(v, bool) or not isinstance(v, _NUMBER) or not math.isfinite(v):
            raise _bad(path, f"outlet.{label or key} = {v!r} is not a finite number")

    if not isinstance(s, dict):
        raise _bad(path, f"outlet = {s!r} is not an object of the outlet's summary")
    for k in _OUTLET_NUMBERS:
        number(s, k, optional=False)
    for k in _OUTLET_OPTIONAL:
        number(s, k, optional=True)
    n = s.get("snapshots")
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise _bad(path, f"outlet.snapshots = {n!r} is not a count of snapshots")
    for part, keys in _OUTLET_PARTS.items():
        if not isinstance(s.get(part), dict):
            raise _bad(path, f"outlet.{part} is missing or not an object")
        for k in keys:
            if k not in s[part]:
                raise _bad(path, f"outlet.{part}.{k} is missing")
            number(s[part], k, optional=k != "fraction", label=f"{part}.{k}")


__all__ = ["check_outlet", "check_outlet_summary", "read_run_directory"]
