"""The figures of Sun & Sundaresan (2012), and their wedge counterparts.

Built from :mod:`hopperflow.plotting`'s building blocks; every function returns a
matplotlib Figure.
"""

from __future__ import annotations

from collections.abc import Mapping

from matplotlib import rc_context
from matplotlib.figure import Figure

from ..plotting import FIGURE_WIDTH, STYLE, label_panel, plot_profile, plot_profiles, shared_legend
from ..radial import RadialSolution


def figure2(solutions: Mapping[str, RadialSolution]) -> Figure:
    """Paper's Fig. 2 (mu = 0.3): (a) K, (b) A_rr, (c) f with the DEM range, (d) sigma_rr.

    For a wedge the out-of-plane ratio ``Kz = sigma_zz/sigma_rr`` is added as panel (e):
    the microstructural model predicts it, classical theories cannot.
    """
    quantities = ["K", "A_rr", "f", "sigma_rr"]
    if not all(s.geometry.axisymmetric for s in solutions.values()):
        quantities.append("Kz")
    return plot_profiles(solutions, quantities)


def figure3(by_mu: Mapping[float, Mapping[str, RadialSolution]], mus=(0.1, 1.0)) -> Figure:
    """Paper's Fig. 3: K at two mu (a, b), sigma_rr at the same mu (c, d)."""
    lo, hi = mus
    with rc_context(STYLE):
        fig = Figure(figsize=(FIGURE_WIDTH, 4.0), layout="constrained")
        axes = fig.subplots(2, 2, sharey=True).ravel()
        for ax, (mu, q), letter in zip(
            axes, [(lo, "K"), (hi, "K"), (lo, "sigma_rr"), (hi, "sigma_rr")], "abcd", strict=True
        ):
            for sol in by_mu[mu].values():
                plot_profile(ax, sol, q)
            label_panel(ax, letter, rf"$\mu = {mu:g}$")
        for ax in axes[1::2]:
            ax.set_ylabel("")
        shared_legend(fig, axes)
    return fig
