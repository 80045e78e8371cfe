"""
Radial profiles of the three smooth-wall models
===============================================

:func:`hopperflow.solve` gives the radial solution of one model: the flow-rate
eigenvalue ``V_hat`` and the profiles of the fabric ``A_rr``, the stress ratio ``K``,
the bulk friction and the radial stress, outlet (``r = 1``) first. Here the NSD model,
the model without NSD and the hour-glass theory in the paper's 30-degree cone at
``mu = 0.3`` (the command-line twin is ``hopperflow solve --mu 0.3``).
"""

import hopperflow as hf
from hopperflow import plotting

solutions = {model: hf.solve(0.3, model) for model in hf.MODELS}
for model, sol in solutions.items():
    print(f"{model:7s} V_hat = {sol.V_hat:.4f}  K: {sol.K_top:.4f} -> {sol.K_bottom:.4f}")

fig = plotting.plot_profiles(solutions, quantities=("K", "f", "A_rr", "sigma_rr"))
