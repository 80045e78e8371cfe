"""BibTeX for the papers behind each model, correlation and parameter set.

``hopperflow --cite COMMAND ...`` prints the entries a run of that command would use;
:func:`bibtex` gives them from Python.
"""

from __future__ import annotations

from collections.abc import Iterable

from .errors import InputError

#: BibTeX entries by key.
ENTRIES: dict[str, str] = {
    "hopperflow": """@software{hopperflow,
  title = {hopperflow: hopper discharge from a microstructural constitutive model},
  author = {{hopperflow developers}},
  version = {0.1.0},
  year = {2026}
}""",
    "sun_sundaresan_2011": """@article{sun_sundaresan_2011,
  author = {Sun, Jin and Sundaresan, Sankaran},
  title = {A constitutive model with microstructure evolution for flow of
           rate-independent granular materials},
  journal = {Journal of Fluid Mechanics},
  volume = {682},
  pages = {590--616},
  year = {2011},
  doi = {10.1017/jfm.2011.251}
}""",
    "sun_sundaresan_2012": """@article{sun_sundaresan_2012,
  author = {Sun, Jin and Sundaresan, Sankaran},
  title = {Radial hopper flow prediction using a constitutive model with
           microstructure evolution},
  journal = {Powder Technology},
  volume = {242},
  pages = {81--85},
  year = {2013},
  eprint = {1207.1751},
  archivePrefix = {arXiv}
}""",
    "savage_1965": """@article{savage_1965,
  author = {Savage, S. B.},
  title = {The mass flow of granular materials derived from coupled velocity-stress fields},
  journal = {British Journal of Applied Physics},
  volume = {16},
  number = {12},
  pages = {1885--1888},
  year = {1965},
  doi = {10.1088/0508-3443/16/12/311}
}""",
    "davidson_nedderman_1973": """@article{davidson_nedderman_1973,
  author = {Davidson, J. F. and Nedderman, R. M.},
  title = {The hour-glass theory of hopper flow},
  journal = {Transactions of the Institution of Chemical Engineers},
  volume = {51},
  pages = {29--35},
  year = {1973}
}""",
    "nedderman_1992": """@book{nedderman_1992,
  author = {Nedderman, R. M.},
  title = {Statics and Kinematics of Granular Materials},
  publisher = {Cambridge University Press},
  year = {1992},
  doi = {10.1017/CBO9780511600043}
}""",
    "brennen_pearce_1978": """@article{brennen_pearce_1978,
  author = {Brennen, C. and Pearce, J. C.},
  title = {Granular material flow in two-dimensional hoppers},
  journal = {Journal of Applied Mechanics},
  volume = {45},
  number = {1},
  pages = {43--50},
  year = {1978},
  doi = {10.1115/1.3424271}
}""",
    "jenike_1961": """@techreport{jenike_1961,
  author = {Jenike, A. W.},
  title = {Gravity Flow of Bulk Solids},
  institution = {Utah Engineering Experiment Station, University of Utah},
  type = {Bulletin},
  number = {108},
  year = {1961}
}""",
    "jenike_1964": """@techreport{jenike_1964,
  author = {Jenike, A. W.},
  title = {Storage and Flow of Solids},
  institution = {Utah Engineering Experiment Station, University of Utah},
  type = {Bulletin},
  number = {123},
  year = {1964}
}""",
    "jop_2006": """@article{jop_2006,
  author = {Jop, Pierre and Forterre, Yo{\"e}l and Pouliquen, Olivier},
  title = {A constitutive law for dense granular flows},
  journal = {Nature},
  volume = {441},
  pages = {727--730},
  year = {2006},
  doi = {10.1038/nature04801}
}""",
    "rose_tanaka_1956": """@article{rose_tanaka_1956,
  author = {Rose, H. E. and Tanaka, T.},
  title = {Rate of discharge of granular materials from bins and hoppers},
  journal = {The Engineer},
  volume = {202},
  pages = {465--469},
  year = {1956}
}""",
    "brown_richards_1970": """@book{brown_richards_1970,
  author = {Brown, R. L. and Richards, J. C.},
  title = {Principles of Powder Mechanics},
  publisher = {Pergamon},
  address = {Oxford},
  year = {1970}
}""",
    "beverloo_1961": """@article{beverloo_1961,
  author = {Beverloo, W. A. and Leniger, H. A. and van de Velde, J.},
  title = {The flow of granular solids through orifices},
  journal = {Chemical Engineering Science},
  volume = {15},
  number = {3--4},
  pages = {260--269},
  year = {1961},
  doi = {10.1016/0009-2509(61)85030-6}
}""",
    "lammps_2022": """@article{lammps_2022,
  author = {Thompson, Aidan P. and Aktulga, H. Metin and Berger, Richard and
            Bolintineanu, Dan S. and Brown, W. Michael and Crozier, Paul S. and
            in 't Veld, Pieter J. and Kohlmeyer, Axel and Moore, Stan G. and
            Nguyen, Trung Dac and Shan, Ray and Stevens, Mark J. and Tranchida, Julien and
            Trott, Christian and Plimpton, Steven J.},
  title = {{LAMMPS} - a flexible simulation tool for particle-based materials modeling at
           the atomic, meso, and continuum scales},
  journal = {Computer Physics Communications},
  volume = {271},
  pages = {108171},
  year = {2022},
  doi = {10.1016/j.cpc.2021.108171}
}""",
    "johnson_1985": """@book{johnson_1985,
  author = {Johnson, K. L.},
  title = {Contact Mechanics},
  publisher = {Cambridge University Press},
  year = {1985},
  doi = {10.1017/CBO9781139171731}
}""",
    "staron_2012": """@article{staron_2012,
  author = {Staron, L. and Lagr{\\'e}e, P.-Y. and Popinet, S.},
  title = {The granular silo as a continuum plastic flow: the hour-glass vs the clepsydra},
  journal = {Physics of Fluids},
  volume = {24},
  pages = {103301},
  year = {2012},
  doi = {10.1063/1.4757390}
}""",
    "barker_2015": """@article{barker_2015,
  author = {Barker, T. and Schaeffer, D. G. and Boh{\\'o}rquez, P. and Gray, J. M. N. T.},
  title = {Well-posed and ill-posed behaviour of the $\\mu(I)$-rheology for granular flow},
  journal = {Journal of Fluid Mechanics},
  volume = {779},
  pages = {794--818},
  year = {2015},
  doi = {10.1017/jfm.2015.412}
}""",
    "dolfinx_2023": """@misc{dolfinx_2023,
  author = {Baratta, I. A. and Dean, J. P. and Dokken, J. S. and Habera, M. and Hale, J. S.
            and Richardson, C. N. and Rognes, M. E. and Scroggs, M. W. and Sime, N. and
            Wells, G. N.},
  title = {{DOLFINx}: the next generation {FEniCS} problem solving environment},
  year = {2023},
  doi = {10.5281/zenodo.10447666}
}""",
    "potapov_campbell_1996": """@article{potapov_campbell_1996,
  author = {Potapov, A. V. and Campbell, C. S.},
  title = {Computer simulation of hopper flow},
  journal = {Physics of Fluids},
  volume = {8},
  number = {11},
  pages = {2884--2894},
  year = {1996},
  doi = {10.1063/1.869069}
}""",
    "widom_1966": """@article{widom_1966,
  author = {Widom, B.},
  title = {Random sequential addition of hard spheres to a volume},
  journal = {The Journal of Chemical Physics},
  volume = {44},
  number = {10},
  pages = {3888--3894},
  year = {1966},
  doi = {10.1063/1.1726548}
}""",
}


def bibtex(keys: Iterable[str]) -> str:
    """The BibTeX entries for ``keys`` (hopperflow itself first), each once, in order."""
    seen = ["hopperflow"]
    for key in keys:
        if key not in ENTRIES:
            raise InputError(f"unknown reference {key!r}; known: " + ", ".join(ENTRIES))
        if key not in seen:
            seen.append(key)
    return "\n\n".join(ENTRIES[k] for k in seen) + "\n"
