"""Parameter sweeps over mu, r1 and the model: one tidy row per case."""

from __future__ import annotations

import json
import shutil
import sys
import warnings

import numpy as np

from . import _validate, store
from .errors import InputError, UnboundedFlowWarning
from .geometry import resolve as resolve_geometry
from .radial import MODELS, R1_DEFAULT, end_values, model_options

#: The kind of output file a sweep is (:mod:`hopperflow.store`).
KIND = "sweep"
COLUMNS = (
    "model",
    "mu",
    "r1",
    "alpha_deg",
    "V_hat",
    "K_top",
    "K_bottom",
    "f_top",
    "f_bottom",
    "C_small_angle",
    "C_exact",
)

#: Cases per progress step; each step is one vectorised call.
CHUNK = 50_000
#: Values one sweep axis may have (the whole sweep is capped in rows by the command).
MAX_VALUES = 5_000_000


def parse_values(name: str, text: str) -> np.ndarray:
    """Parse ``start:stop:count`` (inclusive, evenly spaced) or a comma list of numbers.

    Examples
    --------
    >>> parse_values("mu", "0:1:5").tolist()
    [0.0, 0.25, 0.5, 0.75, 1.0]
    >>> parse_values("r1", "2,5,10").tolist()
    [2.0, 5.0, 10.0]
    """
    opt = name if name.startswith("--") else f"--{name}"  # "mu" or "--wall-friction"
    text = text.strip()
    allowed = "a number, a comma list like 2,5,10, or start:stop:count like 0:1:101"
    try:
        if ":" in text:
            parts = text.split(":")
            if len(parts) != 3:
                raise ValueError
            start, stop = float(parts[0]), float(parts[1])
            count = int(parts[2])
        else:
            values = np.array([float(x) for x in text.split(",")])
    except ValueError:
        raise InputError(f"{opt}: cannot read {text!r}; give {allowed}") from None
    if ":" in text:
        if count < 1 or (count == 1 and start != stop):
            raise InputError(f"{opt}: count in {text!r} must be >= 2 (or 1 with start = stop)")
        if count > MAX_VALUES:
            raise InputError(
                f"{opt}: count {count} is more than the {MAX_VALUES} values a sweep axis "
                "may have; split the sweep"
            )
        # to 15 significant digits: 0.3, not linspace's 0.30000000000000004, in the output
        values = np.array([float(f"{v:.15g}") for v in np.linspace(start, stop, count)])
    if values.size == 0 or not np.all(np.isfinite(values)):
        raise InputError(f"{opt}: {text!r} holds a non-finite value; give {allowed}")
    return values


def sweep(
    mu,
    r1=R1_DEFAULT,
    models=tuple(MODELS),
    alpha_deg=None,
    params=None,
    progress=None,
    geometry=None,
    **options,
) -> dict[str, np.ndarray]:
    """Every combination of ``mu``, ``r1`` and model, as columns of equal length.

    Parameters
    ----------
    mu, r1 : array_like
        Values to combine (outer product), each 1-D.
    models : sequence of str
        Keys of :data:`hopperflow.MODELS`.
    alpha_deg : float, optional
        Half-angle for the Beverloo coefficients [deg] (default 30, or the geometry's).
    params : mapping, optional
        Material-constant overrides, applied at every mu.
    progress : callable, optional
        Called with the number of cases finished after each chunk.
    geometry : Cone, Wedge, 'cone' or 'wedge', optional
        Default the cone.
    **options
        Model options (``hgt_K``, ``hgt_delta``), passed to the models that take them;
        an option that none of ``models`` takes is refused.

    Returns
    -------
    dict
        Column name -> array, in the order of :data:`COLUMNS`; one row per case,
        models outermost, then r1, then mu.
    """
    mu = np.atleast_1d(_validate.as_finite("mu", mu)).ravel()
    r1 = np.atleast_1d(_validate.as_finite("r1", r1)).ravel()
    if len(models) == 0:
        raise InputError("models must name at least one model; allowed: " + ", ".join(MODELS))
    for m in models:
        _validate.choice("model", m, tuple(MODELS))
    geometry = resolve_geometry(geometry, alpha_deg)
    given = model_options(models, options)
    R1, MU = (a.ravel() for a in np.meshgrid(r1, mu, indexing="ij"))
    cols: dict[str, list] = {c: [] for c in COLUMNS}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", UnboundedFlowWarning)
        _fill(cols, MU, R1, models, params, geometry, given, progress)
    if caught:  # one line for the whole sweep, not one per block and model
        limit = (1 + geometry.m) / geometry.m
        pairs = zip(cols["model"], cols["K_bottom"], strict=True)
        low = sorted({str(m[0]) for m, K in pairs if (K < limit).any()})
        n = int(sum(int((K < limit).sum()) for K in cols["K_bottom"]))
        total = sum(len(x) for x in cols["mu"])
        warnings.warn(
            f"K < {limit:g} at the outlet of the smooth {geometry.name} in {n} of {total} rows "
            f"(models {', '.join(low)}): there V_hat grows without bound with r1",
            UnboundedFlowWarning,
            stacklevel=2,
        )
    return {k: np.concatenate([np.atleast_1d(x) for x in v]) for k, v in cols.items()}


