"""
The material-point driver
=========================

:func:`hopperflow.point.simulate` integrates the full 3-D model — fabric ``A``,
coordination number ``Z`` and solids fraction — under a preset flow or any velocity
gradient. In simple shear the fabric settles at a steady state that is *not* the
``chi`` of the source (the spin turns it off the axes of ``S``); in the conical radial
flow of a hopper it relaxes to ``chi / sqrt(3)``, the fixed point of the radial
solution. The command-line twin is ``hopperflow point --flow simple-shear --mu 0.3``.
"""

import numpy as np

from hopperflow import plotting, point

shear = point.simulate("simple-shear", strain=20, mu=0.3)
fig = plotting.plot_point(shear)

radial = point.simulate("conical-radial", strain=5, mu=0.3)
A_rr = radial.A[-1][0, 0]
chi = point.steady_simple_shear(mu=0.3)["chi"]
print(f"conical radial flow: A_rr = {A_rr:.5f}, chi/sqrt(3) = {chi / np.sqrt(3):.5f}")
print(f"simple shear: mu_b = {shear.mu_b[-1]:.4f}, N1/p = {shear.N1[-1] / shear.p[-1]:.4f}")
