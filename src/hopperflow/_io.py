"""Atomic file output: a reader never sees a half-written file."""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

from .errors import InputError


def write_atomic(target, write, mode: str = "wb") -> Path:
    """Call ``write(file)`` on a temporary file beside ``target``, then rename it into place.

    On any error the temporary file is removed and ``target`` is left as it was.
    """
    target = Path(target)
    if not target.parent.is_dir():
        raise InputError(f"output directory {str(target.parent)!r} does not exist")
    if target.is_dir():
        raise InputError(f"output file {str(target)!r} is a directory; give a file name")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".part", dir=target.parent)
    except OSError as exc:
        raise InputError(f"cannot write {str(target)!r}: {exc.strerror or exc}") from None
    try:
        with os.fdopen(fd, mode, **({} if "b" in mode else {"encoding": "utf-8"})) as fh:
            write(fh)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the usual permissions
        os.replace(tmp, target)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise InputError(f"cannot write {str(target)!r}: {exc.strerror or exc}") from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return target


def check_writable(target) -> Path:
    """Refuse, before any work, an output file that cannot be written (a missing or
    unwritable directory, or a directory where the file should be)."""
    target = Path(target)
    probe = target.parent / f".{target.name}.probe"
    try:
        write_atomic(probe, lambda fh: None)
    except InputError as exc:
        raise InputError(str(exc).replace(str(probe), str(target))) from None
    probe.unlink(missing_ok=True)
    if target.is_dir():
        raise InputError(f"output file {str(target)!r} is a directory; give a file name")
    return target


def write_text_atomic(target, text: str) -> Path:
    return write_atomic(target, lambda fh: fh.write(text), mode="w")


def output_dir(path) -> Path:
    """Create the output directory if needed; refuse a path that is a file, and a
    directory that holds a DEM run, a campaign or a continuum result (its manifest, or a
    ``result.json`` of a run written before manifests): figures and reports are not put
    among a long run's files."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise InputError(f"output path {str(p)!r} exists and is not a directory")
    if p.is_dir():
        from ._resultdir import MANIFEST, read_manifest

        held = read_manifest(p)
        if held is not None or (p / "result.json").is_file() or (p / MANIFEST).is_file():
            kind = held["kind"] if held else "run"
            raise InputError(
                f"output path {str(p)!r} holds a hopperflow {kind} result; give another "
                "directory for the figures and reports (nothing was changed)"
            )
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create output directory {str(p)!r}: {exc.strerror}") from None
    check_writable(p / "probe")
    return p


def new_temporary_dir(target) -> Path:
    """A temporary directory beside ``target`` to build a whole output directory in."""
    target = Path(target)
    try:
        return Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".part", dir=target.parent))
    except OSError as exc:
        raise InputError(f"cannot write {str(target)!r}: {exc.strerror or exc}") from None


def replace_dir(tmp, target) -> Path:
    """Put the finished directory ``tmp`` at ``target`` by renames (an older ``target``
    is moved aside first, then removed): a reader sees the old one or the new one, whole."""
    tmp, target = Path(tmp), Path(target)
    os.chmod(tmp, 0o777 & ~_umask())
    if target.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".old", dir=target.parent))
        os.replace(target, old / "previous")
        os.replace(tmp, target)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.replace(tmp, target)
    return target


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