def _fill(cols, MU, R1, models, params, geometry, given, progress) -> None:
    for model in models:
        extra = {k: v for k, v in given.items() if k in MODELS[model].options}
        for start in range(0, MU.size, CHUNK):
            block = slice(start, start + CHUNK)
            ends = end_values(
                MU[block], model, r1=R1[block], params=params, geometry=geometry, **extra
            )
            n = MU[block].size
            cols["model"].append(np.full(n, model))
            cols["mu"].append(MU[block])
            cols["r1"].append(R1[block])
            cols["alpha_deg"].append(np.full(n, geometry.half_angle_deg))
            for k in ("V_hat", "K_top", "K_bottom", "f_top", "f_bottom"):
                cols[k].append(np.broadcast_to(ends[k], (n,)))
            V = np.atleast_1d(ends["V_hat"])
            cols["C_small_angle"].append(geometry.beverloo_coefficient(V, "small-angle"))
            cols["C_exact"].append(geometry.beverloo_coefficient(V, "exact"))
            if progress is not None:
                progress(n)


def _chunks(columns: dict):
    """Rows in blocks of CHUNK: ``(number of rows, row tuples)``, numbers as floats."""
    n = len(columns["mu"])
    for start in range(0, n, CHUNK):
        block = slice(start, start + CHUNK)
        lists = [np.asarray(columns[c])[block].tolist() for c in COLUMNS]
        yield len(lists[0]), zip(*lists, strict=True)


def csv_chunks(columns: dict):
    """CSV text in pieces, ``(rows in the piece, text)``: the header, then blocks of rows.
    Floats are written in shortest round-trip form."""
    yield 0, ",".join(COLUMNS) + "\n"
    for n, rows in _chunks(columns):
        yield n, "".join(row[0] + "," + ",".join(map(repr, row[1:])) + "\n" for row in rows)


def json_chunks(columns: dict, inputs: dict):
    """The JSON document ``{"inputs", "columns", "rows": [{column: value}, ...]}`` in
    pieces, ``(rows in the piece, text)``."""
    head = {"inputs": inputs, "columns": list(COLUMNS)}
    yield 0, json.dumps(head, allow_nan=False)[:-1] + ', "rows": ['
    sep = ""
    for n, rows in _chunks(columns):
        text = ", ".join(
            json.dumps(dict(zip(COLUMNS, row, strict=True)), allow_nan=False) for row in rows
        )
        yield n, sep + text
        sep = ", "
    yield 0, "]}\n"


def to_csv(columns: dict) -> str:
    """CSV text with a header; floats written in shortest round-trip form."""
    return "".join(text for _, text in csv_chunks(columns))


def to_json(columns: dict, inputs: dict) -> str:
    return "".join(text for _, text in json_chunks(columns, inputs))


def write(columns: dict, path, inputs: dict, progress=None) -> None:
    """Write a sweep to ``.csv`` or ``.json`` (by suffix), atomically, block by block;
    ``progress`` is called with the number of rows of each block written. ``path`` is a
    file name or a :func:`hopperflow.store.claim_file` claim (a user's file of that name
    is refused, :mod:`hopperflow.store`)."""
    claimed = path if isinstance(path, store.FileClaim) else store.claim_file(path, KIND)
    path = str(claimed.path)
    if path.endswith(".csv"):
        chunks = csv_chunks(columns)
    elif path.endswith(".json"):
        chunks = json_chunks(columns, inputs)
    else:
        raise InputError(f"--out must end in .csv or .json; got {path!r}")
    store.write_file(claimed, lambda fh: stream(chunks, fh, progress), mode="w")


def stream(chunks, fh, progress=None) -> None:
    """Write the pieces of :func:`csv_chunks` or :func:`json_chunks` to ``fh``."""
    for n, text in chunks:
        fh.write(text)
        if progress is not None and n:
            progress(n)


def progress_bar(total: int, file=None, delay: float = 1.0, unit: str = "case", desc=None):
    """A tqdm bar on stderr, shown only on a terminal and only after ``delay`` seconds.

    Returns ``(update, close)``.
    """
    from tqdm import tqdm

    file = sys.stderr if file is None else file
    isatty = getattr(file, "isatty", lambda: False)
    # the terminal size, falling back to 80x24 where a pty reports 0x0 (tqdm would then
    # hide the bar as "below the screen")
    size = shutil.get_terminal_size()
    bar = tqdm(
        total=total,
        unit=unit,
        desc=desc,
        unit_scale=True,
        delay=delay,
        file=file,
        disable=not isatty(),
        leave=False,
        ncols=size.columns,
        nrows=size.lines,
    )
    return bar.update, bar.close
