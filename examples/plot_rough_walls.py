"""
Wall friction for the microstructural model
===========================================

:mod:`hopperflow.stress_field.rough_wall` gives the model Coulomb wall friction: the
fixed-point fabric under shear, the quasi-static stress field across the hopper, and
two estimates of the flow rate (a perturbation about the field, and the paper's slice
balance with the wall shear). Their spread is part of the answer. The command-line
twins are ``hopperflow rough`` and ``hopperflow rough-chart``.
"""

import numpy as np

from hopperflow import plotting
from hopperflow.geometry import Cone
from hopperflow.radial import flow_rate
from hopperflow.stress_field import rough_wall

mu, alpha, r1 = 0.3, 30.0, 10.0
cone = Cone(alpha)
cap = rough_wall.wall_friction_cap(mu, "nsd")
print(f"the largest wall friction a slipping wall carries: tan(phi_w) = {cap:.3f}")

tan_phi_w = np.linspace(0.0, 0.3, 4)
curves, smooth = {}, {}
for model in ("nsd", "no-nsd"):
    smooth[model] = float(cone.beverloo_coefficient(flow_rate(mu, model, r1=r1), "exact"))
    a, b = [], []
    for t in tan_phi_w:
        fld = rough_wall.field(mu, alpha, t, model)
        a.append(cone.beverloo_coefficient(rough_wall.perturbation_rate(fld, r1)[0], "exact"))
        b.append(cone.beverloo_coefficient(rough_wall.slice_rate(fld, r1), "exact"))
    curves[f"{model} perturbation"] = np.array(a)
    curves[f"{model} slice"] = np.array(b)
    print(model, "C (a):", np.round(a, 3), " C (b):", np.round(b, 3))

fig = plotting.rough_wall_figure(tan_phi_w, curves, smooth, cone.measured_beverloo_C)
fields = [rough_wall.field(mu, a, 0.5 * cap, "nsd") for a in (15.0, 30.0, 45.0)]
fig_field = plotting.rough_field_figure(fields)
