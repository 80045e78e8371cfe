import os

import numpy as np
import pytest

os.environ.setdefault("MPLBACKEND", "Agg")


@pytest.fixture(autouse=True)
def _raise_on_float_errors():
    """Every test runs with numpy floating-point errors raised, to catch silent NaNs."""
    old = np.seterr(all="raise")
    yield
    np.seterr(**old)
