"""``hopperflow dem campaign|fields|reference``: many runs, field maps, the reference set."""

from __future__ import annotations


def add_parsers(dsub) -> None:
    return None
