"""A DEM run's analysis, its run directory, and reloading it.

A run directory (:mod:`hopperflow.dem.rundir`) holds ``result.json`` (inputs, versions,
protocol, timings, status and every scalar result), ``timeseries.csv`` (one row per
recycle interval), ``profiles.csv`` (one row per radial bin, each quantity with its
error) and ``fields.csv`` (the field maps, one row per grid cell). A finished run is
installed whole; a run that failed keeps what it measured, marked incomplete; a run that
was interrupted keeps its checkpoint and the results so far. :func:`load` checks what it
reads (:mod:`hopperflow.dem.validate`) and refuses a damaged directory, naming the file
and the field.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError
from . import fields as F
from . import measure
from .inputs import FILLS, PROTOCOLS, DEMInputs

# the quantities of DEMResult.profiles and .timeseries, named with the files that hold them
from .rundir import PROFILES, TIMESERIES  # noqa: F401

#: A measured free surface needs this many radial bins below it that carry stress.
MIN_PROFILE_BINS = 3


@dataclass
class DEMResult:
    """What a DEM hopper run measured.

    ``W`` [kg/s] (over the periodic depth ``inputs.slot`` for a wedge; ``W_per_length`` [kg/(s m)]
    too) with its block-average error over the steady window ``steady_window_s`` (seconds
    after the outlet opened); ``C`` Beverloo's coefficient with the documented ``k`` and
    ``rho_b = density * phi_bulk`` (``phi_bulk`` the mean measured solids fraction of the
    measuring sector's bins wholly below the free surface), ``C_no_annulus`` the same
    with ``k = 0`` (the form of the radial theories' C); ``r1_hat`` the measured
    free-surface radius over ``r0``; ``profiles`` by bin (``r_over_r0`` and each of
    :data:`~hopperflow.dem.rundir.PROFILES` with ``_err``); ``timeseries`` per recycle
    interval; ``drain`` a drain run's fill, time to empty (or clog), rate against the fill
    and, in a silo, the bin wall's stresses (:func:`hopperflow.dem.drain.analyse`; empty
    for the other protocols).
    """

    inputs: DEMInputs
    W: float | None
    W_err: float | None
    C: float | None
    C_err: float | None
    C_no_annulus: float | None
    steady_window_s: tuple[float, float] | None
    steady: bool | None
    trend_sigma: float | None
    phi_bulk: float | None
    bulk_density: float | None
    r1_hat: float | None
    profiles: dict
    timeseries: dict
    timings: dict
    versions: dict
    complete: bool
    status: str
    notes: list = field(default_factory=list)
    fields: dict = field(default_factory=dict)  # field-map columns, one row per grid cell
    history: list = field(default_factory=list)  # resumes and damaged checkpoints passed over
    drain: dict = field(default_factory=dict)  # a drain run's emptying (drain.analyse)
    #: the profiles across the outlet and along the axis (:mod:`hopperflow.dem.outlet`):
    #: ``{"across": columns, "axis": columns}``, and what result.json keeps of them
    outlet_profiles: dict = field(default_factory=dict)
    outlet: dict = field(default_factory=dict)
    #: where nothing left the outlet for the clog time while particles remained: the last
    #: exit [s] (the run stopped there; its rate is the flow's before it)
    clogged_at: float | None = None
    reused: bool = field(default=False, compare=False)  # loaded, not simulated, by run()

    @property
    def protocol(self) -> str:
        return self.inputs.protocol

    @property
    def W_per_length(self):
        if self.inputs.geometry != "wedge" or self.W is None:
            return None
        return self.W / self.inputs.slot

    def to_json(self) -> dict:
        """The JSON object of ``hopperflow dem run --json`` (no NaN or inf anywhere)."""
        return {
            "inputs": self.inputs.to_dict(),
            "W": self.W,
            "W_err": self.W_err,
            "W_per_length": self.W_per_length,
            "C": self.C,
            "C_err": self.C_err,
            "C_no_annulus": self.C_no_annulus,
            "beverloo_k": self.inputs.beverloo_k,
            "bulk_density": self.bulk_density,
            "phi_bulk": self.phi_bulk,
            "steady_window_s": None if self.steady_window_s is None else list(self.steady_window_s),
            "steady": self.steady,
            "trend_sigma": self.trend_sigma,
            "r1_hat": self.r1_hat,
            "r0": self.inputs.r0,
            "profiles": {k: [float(x) for x in v] for k, v in self.profiles.items()},
            "protocol": self.protocol,
            "protocol_description": PROTOCOLS[self.protocol],
            "timings": self.timings,
            "versions": self.versions,
            "complete": self.complete,
            "status": self.status,
            "notes": list(self.notes),
            "fill_description": FILLS[self.inputs.fill_method],
            "bulk": bulk(self),
            "field_grid": _grid_json(self),
            "history": list(self.history),
            "drain": self.drain or None,
            "outlet": self.outlet or None,
            "clogged_at": self.clogged_at,
        }

    def __eq__(self, other) -> bool:
        if not isinstance(other, DEMResult):
            return NotImplemented
        a, b = self.to_json(), other.to_json()
        ta, tb = self.timeseries, other.timeseries
        return a == b and ta.keys() == tb.keys() and all(np.array_equal(ta[k], tb[k]) for k in ta)


def analyse(raw, versions: dict) -> DEMResult:
    """Turn a :class:`~hopperflow.dem.simulation.RawRun` into a :class:`DEMResult`."""
    p: DEMInputs = raw.inputs
    series = _series(raw, p)
    empty = _unmeasured(raw, series, versions)
    clogged = _clog_of(raw, p, series)
    if _clogged_early(p, series, clogged):  # a result: the clog, with no rate
        return _clogged_without_rate(empty, p, series, clogged)
    if len(raw.t) < 4 or series["discharged"][-1] == 0:
        note = "too short a record for a rate: nothing was analysed"
        return _no_rate(raw, empty, note, TOO_LITTLE)
    t, mass = series["t"], series["discharged_mass"]
    win = measure.window(*_drain_cut(p, series, raw.opening_mass, clogged))
    t0, t1, steady = win.t0, win.t1, win.steady
    rate = measure.discharge_rate(t, mass, (t0, t1))
    if not rate.W > 0:  # nothing left in the window: a clog not yet long enough to call
        return _no_rate(
            raw, empty, f"nothing left the outlet over [{t0:.3g}, {t1:.3g}] s: no rate",
            f"nothing left the outlet over the steady window [{t0:.3g}, {t1:.3g}] s, so "
            "there is no rate; allowed: a wider outlet or a longer --time",
        )  # fmt: skip
    st = np.asarray(raw.sample_t)
    pick = (st >= t0 - 1e-12) & (st <= t1 + 1e-12)
    samples = np.asarray(raw.samples)[pick] if len(raw.samples) else np.empty((0,))
    if len(samples) < 2:
        if raw.complete:
            raise InputError(
                "fewer than two profile snapshots fall in the steady window; allowed: a "
                "longer --time or a shorter sample interval"
            )
        empty.notes.append("too few snapshots in the steady window for profiles")
        return empty
    profiles, r_s, stop, phi_bulk = _profiles(p, raw, samples)
    notes = _notes(raw, stop, win, series, clogged)
    rho_b, C, C_err, C0 = _beverloo_of(p, rate, phi_bulk)
    out = DEMResult(
        inputs=p,
        W=rate.W,
        W_err=rate.W_err,
        C=C,
        C_err=C_err,
        C_no_annulus=C0,
        steady_window_s=(t0, t1),
        steady=bool(steady),
        trend_sigma=rate.trend_sigma,
        phi_bulk=phi_bulk,
        bulk_density=rho_b,
        r1_hat=r_s / p.r0 if stop >= MIN_PROFILE_BINS else None,
        profiles=profiles,
        timeseries=series,
        timings=raw.timings,
        versions=versions,
        complete=raw.complete,
        status=raw.status,
        notes=notes,
        drain=empty.drain,
        clogged_at=clogged,
    )
    return _with_outlet(_with_fields(out, raw, pick), raw, (t0, t1))


def _no_rate(raw, empty: DEMResult, note: str, error: str) -> DEMResult:
    """A record with no rate: the partial result with ``note``; a finished run refused
    with ``error`` (one line)."""
    empty.notes.append(note)
    if raw.complete:
        raise InputError(error)
    return empty


#: A drain's steady window is sought in the record before this fraction of its fill left.
DRAIN_WINDOW_FRACTION = 0.8


#: A clogged run's rate needs this many particles to have left before the clog (a run
#: of 400 grains through 3 d that clogged after 9 had a rate from three intervals and
#: outlet profiles of nothing).
MIN_FLOW_PARTICLES = 200


#: A finished recycling run whose record ends with nothing leaving for this many of its
#: mean intervals between exits (and at least the shortest clog time) clogged, though the
#: run's end came before its clog time did: a steady flow leaves such a gap with a
#: probability of e^-20 ~ 2e-9 (the exits a Poisson stream).
STALL_GAPS = 20.0


def _clog_of(raw, p: DEMInputs, series):
    """The clog's time: the run's (nothing left for the clog time), else, in a finished
    recycling run, the last exit where the record ends with a stall of
    :data:`STALL_GAPS` mean gaps between exits (a clog the run's end cut short)."""
    clogged = getattr(raw, "clogged_at", None)
    if clogged is not None or p.protocol == "drain" or not raw.complete:
        return clogged
    t, n = np.asarray(series["t"]), np.asarray(series["discharged"])
    if len(t) < 4 or n[-1] < 2:
        return None
    first, last = int(np.argmax(n > 0)), int(np.searchsorted(n, n[-1]))
    gap = (t[last] - t[max(first - 1, 0)]) / n[-1]
    stall = t[-1] - t[last]
    return float(t[last]) if stall > max(STALL_GAPS * gap, p.min_clog_time) else None


def _clogged_without_rate(empty: DEMResult, p: DEMInputs, series, clogged: float):
    """The result of a run that clogged before :data:`MIN_FLOW_PARTICLES` had left: its
    time and a note, no rate."""
    empty.clogged_at = clogged
    left = int(series["discharged"][-1])
    empty.notes.append(
        f"CLOGGED at t = {clogged:.3g} s after {left} particles had left (nothing left for "
        f"{p.clog_after:g} s): too short a flow for a rate (under {MIN_FLOW_PARTICLES}); "
        "a campaign records the clog and keeps it out of its means and fits"
    )
    return empty


def _clogged_early(p: DEMInputs, series, clogged) -> bool:
    """A recycling run clogged before :data:`MIN_FLOW_PARTICLES` had left (a drain's clog
    is its emptying's result, :mod:`.drain`)."""
    if clogged is None or p.protocol == "drain":
        return False
    return series["discharged"][-1] < MIN_FLOW_PARTICLES


#: Why a finished run that did not clog has no rate (the one-line error).
TOO_LITTLE = (
    "the run discharged too little to measure a rate (no particles left, or under four "
    "recycle intervals); allowed: a longer --time or a wider outlet"
)


def _clog_note(p: DEMInputs, series, clogged: float) -> str:
    left = float(series["discharged_mass"][-1])
    stall = float(series["t"][-1]) - clogged
    why = (
        f"nothing left for {p.clog_after:g} s: the run stopped"
        if stall >= p.clog_after - 1e-9
        else f"nothing left over the run's last {stall:.3g} s, over {STALL_GAPS:g} times its "
        f"mean gap between exits, though its clog time is {p.clog_after:g} s: the run's end "
        "came first"
    )
    return (
        f"CLOGGED at t = {clogged:.3g} s, {left:.3g} kg after the outlet opened ({why}); its "
        "rate is the flow's before the clog, and a campaign keeps it out of its means and fits"
    )


def _drain_cut(p: DEMInputs, series, fill: float, clogged=None):
    """``(t, mass)`` in which a steady window is sought: the whole record, but a drain's
    only before :data:`DRAIN_WINDOW_FRACTION` of its fill left, and a silo's only while
    its surface is in the bin (the end of a drain, or the time after a clog, is not
    steady), and a clogged run's only up to its last exit."""
    t, mass = series["t"], series["discharged_mass"]
    if p.protocol != "drain":
        if clogged is None:
            return t, mass
        end = max(int(np.searchsorted(mass, mass[-1])), 2)
        return t[: end + 1], mass[: end + 1]
    end = int(np.searchsorted(mass, DRAIN_WINDOW_FRACTION * fill))
    end = min(end, int(np.searchsorted(mass, mass[-1])))  # a clog: the last exit
    if p.bin is not None and "surface_height" in series:
        below = np.nonzero(series["surface_height"] < p.transition_height)[0]
        end = min(end, int(below[0]) if len(below) else end)
    end = max(end, 2)
    return t[: end + 1], mass[: end + 1]


def _unmeasured(raw, series, versions) -> DEMResult:
    """The result with no rate yet: the record, its history and a drain run's emptying."""
    p = raw.inputs
    out = DEMResult(
        p, None, None, None, None, None, None, None, None, None, None, None,
        {}, series, raw.timings, versions, raw.complete, raw.status,
    )  # fmt: skip
    out.history = list(getattr(raw, "history", []))
    if p.protocol == "drain" and len(raw.t):
        from . import drain

        out.drain = drain.analyse(raw, series)
    return out


def _series(raw, p: DEMInputs) -> dict:
    """The time series per recycle interval, from the opening on (a drain run's with the
    measured surface height)."""
    out = {
        "t": np.array([0.0, *raw.t]),
        "discharged": np.array([0, *raw.discharged], dtype=float),
        "discharged_mass": np.array([0.0, *raw.discharged_mass]),
        "in_hopper": np.array([p.particles, *raw.in_hopper], dtype=float),
        "kinetic_energy": np.array([raw.opening_kinetic_energy, *raw.kinetic_energy]),
        "total_mass": np.array([raw.opening_mass, *raw.total_mass]),
    }
    surface = getattr(raw, "surface_height", [])
    if p.protocol == "drain" and len(surface) == len(raw.t) and raw.filled_surface is not None:
        out["surface_height"] = np.array([raw.filled_surface, *surface])
    return out


def _profiles(p: DEMInputs, raw, samples):
    """``(profiles, free-surface radius [m], bins that carry stress, phi_bulk)`` of the
    snapshots in the steady window.

    The profiles are the bins from the outlet up whose centre is at or below the free
    surface ``r_s`` (where phi falls below half its peak) and that carry stress;
    ``phi_bulk`` is the volume-weighted mean phi of those of them wholly below it (outer
    edge ``<= r_s``, :func:`~hopperflow.dem.measure.bulk_solids_fraction`), None if none
    is: a bin that straddles the surface is partly empty and is left out."""
    bins = measure.Bins(
        raw.bin_edges,
        p.sector_fraction * p.alpha,
        p.geometry,
        p.slot if p.geometry == "wedge" else 1.0,
    )
    prof = measure.block_profiles(samples, bins.volumes, n_blocks=min(5, len(samples)))
    r_s = measure.free_surface_radius(bins.centres, prof["phi"])
    centres = bins.centres
    scale = p.density * p.g * p.r0
    prof["sigma_rr_hat"] = prof["sigma_rr"] / scale
    prof["sigma_rr_hat_err"] = prof["sigma_rr_err"] / scale
    names = [n for name in PROFILES for n in (name, name + "_err")]
    keep = centres <= r_s
    for n in names:
        keep &= np.isfinite(prof[n])
    keep &= prof["sigma_rr"] > 0
    # the measured profile runs from the outlet up to the first bin that fails
    stop = int(np.argmin(keep)) if not keep.all() else keep.size
    keep[stop:] = False
    profiles = {"r_over_r0": centres[keep] / p.r0}
    profiles.update({n: prof[n][keep] for n in names})
    phi_bulk = measure.bulk_solids_fraction(bins.edges, prof["phi"], bins.volumes, r_s, stop)
    return profiles, r_s, stop, phi_bulk


#: The start of the note of a run whose phi_bulk :func:`reanalyse_bulk` measured again.
REANALYSED = "re-analysed from the stored profiles"
#: phi_bulk values this close (relative) are the same to the reference set's 6 digits.
SAME_PHI = 1e-5


def reanalyse_bulk(result: DEMResult) -> DEMResult | None:
    """``result`` with ``phi_bulk`` and what uses it (``bulk_density``, ``C``, ``C_err``,
    ``C_no_annulus``) measured again from its stored profiles under the rule of
    :func:`_profiles` (the bins wholly below the free surface ``r1_hat r0``), and a note
    saying so; None where that changes nothing (the same bins, or the same phi_bulk to
    :data:`SAME_PHI`: a run analysed under this rule) or cannot be done (no free surface
    or no rate measured).

    The stored profiles are the bins from the outlet up to the last one that carries
    stress (uniform width ``bin_width d`` from ``r0``), so the bulk bins are among them."""
    p = result.inputs
    prof = result.profiles
    n = len(prof.get("r_over_r0", ()))
    if result.r1_hat is None or result.W is None or result.phi_bulk is None or n == 0:
        return None
    if any(note.startswith(REANALYSED) for note in result.notes):
        return None  # done already
    edges = p.r0 + np.arange(n + 1) * (p.bin_width * p.particle_diameter)
    centres = np.asarray(prof["r_over_r0"], dtype=float) * p.r0
    if not np.allclose(0.5 * (edges[1:] + edges[:-1]), centres, rtol=1e-5, atol=0.0):
        raise InputError(f"{p.geometry} run: the stored profile bins are not uniform from r0")
    r_s = result.r1_hat * p.r0
    if int(np.count_nonzero(edges[1:] <= r_s)) >= n:
        return None
    length = p.slot if p.geometry == "wedge" else 1.0
    vols = measure.sector_volume(edges, p.sector_fraction * p.alpha, p.geometry, length)
    phi = measure.bulk_solids_fraction(edges, prof["phi"], vols, r_s, n)
    if phi is not None and abs(phi / result.phi_bulk - 1) <= SAME_PHI:
        return None  # analysed under this rule already (to the stored digits)
    out = copy.copy(result)
    out.notes = list(result.notes)
    out.phi_bulk = phi
    if phi is None:
        out.bulk_density = out.C = out.C_err = out.C_no_annulus = None
    else:
        out.bulk_density = p.density * phi
        out.C, out.C_no_annulus = (
            _beverloo_C(p, result.W, out.bulk_density, k) for k in (p.beverloo_k, 0.0)
        )
        out.C_err = None if out.C is None else out.C * result.W_err / result.W
    old = "none" if result.phi_bulk is None else f"{result.phi_bulk:.6g}"
    out.notes.append(
        f"{REANALYSED}: phi_bulk over the bins wholly below the free surface (outer edge "
        f"<= r1), was {old} with the partly empty bin at the surface"
    )
    return out


def _beverloo_of(p: DEMInputs, rate, phi_bulk) -> tuple:
    """``(rho_b, C, C_err, C with k = 0)`` of the rate at the measured bulk density (all
    None where no bulk region was measured)."""
    if phi_bulk is None:
        return None, None, None, None
    rho_b = p.density * phi_bulk
    C, C0 = (_beverloo_C(p, rate.W, rho_b, k) for k in (p.beverloo_k, 0.0))
    return rho_b, C, (None if C is None else C * rate.W_err / rate.W), C0


def _notes(raw, stop: int, win, series, clogged) -> list:
    notes = []
    if clogged is not None and raw.inputs.protocol != "drain":
        notes.append(_clog_note(raw.inputs, series, clogged))
    if stop < MIN_PROFILE_BINS and raw.inputs.bin is None:  # a silo's surface is its bin's
        notes.append(
            f"no measured free surface: only {stop} radial bins below it carry stress "
            f"(at least {MIN_PROFILE_BINS} needed); r1/r0 is not reported"
        )
    if getattr(raw, "band_raised", 0.0) > 0:
        notes.append(
            "the rain band 1-4 d above the settled surface was full at times: recycled "
            f"particles were placed up to {raw.band_raised / raw.inputs.particle_diameter:.0f} d "
            "higher"
        )
    if raw.periodic_replaced:
        notes.append(
            f"{raw.periodic_replaced} re-entering particles would have overlapped others and "
            "were put at free places in the band instead"
        )
    if not win.steady:
        notes.append(f"not steady: {win.reason}")
    return notes


#: How far a stored C (and the bulk density) may lie from what the stored rate, solids
#: fraction and hopper give: they are written to 6 significant digits (the stored runs lie
#: within 1e-5 of it); an edited one lies further.
SAME_STORED = 1e-4


def _check_beverloo(path, data: dict) -> None:
    """The stored bulk density, C and C (k = 0) follow from the stored rate, solids
    fraction and hopper, or the run directory is refused as edited."""
    if data.get("W") is None or data.get("bulk_density") is None:
        return
    p = DEMInputs.from_dict(data["inputs"])
    rho_b = p.density * data["phi_bulk"]
    given = {"bulk_density": rho_b}
    for key, k in (("C", p.beverloo_k), ("C_no_annulus", 0.0)):
        given[key] = _beverloo_C(p, data["W"], data["bulk_density"], k)
    for key, want in given.items():
        have = data.get(key)
        if (have is None) != (want is None) or (
            want is not None and abs(have - want) > SAME_STORED * abs(want)
        ):
            shown = "none" if want is None else f"{want:.6g}"
            raise InputError(
                f"{str(path)!r}: {key} = {have!r} does not follow from the rate, the solids "
                f"fraction and the hopper stored beside it (they give {shown}); the run "
                "directory is damaged or was edited"
            )


def _beverloo_C(p: DEMInputs, W: float, rho_b: float, k: float):
    """``W / (rho_b sqrt(g) (D_o - k d)^(5/2))`` (cone) or per length with the 3/2 power
    (wedge); None where the outlet is no wider than ``k d``."""
    eff = p.outlet - k * p.particle_diameter
    if eff <= 0:
        return None
    if p.geometry == "wedge":
        return W / p.slot / (rho_b * math.sqrt(p.g) * eff**1.5)
    return W / (rho_b * math.sqrt(p.g) * eff**2.5)


def _with_fields(result: DEMResult, raw, pick) -> DEMResult:
    """The field maps over the steady window's snapshots, and the run's history."""
    result.history = list(getattr(raw, "history", []))
    grid = getattr(raw, "grid", None)
    snaps = getattr(raw, "field_samples", [])
    if grid is None or len(snaps) != len(pick):
        return result
    maps = F.block_fields(np.asarray(snaps)[pick], grid, n_blocks=min(5, int(pick.sum())))
    result.fields = F.columns(grid, maps, result.inputs)
    return result


def _with_outlet(result: DEMResult, raw, window) -> DEMResult:
    """The profiles across the outlet and along the axis over the steady window (kept
    only where every recycle interval has its sums: a run resumed from a checkpoint made
    before they were measured has none), with a note where their rate and the measured
    one disagree by more than three standard errors."""
    from . import outlet as O

    sums, layout = getattr(raw, "outlet_samples", []), getattr(raw, "outlet", None)
    if layout is None or not len(sums) or len(sums) != len(raw.t):
        return result
    t = np.asarray(raw.t)
    pick = (t >= window[0] - 1e-12) & (t <= window[1] + 1e-12)
    if pick.sum() < 2:
        return result
    prof = O.block_profiles(np.asarray(sums)[pick], layout, result.inputs.g)
    result.outlet_profiles = {"across": prof["across"], "axis": prof["axis"]}
    p = result.inputs
    surface = None if result.r1_hat is None else result.r1_hat * p.r0 - p.apex_depth
    result.outlet = O.summary(prof, p, surface)
    W, Wp, e = result.W, prof["W_profile"], math.hypot(prof["W_profile_err"], result.W_err or 0)
    if W and math.isfinite(Wp) and abs(Wp - W) > 3 * e:
        result.notes.append(
            f"the outlet profiles' rate {Wp:.4g} kg/s differs from the measured W = {W:.4g} "
            f"kg/s by more than three standard errors ({e:.2g})"
        )
    return result


def _grid_json(result: DEMResult):
    f = result.fields
    if not f:
        return None
    p = result.inputs
    return {
        "frame": "polar about the virtual apex: r/r0, theta from the axis [deg]"
        + (" (both halves of the wedge folded)" if p.geometry == "wedge" else ""),
        "cells": len(f["r_over_r0"]),
        "radial_cell_d": F.RADIAL_CELL,
        "angular_cells": F.ANGULAR_CELLS,
    }


#: The bulk of the axis profiles: from this r/r0 up to BULK_TOP diameters below r1.
BULK_FROM, BULK_TOP = 1.5, 3.0


def bulk(result: DEMResult) -> dict | None:
    """Means of the axis profiles over the bulk (``r/r0`` from :data:`BULK_FROM` to
    :data:`BULK_TOP` diameters below the free surface: past the outlet region, below the
    rained-on top), with the error of the mean of independent bins; None without one."""
    prof, p = result.profiles, result.inputs
    if result.r1_hat is None or not len(prof.get("r_over_r0", ())):
        return None
    r = np.asarray(prof["r_over_r0"])
    top = result.r1_hat - BULK_TOP * p.particle_diameter / p.r0
    sel = (r >= BULK_FROM) & (r <= top)
    if not sel.any():
        return None
    out = {"r_over_r0": [float(r[sel][0]), float(r[sel][-1])], "bins": int(sel.sum())}
    for q in ("K", "f", "A_rr", "Z", "phi", "K3"):
        v, e = np.asarray(prof[q])[sel], np.asarray(prof[q + "_err"])[sel]
        out[q] = float(v.mean())
        out[q + "_err"] = float(np.sqrt(np.sum(e * e)) / sel.sum())
    return out


# --- the run directory -----------------------------------------------------------------
def save(result: DEMResult, directory) -> Path:
    """Write ``result`` as the run directory ``directory``, whole (built beside or inside
    it and put in place; an older run there is replaced, a user's files are left alone;
    an unfinished result does not replace a finished run: InputError)."""
    from . import rundir

    written = rundir.install(rundir.claim(directory), result)
    if written is None:
        raise InputError(
            f"{str(directory)!r} holds a finished run; an unfinished result does not replace "
            "it (nothing was changed)"
        )
    return written


def incomplete_note(res: DEMResult) -> str | None:
    """The mark of a run that did not finish, None for a finished one.

    It reads ``incomplete (interrupted at t = T s of TOTAL s; STATUS)``, with t counted
    from the opening of the outlet (0 while still settling)."""
    if res.complete:
        return None
    t = res.timeseries.get("t", ())
    reached = float(t[-1]) if len(t) else 0.0
    return f"incomplete (interrupted at t = {reached:.3g} s of {res.inputs.time:g} s; {res.status})"


def not_finished(res: DEMResult, what: str = "the DEM run") -> InputError:
    """The one-line refusal of an unfinished run, saying how to continue it."""
    return InputError(
        f"{what} is not finished ({res.status}); the same `hopperflow dem run` command "
        "(or with --resume) continues it from its last good checkpoint, or with --force "
        "runs it again"
    )


def is_run_directory(directory) -> bool:
    from ..store import read_manifest
    from . import rundir

    m = read_manifest(directory)
    return (m is not None and m["kind"] == rundir.KIND) or rundir.legacy(directory) is not None


def load(directory) -> DEMResult:
    """Read a run directory back into the :class:`DEMResult` it was written from, every
    file checked (a damaged one is refused naming the file and the field); a name
    ``reference:NAME`` reads one of the reference runs shipped with hopperflow."""
    from . import rundir, validate
    from .reference import resolve

    d = resolve(directory)
    rundir.open_run(d)  # a missing, foreign or damaged directory refused in one line
    data, ts, prof, flds, outl = validate.read_run_directory(d)
    _check_beverloo(d / "result.json", data)
    window = data.get("steady_window_s")
    return DEMResult(
        inputs=DEMInputs.from_dict(data["inputs"]),
        W=data["W"],
        W_err=data["W_err"],
        C=data["C"],
        C_err=data["C_err"],
        C_no_annulus=data["C_no_annulus"],
        steady_window_s=None if window is None else tuple(window),
        steady=data["steady"],
        trend_sigma=data["trend_sigma"],
        phi_bulk=data["phi_bulk"],
        bulk_density=data["bulk_density"],
        r1_hat=data["r1_hat"],
        profiles=prof,
        timeseries=ts,
        timings=data["timings"],
        versions=data["versions"],
        complete=data["complete"],
        status=data["status"],
        notes=data.get("notes", []),
        fields=flds,
        history=data.get("history", []),
        drain=data.get("drain") or {},
        outlet_profiles=outl,
        outlet=data.get("outlet") or {},
        clogged_at=data.get("clogged_at"),
    )


def reference_summary(name: str) -> dict:
    """One row of ``dem reference``: the inputs that name the reference run ``name`` and
    what it measured (:mod:`hopperflow.dem.reference`)."""
    from .reference import PREFIX, index

    res = load(PREFIX + name)
    p = res.inputs
    b = res.to_json()["bulk"] or {}
    row = {
        "name": name,
        "geometry": p.geometry,
        "particles": p.particles,
        "mu": p.mu,
        "wall_friction": p.mu_wall,
        "seed": p.seed,
        "alpha_deg": p.alpha_deg,
        "outlet": p.outlet,
        "particle_diameter": p.particle_diameter,
        "time": p.time,
        "fill": p.fill_method,
        "protocol": p.protocol,
        "W": res.W,
        "W_err": res.W_err,
        "periodic_depth": p.slot if p.geometry == "wedge" else None,
        "C": res.C,
        "C_err": res.C_err,
        "C_no_annulus": res.C_no_annulus,
        "r1_hat": res.r1_hat,
        "phi_bulk": res.phi_bulk,
        "steady": res.steady,
        "K_bulk": b.get("K"),
        "A_rr_bulk": b.get("A_rr"),
        "Kz_bulk": b.get("K3") if p.geometry == "wedge" else None,
        "command": index()["runs"].get(name, {}).get("command"),
    }
    return row
