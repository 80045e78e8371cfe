"""A DEM run directory on disk: claimed before the work, written while the run goes on,
read back checked.

The directory is a hopperflow result of kind ``dem-run`` (:mod:`hopperflow.store`:
a manifest ``hopperflow.json`` lists what belongs to it; a user's files are never
touched). It holds

- ``result.json``: inputs, versions, protocol, timings, status and every scalar result;
- ``timeseries.csv``: one row per recycle interval;
- ``profiles.csv``: one row per radial bin on the axis sector, each quantity with its error;
- ``fields.csv``: the field maps, one row per grid cell (:mod:`hopperflow.dem.fields`);
- ``outlet.csv`` and ``axis.csv``: the profiles across the outlet and along the axis
  (:mod:`hopperflow.dem.outlet`), in runs made since they are measured;
- ``checkpoints/`` while the run is unfinished (:mod:`hopperflow.dem.checkpoint`);
- ``.hopperflow-staged/`` while a run that is to replace this one goes on (itself a run
  directory, installed here when it is complete).

While a run goes on, each checkpoint is followed by the results so far (each file
replaced atomically, the manifest last, ``complete: false``); the finished result is
installed whole and the checkpoints removed. Directories written before manifests
existed (``result.json`` + ``timeseries.csv`` + ``profiles.csv``) are recognised.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np

from .. import store
from ..errors import InputError
from .checkpoint import DIRECTORY as CHECKPOINTS

KIND = "dem-run"
LEGACY_FILES = ("result.json", "timeseries.csv", "profiles.csv")
#: The files a run directory holds, whatever else it has.
FILES = ("result.json", "timeseries.csv", "profiles.csv")
#: The columns of ``timeseries.csv``.
TIMESERIES = ("t", "discharged", "discharged_mass", "in_hopper", "kinetic_energy", "total_mass")
#: Its columns that only some runs have (a drain run's measured surface height, m).
TIMESERIES_OPTIONAL = ("surface_height",)
#: Profiles in the result (each with ``_err``), besides ``r_over_r0``: the columns of
#: ``profiles.csv``.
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


def legacy(directory) -> dict | None:
    """The manifest a run directory written before manifests would have had."""
    d = Path(directory)
    if all((d / f).is_file() for f in LEGACY_FILES):
        return {"kind": KIND, "complete": None, "entries": list(LEGACY_FILES)}
    return None


def claim(out) -> store.Claim:
    """Check ``out`` before any work (a new path, an empty directory or a dem-run)."""
    from .reference import refuse_as_output

    refuse_as_output(out)
    # a damaged or edited run is refused by its reader and replaced only with --force
    return store.claim(out, KIND, what="run directory", legacy=legacy, edits_are_users=False)


def open_run(directory) -> dict:
    """The manifest of the run directory ``directory`` (or the one a run written before
    manifests would have had), checked by :func:`hopperflow.store.open_result`."""
    return store.open_result(
        directory, KIND, what="run directory", legacy=_legacy_to_read, optional=(CHECKPOINTS,)
    )


#: Keys of a continuum solve's ``result.json`` that no run's has: a directory without a
#: manifest that holds one is that solve, not a damaged run.
_CONTINUUM_KEYS = ("eta_min_extrapolated", "stages", "converged")


def _legacy_to_read(directory) -> dict | None:
    """A directory without a manifest read as a run if it has a ``result.json`` (its
    missing files then named): lenient, as writing (:func:`legacy`) is not; a continuum
    solve's (its keys) is named as one."""
    path = Path(directory) / "result.json"
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        data = None  # the reader says what is wrong with it
    if isinstance(data, dict) and all(k in data for k in _CONTINUUM_KEYS):
        return {"kind": "continuum", "complete": None, "entries": ["result.json"]}
    return {"kind": KIND, "complete": None, "entries": list(LEGACY_FILES)}


def csv_text(columns: dict) -> str:
    """Columns of equal length as CSV; NaN written as an empty field."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    names = list(columns)
    w.writerow(names)
    n = len(next(iter(columns.values()))) if columns else 0
    for i in range(n):
        w.writerow(["" if not np.isfinite(v := float(columns[c][i])) else repr(v) for c in names])
    return buf.getvalue()


def result_files(result) -> dict[str, str]:
    """The text of each file of a run directory for ``result``."""
    data = result.to_json()
    out = {
        "result.json": json.dumps(data, indent=2, allow_nan=False) + "\n",
        "timeseries.csv": csv_text(
            {
                k: v
                for k in (*TIMESERIES, *TIMESERIES_OPTIONAL)
                if (v := result.timeseries.get(k)) is not None
            }
        ),
        "profiles.csv": csv_text(result.profiles),
    }
    if result.fields:
        out["fields.csv"] = csv_text(result.fields)
    if result.outlet_profiles:
        out["outlet.csv"] = csv_text(result.outlet_profiles["across"])
        out["axis.csv"] = csv_text(result.outlet_profiles["axis"])
    return out


def install(claimed: store.Claim, result) -> Path | None:
    """Put a finished (or failed) result in place whole; checkpoints go with the old
    entries. A failed one does not replace a finished one (None is returned)."""
    tmp = store.scratch(claimed)
    try:
        for name, text in result_files(result).items():
            (tmp / name).write_text(text, encoding="utf-8")
    except BaseException:
        store.discard(tmp)
        raise
    return store.install(claimed, tmp, complete=bool(result.complete))


def write_partial(target: Path, result) -> None:
    """The results so far of a running (or interrupted) run beside its checkpoints: the
    manifest removed first, each file replaced atomically, the manifest written last."""
    target.mkdir(parents=True, exist_ok=True)
    old = store.read_manifest(target)
    (target / store.MANIFEST).unlink(missing_ok=True)
    files = result_files(result)
    for name, text in files.items():
        store.write_text_atomic(target / name, text)
    entries = sorted({*files, *([CHECKPOINTS] if (target / CHECKPOINTS).is_dir() else [])})
    for name in set(old["entries"]) - set(entries) if old else ():
        p = target / name
        if p.is_file():
            p.unlink()
    manifest = {"kind": KIND, "complete": False, "entries": entries}
    store.write_manifest(target, manifest)


def read_csv(path: Path) -> dict:
    """Columns of a CSV file as float arrays (an empty field is NaN); InputError naming
    the file and the line where it is not a table of numbers."""

    def bad(what):
        return InputError(f"{str(path)!r}{what}; the run directory is damaged or was edited")

    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise bad(f": not readable ({exc})") from None
    if not rows:
        raise bad(" is empty (a run directory's tables have a header row)")
    names, body = rows[0], rows[1:]
    cols = {n: np.empty(len(body)) for n in names}
    for i, row in enumerate(body, start=2):
        if len(row) != len(names):
            raise bad(f" line {i}: {len(row)} fields, the header names {len(names)}")
        for n, v in zip(names, row, strict=True):
            try:
                cols[n][i - 2] = float(v) if v != "" else np.nan
            except ValueError:
                raise bad(f" line {i}: {n} = {v!r} is not a number") from None
    return cols


__all__ = [
    "FILES",
    "KIND",
    "PROFILES",
    "TIMESERIES",
    "claim",
    "install",
    "legacy",
    "open_run",
    "read_csv",
    "write_partial",
]
