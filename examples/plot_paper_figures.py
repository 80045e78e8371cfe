"""
The paper's Figures 2 and 3
===========================

:mod:`hopperflow.validation.figures` redraws Sun & Sundaresan's Figure 2 (``mu = 0.3``:
``K``, ``A_rr``, ``f`` with the DEM range of Potapov & Campbell, and the radial stress
against height) and Figure 3 (``K`` and the radial stress at ``mu = 0.1`` and ``1.0``)
from the solutions themselves. ``hopperflow figures --out figs`` writes the same
figures; ``hopperflow reproduce`` adds the published-versus-computed table.
"""

import hopperflow as hf
from hopperflow.validation import figures

by_mu = {mu: {model: hf.solve(mu, model) for model in hf.MODELS} for mu in (0.1, 0.3, 1.0)}
fig2 = figures.figure2(by_mu[0.3])
fig3 = figures.figure3(by_mu)
