"""Loading DOLFINx: the one place in hopperflow that imports it (and gmsh, PETSc, MPI).

DOLFINx comes from the ``dolfinx-solver-real`` wheel (LGPL-3, bundling PETSc with MUMPS
and MPICH), an optional extra for Python >= 3.12: ``pip install "hopperflow[continuum]"``
(from a source checkout, ``pip install ".[continuum]"`` there: :func:`install_hint`).
``import dolfinx_solver`` must come before ``import dolfinx`` (it loads the bundled MPI
library); this module does so, once. PETSc installs its own handlers for SIGTERM and
other signals when it starts (they print a banner and abort through MPI); they are
removed and Python's handlers put back, so that a signal ends a solve the way it ends
every hopperflow command. PETSc's warning at exit about options never read (a problem
built, then a signal before its first factorisation) is switched off: it went to
stdout. DOLFINx's problem classes free their PETSc objects in
``__del__`` assuming ``__init__`` finished; a problem a signal cut short in its
construction (compiling its forms can take seconds) fails there with an AttributeError
that Python would print as "Exception ignored in ..." after the command's one-line
message: :func:`quiet_half_built_finalisers` drops exactly those.
"""

from __future__ import annotations

import sys
from functools import cache
from importlib import metadata

from ..errors import InputError

EXTRA = 'pip install "hopperflow[continuum]"'
NEEDS = "the continuum solver needs Python >= 3.12 and its extra"


def install_hint() -> str:
    """The command that installs the continuum extra for this hopperflow: from the package
    index, or, for a hopperflow installed from a source checkout, from that checkout."""
    import json
    from urllib.parse import unquote, urlparse

    try:
        text = metadata.distribution("hopperflow").read_text("direct_url.json")
        info = json.loads(text) if text else {}
    except (metadata.PackageNotFoundError, ValueError):
        info = {}
    url = info.get("url", "") if isinstance(info, dict) else ""
    if isinstance(info, dict) and "dir_info" in info and url.startswith("file://"):
        where = unquote(urlparse(url).path)
        editable = "-e " if (info.get("dir_info") or {}).get("editable") else ""
        return (
            f'pip install {editable}"{where}[continuum]" (hopperflow is installed from that '
            "checkout)"
        )
    return EXTRA


def available() -> bool:
    """Whether the continuum extra can run here (without importing it)."""
    if sys.version_info < (3, 12):
        return False
    for dist in ("dolfinx-solver-real", "gmsh"):
        try:
            metadata.version(dist)
        except metadata.PackageNotFoundError:
            return False
    return True


@cache
def modules():
    """``(dolfinx, ufl, basix_ufl, gmsh, MPI, PETSc)``, imported in the order they need; a
    one-line error naming what is missing otherwise."""
    if sys.version_info < (3, 12):
        v = ".".join(map(str, sys.version_info[:2]))
        raise InputError(f"{NEEDS} (this is Python {v}): in a 3.12 environment, {install_hint()}")
    if not available():
        raise InputError(f"{NEEDS}: {install_hint()}")
    try:
        # isort: off
        import dolfinx_solver  # noqa: F401  - first: it loads the bundled MPI library
        from mpi4py import MPI
        from petsc4py import PETSc
        import basix.ufl
        import dolfinx
        import dolfinx.fem.petsc
        import dolfinx.io
        import gmsh
        import ufl

        # isort: on
    except (ImportError, OSError) as exc:
        raise InputError(
            f"the continuum extra is installed but does not load ({exc}); {install_hint()}"
        ) from None
    PETSc.Sys.popSignalHandler()
    # a problem built but never factorised (a signal in between) leaves its MUMPS options
    # unread, and PETSc's finalisation would print a warning about them on stdout
    PETSc.Options().setValue("options_left", "0")
    python_signal_handlers()
    quiet_half_built_finalisers()
    return dolfinx, ufl, basix.ufl, gmsh, MPI, PETSc


def python_signal_handlers() -> None:
    """Re-register Python's signal handlers at the C level, where PETSc (when it starts)
    and gmsh (each time it is initialised) replace them while Python still believes its
    own are installed."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        return
    for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP, signal.SIGUSR1, signal.SIGUSR2):
        handler = signal.getsignal(sig)
        if handler is not None:
            signal.signal(sig, handler)


def _half_built_finaliser(unraisable) -> bool:
    """Whether ``unraisable`` is a DOLFINx finaliser failing on a half-built object."""
    obj = getattr(unraisable, "object", None)
    module = getattr(obj, "__module__", None) or ""
    qualname = getattr(obj, "__qualname__", None) or ""
    return (
        issubclass(unraisable.exc_type, AttributeError)
        and module.split(".")[0] == "dolfinx"
        and qualname.endswith(".__del__")
    )


def quiet_half_built_finalisers() -> None:
    """Drop the unraisable AttributeErrors of DOLFINx finalisers (objects whose
    construction a signal interrupted); pass every other one to the previous hook."""
    previous = sys.unraisablehook
    if getattr(previous, "hopperflow_quiet", False):
        return

    def hook(unraisable) -> None:
        if not _half_built_finaliser(unraisable):
            previous(unraisable)

    hook.hopperflow_quiet = True
    sys.unraisablehook = hook


def versions() -> dict:
    out = {"python": sys.version.split()[0]}
    for dist in ("hopperflow", "dolfinx-solver-real", "fenics-ufl", "gmsh", "petsc4py", "numpy"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = None
    return out
