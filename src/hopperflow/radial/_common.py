"""Helpers shared by the radial models (internal): the top radius and a stable expm1."""

from __future__ import annotations

import math

import numpy as np

from .. import _validate
from .._names import Label
from ..errors import InputError

#: Default top-surface radius ``r1 / r0``. Sun & Sundaresan (2012) do not state it; it is
#: inferred from their mu = 0.3 flow rates (see
#: :func:`hopperflow.validation.sun_sundaresan_2012.infer_r1`): V_hat = 1.550 without NSD
#: alone gives r1 = 10.09, V_hat = 1.867 with NSD alone gives r1 = 9.96; both are met
#: within their printed precision (+-0.002) for r1 in [9.85, 10.06], and 10 is the round
#: value inside.
R1_DEFAULT = 10.0

#: Largest top radius accepted; the solvers are checked up to here.
R1_MAX = 1e6

_R1 = Label("r1")


def check_r1(r1):
    """``r1`` as a float (one valid float: the fast path) or an array; refuse r1 <= 1."""
    if type(r1) is float and 1 < r1 <= R1_MAX:
        return r1
    arr = _validate.as_finite(_R1, r1)
    if (arr <= 1).any() or (arr > R1_MAX).any():
        raise InputError(f"{_R1} must lie in (1, {R1_MAX:g}]; got {_validate._show(r1)}")
    return arr


def expm1_ratio(a, x):
    """``expm1(a x) / a``, continuous through ``a = 0`` where it equals ``x``."""
    if isinstance(a, float) and isinstance(x, float):  # one case: skip the array machinery
        if a == 0:
            return x
        try:
            return math.expm1(a * x) / a
        except OverflowError:  # as numpy would: inf, which the callers refuse to return
            return math.inf
    a = np.asarray(a, dtype=float)
    x = np.asarray(x, dtype=float)
    safe = np.where(a == 0, 1.0, a)
    return np.where(a == 0, x, np.expm1(a * x) / safe)
