"""Reproductions of published work, apart from the physics they check.

- :mod:`~hopperflow.validation.sun_sundaresan_2012`: the published values of the radial
  hopper paper, the r1 inference, the qualitative findings;
- :mod:`~hopperflow.validation.figures`: its Figures 2 and 3 (and their wedge forms);
- :mod:`~hopperflow.validation.report`: the Markdown / HTML reproduction report.
"""
