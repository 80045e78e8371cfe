"""Theta-resolved radial stress fields across a hopper, sharing one shooting machinery.

- :mod:`~hopperflow.stress_field.jenike`: Jenike's field of a Mohr-Coulomb material
  (mass-flow limits, wall stresses, flow factors, critical outlets).
"""
