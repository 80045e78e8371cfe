"""
Designing a mass-flow hopper with Jenike's method
=================================================

:mod:`hopperflow.stress_field.jenike` integrates Jenike's radial stress field instead
of reading charts: the steepest cone wall that still gives mass flow (both the exact
limit of the field and the widely used closed form), the flow factor, and from a
material's flow function the smallest outlet that does not arch. Rhodes' worked example:
``delta = 30``, ``phi_w = 19`` degrees, a 27.5-degree cone. ``hopperflow jenike`` and
``hopperflow jenike-chart`` are the command-line twins.
"""

import numpy as np

from hopperflow import plotting
from hopperflow.stress_field import jenike

limit = jenike.mass_flow_limit(30, 19)
print(f"mass-flow limit: exact {limit.exact_deg:.2f} deg, closed form {limit.closed_form_deg:.2f}")

fld = jenike.field(30, 19, 27.5)
ff = jenike.flow_factor(fld)
print(f"flow factor ff = {ff:.3f}")

# a flow function: unconfined yield strength sigma_c against consolidation sigma_1 [Pa]
material = jenike.FlowFunction(sigma1=(1000.0, 3000.0, 6000.0), sigma_c=(700.0, 1500.0, 2600.0))
outlet = jenike.critical_outlet(material, ff, density=1500.0, H=jenike.H_cone(27.5))
print(f"critical stress {outlet.critical_stress:.0f} Pa, smallest outlet {outlet.B_min:.3f} m")

# the design chart: the cone's mass-flow limit against the wall friction angle
phi_w = np.linspace(0.0, 0.95 * 30.0, 12)
limits = {delta: jenike.mass_flow_limits(delta, phi_w) for delta in (30.0, 40.0, 50.0)}
fig = plotting.mass_flow_limit_figure(phi_w, limits)
