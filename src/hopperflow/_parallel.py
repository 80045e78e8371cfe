"""Which MPI rank this process is, without importing MPI: read from the launcher.

Under ``mpiexec -n N`` every rank runs the same command; only rank 0 speaks (results,
warnings, errors), so that a message is printed once, not once per rank.
"""

from __future__ import annotations

import os

_RANK_VARIABLES = ("PMI_RANK", "PMIX_RANK", "OMPI_COMM_WORLD_RANK")
_SIZE_VARIABLES = ("PMI_SIZE", "PMIX_SIZE", "OMPI_COMM_WORLD_SIZE")


def world_rank() -> int:
    """This process's MPI rank, from the launcher's environment (0 outside ``mpiexec``)."""
    for var in _RANK_VARIABLES:
        if os.environ.get(var, "").isdigit():
            return int(os.environ[var])
    return 0


def world_size() -> int:
    """How many ranks ``mpiexec`` started, from its environment (1 outside it)."""
    for var in _SIZE_VARIABLES:
        if os.environ.get(var, "").isdigit():
            return int(os.environ[var])
    return 1


def is_root() -> bool:
    """True outside ``mpiexec`` and on its rank 0."""
    return world_rank() == 0
