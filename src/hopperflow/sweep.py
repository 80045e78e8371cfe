"""Parameter sweeps over mu, r1 and the model: one tidy row per case."""

from __future__ import annotations

import json
import shutil
import sys

import numpy as np

from . import _validate
from ._io import write_text_atomic
from .discharge import beverloo_coefficient
from .errors import InputError
from .radial import MODELS, R1_DEFAULT, end_values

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


def parse_values(name: str, text: str) -> np.ndarray:
    """Parse ``start:stop:count`` (inclusive, evenly spaced) or a comma list of numbers.

    Examples
    --------
    >>> parse_values("mu", "0:1:5").tolist()
    [0.0, 0.25, 0.5, 0.75, 1.0]
    >>> parse_values("r1", "2,5,10").tolist()
    [2.0, 5.0, 10.0]
    """
    text = text.strip()
    allowed = "a number, a comma list like 2,5,10, or start:stop:count like 0:1:101"
    try:
        if ":" in text:
            parts = text.split(":")
            if len(parts) != 3:
                raise ValueError
            start, stop = float(parts[0]), float(parts[1])
            count = int(parts[2])
            if count < 1 or (count == 1 and start != stop):
                raise InputError(
                    f"--{name}: count in {text!r} must be >= 2 (or 1 with start = stop)"
                )
            values = np.linspace(start, stop, count)
        else:
            values = np.array([float(x) for x in text.split(",")])
    except ValueError:
        raise InputError(f"--{name}: cannot read {text!r}; give {allowed}") from None
    if values.size == 0 or not np.all(np.isfinite(values)):
        raise InputError(f"--{name}: {text!r} holds a non-finite value; give {allowed}")
    return values


def sweep(
    mu,
    r1=R1_DEFAULT,
    models=MODELS,
    alpha_deg: float = 30.0,
    params=None,
    hgt_K=None,
    hgt_delta=None,
    progress=None,
) -> dict[str, np.ndarray]:
    """Every combination of ``mu``, ``r1`` and model, as columns of equal length.

    Parameters
    ----------
    mu, r1 : array_like
        Values to combine (outer product), each 1-D.
    models : sequence of str
        Any of ``'nsd', 'no-nsd', 'hgt'``.
    alpha_deg : float
        Half-angle for the Beverloo coefficients [deg].
    progress : callable, optional
        Called with the number of cases finished after each chunk.

    Returns
    -------
    dict
        Column name -> array, in the order of :data:`COLUMNS`; one row per case,
        models outermost, then r1, then mu.
    """
    mu = np.atleast_1d(_validate.as_finite("mu", mu)).ravel()
    r1 = np.atleast_1d(_validate.as_finite("r1", r1)).ravel()
    for m in models:
        _validate.choice("model", m, MODELS)
    beverloo_coefficient(1.0, alpha_deg)  # validates the angle before the work
    R1, MU = (a.ravel() for a in np.meshgrid(r1, mu, indexing="ij"))
    cols: dict[str, list] = {c: [] for c in COLUMNS}
    for model in models:
        extra = {"hgt_K": hgt_K, "hgt_delta": hgt_delta} if model == "hgt" else {}
        for start in range(0, MU.size, CHUNK):
            block = slice(start, start + CHUNK)
            ends = end_values(MU[block], model, r1=R1[block], params=params, **extra)
            n = MU[block].size
            cols["model"].append(np.full(n, model))
            cols["mu"].append(MU[block])
            cols["r1"].append(R1[block])
            cols["alpha_deg"].append(np.full(n, float(alpha_deg)))
            for k in ("V_hat", "K_top", "K_bottom", "f_top", "f_bottom"):
                cols[k].append(np.broadcast_to(ends[k], (n,)))
            V = np.atleast_1d(ends["V_hat"])
            cols["C_small_angle"].append(beverloo_coefficient(V, alpha_deg, "small-angle"))
            cols["C_exact"].append(beverloo_coefficient(V, alpha_deg, "exact"))
            if progress is not None:
                progress(n)
    return {k: np.concatenate([np.atleast_1d(x) for x in v]) for k, v in cols.items()}


def _rows(columns: dict):
    lists = [np.asarray(columns[c]).tolist() for c in COLUMNS]
    return zip(*lists, strict=True)


def to_csv(columns: dict) -> str:
    """CSV text with a header; floats written in shortest round-trip form."""
    lines = [",".join(COLUMNS)]
    lines += [row[0] + "," + ",".join(map(repr, row[1:])) for row in _rows(columns)]
    return "\n".join(lines) + "\n"


def to_json(columns: dict, inputs: dict) -> str:
    rows = [dict(zip(COLUMNS, row, strict=True)) for row in _rows(columns)]
    return (
        json.dumps({"inputs": inputs, "columns": list(COLUMNS), "rows": rows}, allow_nan=False)
        + "\n"
    )


def write(columns: dict, path, inputs: dict) -> None:
    """Write a sweep to ``.csv`` or ``.json`` (by suffix), atomically."""
    path = str(path)
    if path.endswith(".csv"):
        text = to_csv(columns)
    elif path.endswith(".json"):
        text = to_json(columns, inputs)
    else:
        raise InputError(f"--out must end in .csv or .json; got {path!r}")
    write_text_atomic(path, text)


def progress_bar(total: int, file=None, delay: float = 1.0):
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
        unit="case",
        unit_scale=True,
        delay=delay,
        file=file,
        disable=not isatty(),
        leave=False,
        ncols=size.columns,
        nrows=size.lines,
    )
    return bar.update, bar.close
