"""Reference DEM runs shipped with hopperflow (package data; see hopperflow.dem.reference).

Each sub-directory is one run directory of ``hopperflow dem run`` (``result.json``,
``timeseries.csv``, ``profiles.csv``, ``fields.csv`` rounded and decimated for size);
``index.json`` gives the campaigns and the commands that made them.
"""
