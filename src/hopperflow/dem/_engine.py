"""Loading LAMMPS: the one place in hopperflow that imports it.

LAMMPS (GPL-2.0) is an optional extra, ``pip install "hopperflow[dem]"``, never bundled.
Its Python wheel needs the MPI library of the ``mpich`` wheel, which is not on the
loader's path: it is loaded here with ``RTLD_GLOBAL`` before ``import lammps``, so that
nobody has to set ``LD_LIBRARY_PATH``.
"""

from __future__ import annotations

import ctypes
import os
import sys
from functools import cache
from importlib import metadata
from pathlib import Path

from ..errors import InputError

EXTRA = 'pip install "hopperflow[dem]"'
MPI_LIBRARY = "libmpi.so.12"


def _candidate_dirs():
    yield Path(sys.prefix) / "lib"
    try:
        for f in metadata.files("mpich") or ():
            if f.name == MPI_LIBRARY:
                yield Path(f.locate()).parent
    except metadata.PackageNotFoundError:
        pass


def _preload_mpi() -> None:
    for d in _candidate_dirs():
        lib = d / MPI_LIBRARY
        if lib.exists():
            ctypes.CDLL(os.fspath(lib), mode=ctypes.RTLD_GLOBAL)
            return
    # no wheel's MPI: a system MPICH on the loader's path may still serve


@cache
def lammps_module():
    """The ``lammps`` Python module, with MPI preloaded; a one-line error naming the extra
    when it is not installed."""
    try:
        metadata.version("lammps")
    except metadata.PackageNotFoundError:
        raise InputError(f"DEM needs LAMMPS, an optional extra: {EXTRA}") from None
    _preload_mpi()
    try:
        import lammps
    except (ImportError, OSError) as exc:
        raise InputError(
            f"LAMMPS is installed but does not load ({exc}); reinstall with {EXTRA}"
        ) from None
    return lammps


def versions() -> dict:
    """Versions of what a run used (recorded in every run directory)."""
    out = {"python": sys.version.split()[0]}
    for dist in ("hopperflow", "lammps", "mpich", "numpy", "scipy"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = None
    return out


def available() -> bool:
    """Whether the DEM extra is installed (without importing LAMMPS)."""
    try:
        metadata.version("lammps")
    except metadata.PackageNotFoundError:
        return False
    return True
