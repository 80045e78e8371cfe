"""Silo drains shipped with hopperflow (package data; see hopperflow.dem.drain).

Each sub-directory is one run directory of ``hopperflow dem run --protocol drain`` on a
silo (a bin above the hopper), drained to the end: ``result.json`` (with its ``drain``
block: the fill, the time to empty, the rate against the fill, the bin wall's
pressure), ``timeseries.csv`` (the discharged mass and the surface height every recycle
interval), ``profiles.csv`` and ``fields.csv``. ``index.json`` gives the commands that
made them and their wall time. Every command that reads a run directory takes
``reference:NAME`` for them too.
"""
