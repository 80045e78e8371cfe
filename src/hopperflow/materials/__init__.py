"""Named, cited parameter sets of the constitutive models hopperflow implements.

- :mod:`~hopperflow.materials.sun_sundaresan`: the microstructural model's constants,
  DEM fits against the particle friction coefficient (Sun & Sundaresan 2011).
"""
