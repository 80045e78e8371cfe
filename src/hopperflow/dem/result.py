"""A DEM run's analysis, its run directory, and reloading it.

A run directory holds ``result.json`` (inputs, versions, protocol, timings, status and
every scalar result), ``timeseries.csv`` (one row per recycle interval) and
``profiles.csv`` (one row per radial bin, each quantity with its error). It is written
whole into a temporary directory beside the target and renamed into place, so a reader
never sees half of one; a run that failed keeps what it measured, marked incomplete.
"""

from __future__ import annotations

import csv
import io
import json
import math
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._io import new_temporary_dir, replace_dir
from ..errors import InputError
from . import measure
from .inputs import PROTOCOLS, DEMInputs

FILES = ("result.json", "timeseries.csv", "profiles.csv")
TIMESERIES = ("t", "discharged", "discharged_mass", "in_hopper", "kinetic_energy", "total_mass")
#: Profiles in the result (each with ``_err``), besides ``r_over_r0``.
PROFILES = (
    "sigma_rr",
    "sigma_rr_hat",
    "K",
    "f",
    "K3",
    "sigma_rth",
    "kinetic_rr",
    "kinetic_thth",
    "phi",
    "A_rr",
    "Z",
)


@dataclass
class DEMResult:
    """What a DEM hopper run measured.

    ``W`` [kg/s] (over the periodic depth ``inputs.slot`` for a wedge; ``W_per_length`` [kg/(s m)]
    too) with its block-average error over the steady window ``steady_window_s`` (seconds
    after the outlet opened); ``C`` Beverloo's coefficient with the documented ``k`` and
    ``rho_b = density * phi_bulk`` (``phi_bulk`` the mean measured solids fraction in the
    measuring sector below the free surface), ``C_no_annulus`` the same with ``k = 0`` (the
    form of the radial theories' C); ``r1_hat`` the measured free-surface radius over
    ``r0``; ``profiles`` by bin (``r_over_r0`` and each of :data:`PROFILES` with ``_err``);
    ``timeseries`` per recycle interval.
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
    empty = DEMResult(
        p, None, None, None, None, None, None, None, None, None, None, None,
        {}, series, raw.timings, versions, raw.complete, raw.status,
    )  # fmt: skip
    if len(raw.t) < 4 or series["discharged"][-1] == 0:
        empty.notes.append("too short a record for a rate: nothing was analysed")
        if raw.complete:
            raise InputError(
                "the run discharged too little to measure a rate (no particles left, or "
                "under four recycle intervals); allowed: a longer --time or a wider outlet"
            )
        return empty
    t, mass = series["t"], series["discharged_mass"]
    t0, t1, steady = measure.steady_window(t, mass)
    rate = measure.discharge_rate(t, mass, (t0, t1))
    st = np.asarray(raw.sample_t)
    pick = st >= t0 - 1e-12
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
    notes = _notes(raw, stop, steady)
    if phi_bulk is None:
        rho_b = C = C_err = C0 = None
    else:
        rho_b = p.density * phi_bulk
        C, C0 = (_beverloo_C(p, rate.W, rho_b, k) for k in (p.beverloo_k, 0.0))
        C_err = None if C is None else C * rate.W_err / rate.W
    return DEMResult(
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
        r1_hat=r_s / p.r0,
        profiles=profiles,
        timeseries=series,
        timings=raw.timings,
        versions=versions,
        complete=raw.complete,
        status=raw.status,
        notes=notes,
    )


def _series(raw, p: DEMInputs) -> dict:
    """The time series per recycle interval, from the opening on."""
    return {
        "t": np.array([0.0, *raw.t]),
        "discharged": np.array([0, *raw.discharged], dtype=float),
        "discharged_mass": np.array([0.0, *raw.discharged_mass]),
        "in_hopper": np.array([p.particles, *raw.in_hopper], dtype=float),
        "kinetic_energy": np.array([raw.opening_kinetic_energy, *raw.kinetic_energy]),
        "total_mass": np.array([raw.opening_mass, *raw.total_mass]),
    }


def _profiles(p: DEMInputs, raw, samples):
    """``(profiles, free-surface radius [m], bins that carry stress, phi_bulk)`` of the
    snapshots in the steady window."""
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
    vols = bins.volumes[:stop]
    phi_bulk = float(np.sum(prof["phi"][:stop] * vols) / np.sum(vols)) if stop else None
    return profiles, r_s, stop, phi_bulk


def _notes(raw, stop: int, steady) -> list:
    notes = []
    if stop < 3:
        notes.append(f"only {stop} radial bins below the free surface carry stress")
    if raw.periodic_replaced:
        notes.append(
            f"{raw.periodic_replaced} re-entering particles would have overlapped others and "
            "were put at free places in the band instead"
        )
    if not steady:
        notes.append(
            "no part of the record passes the steadiness test (a trend of the block rates "
            f"beyond {measure.TREND_LIMIT:g} standard errors); run longer"
        )
    return notes


def _beverloo_C(p: DEMInputs, W: float, rho_b: float, k: float):
    """``W / (rho_b sqrt(g) (D_o - k d)^(5/2))`` (cone) or per length with the 3/2 power
    (wedge); None where the outlet is no wider than ``k d``."""
    eff = p.outlet - k * p.particle_diameter
    if eff <= 0:
        return None
    if p.geometry == "wedge":
        return W / p.slot / (rho_b * math.sqrt(p.g) * eff**1.5)
    return W / (rho_b * math.sqrt(p.g) * eff**2.5)


# --- the run directory -----------------------------------------------------------------
def _csv_text(columns: dict) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    names = list(columns)
    w.writerow(names)
    n = len(next(iter(columns.values()))) if columns else 0
    for i in range(n):
        w.writerow([repr(float(columns[c][i])) for c in names])
    return buf.getvalue()


def _read_csv(path: Path) -> dict:
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    if not rows:
        return {}
    names, body = rows[0], rows[1:]
    return {n: np.array([float(r[i]) for r in body]) for i, n in enumerate(names)}


def save(result: DEMResult, directory) -> Path:
    """Write ``result`` as the run directory ``directory``, atomically (a temporary
    directory beside it, renamed into place; an older run there is replaced)."""
    target = Path(directory)
    parent = target.parent if str(target.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"the parent of the run directory, {str(parent)!r}, does not exist")
    data = result.to_json()
    text = json.dumps(data, indent=2, allow_nan=False) + "\n"
    ts = {k: result.timeseries[k] for k in TIMESERIES}
    tmp = new_temporary_dir(parent / target.name)
    try:
        (tmp / "result.json").write_text(text, encoding="utf-8")
        (tmp / "timeseries.csv").write_text(_csv_text(ts), encoding="utf-8")
        (tmp / "profiles.csv").write_text(_csv_text(result.profiles), encoding="utf-8")
        replace_dir(tmp, target)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return target


def is_run_directory(directory) -> bool:
    return (Path(directory) / "result.json").is_file()


def load(directory) -> DEMResult:
    """Read a run directory back into the :class:`DEMResult` it was written from."""
    d = Path(directory)
    if not d.is_dir():
        raise InputError(f"{str(d)!r} is not a directory; give a run directory of `dem run`")
    missing = [f for f in FILES if not (d / f).is_file()]
    if missing:
        raise InputError(
            f"{str(d)!r} is not a complete run directory (missing {', '.join(missing)})"
        )
    try:
        data = json.loads((d / "result.json").read_text(encoding="utf-8"))
        inputs = DEMInputs.from_dict(data["inputs"])
        ts = _read_csv(d / "timeseries.csv")
        prof = _read_csv(d / "profiles.csv")
    except (ValueError, KeyError, TypeError, OSError) as exc:
        raise InputError(f"cannot read the run directory {str(d)!r}: {exc}") from None
    window = data.get("steady_window_s")
    return DEMResult(
        inputs=inputs,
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
    )
