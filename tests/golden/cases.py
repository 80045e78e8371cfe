"""The command lines of the golden set: every subcommand, JSON output.

Recorded once by ``python tests/golden/record.py`` on the code before the domain-object
refactor; ``tests/test_golden.py`` reruns them and requires every number to be the same
to rounding. A case is a list of command lines run in turn (``{tmp}`` is a fresh
directory); its output is the JSON that the last prints, or the file ``read`` names.
``extra`` names the optional extra a case needs (it is skipped without it).
"""

# fmt: off
MU = ["--mu", "0.3"]
CONE_HOPPER = ["--alpha", "30", "--outlet-diameter", "0.1"]
WEDGE_HOPPER = [
    "--geometry", "wedge", "--alpha", "30", "--outlet-width", "0.1", "--slot-length", "1",
]
DEM_CONE = [
    "dem", "run", "--mu", "0.3", "--alpha", "30", "--outlet-diameter", "0.032",
    "--particle-diameter", "0.004", "--particles", "800", "--time", "0.1",
]
DEM_WEDGE = [
    "dem", "run", "--mu", "0.3", "--alpha", "30", "--outlet-width", "0.024",
    "--particle-diameter", "0.004", "--particles", "700", "--time", "0.1",
    "--geometry", "wedge",
]
CONT_CONE = [
    "continuum", "--alpha", "30", "--outlet-diameter", "0.02", "--fill-height", "0.05",
    "--particle-diameter", "0.001", "--mesh-size", "0.00083",
]
CONT_WEDGE = [
    "continuum", "--geometry", "wedge", "--alpha", "30", "--outlet-width", "0.02",
    "--fill-height", "0.05", "--particle-diameter", "0.001", "--mesh-size", "0.00083",
]

CASES = {
    # solve
    "solve-default": [["solve", *MU, "--json"]],
    "solve-wedge": [["solve", *MU, "--geometry", "wedge", "--json"]],
    "solve-hgt-delta": [["solve", "--mu", "0.1", "--model", "hgt", "--hgt-delta", "30", "--json"]],
    "solve-r1-phi": [["solve", "--mu", "1.0", "--r1", "5", "--solids-fraction", "0.55", "--json"]],
    "solve-hgt-k-wedge": [
        ["solve", *MU, "--model", "hgt", "--hgt-k", "2.5", "--geometry", "wedge", "--json"]
    ],
    # discharge
    "discharge-cone": [["discharge", *MU, *CONE_HOPPER, "--particle-density", "2500", "--json"]],
    "discharge-wedge": [["discharge", *MU, *WEDGE_HOPPER, "--particle-density", "2500", "--json"]],
    "discharge-annulus": [
        [
            "discharge",
            "--mu",
            "0.5",
            *CONE_HOPPER,
            "--particle-density",
            "1500",
            "--particle-diameter",
            "0.004",
            "--beverloo-k",
            "1.4",
            "--beverloo-c",
            "0.6",
            "--model",
            "nsd",
            "--json",
        ]
    ],
    # reproduce
    "reproduce": [["reproduce", "--json"]],
    # sweep
    "sweep-json": [
        ["sweep", "--mu", "0:1:5", "--r1", "5,10", "--out", "{tmp}/s.json"],
    ],
    "sweep-wedge": [
        [
            "sweep",
            "--mu",
            "0.1,0.3",
            "--geometry",
            "wedge",
            "--model",
            "nsd",
            "--alpha",
            "20",
            "--out",
            "{tmp}/s.json",
        ],
    ],
    # fit
    "fit-C": [["fit", "--C", "1.4", "--json"]],
    "fit-W": [
        [
            "fit",
            "--W",
            "20",
            "--particle-density",
            "2500",
            "--outlet-diameter",
            "0.1",
            "--model",
            "no-nsd",
            "--json",
        ],
    ],
    "fit-r1": [["fit", "--C", "1.2", "--for", "r1", "--mu", "0.3", "--json"]],
    "fit-wedge": [
        ["fit", "--C", "2.6", "--geometry", "wedge", "--model", "nsd", "--form", "exact", "--json"],
    ],
    # point
    "point-shear": [["point", "--flow", "simple-shear", *MU, "--strain", "5", "--json"]],
    "point-conical": [["point", "--flow", "conical-radial", *MU, "--no-nsd", "--json"]],
    "point-plane": [
        [
            "point",
            "--flow",
            "plane-radial",
            "--mu",
            "0.5",
            "--strain",
            "3",
            "--points",
            "11",
            "--json",
        ],
    ],
    # jenike
    "jenike-cone": [["jenike", "--delta", "30", "--phi-w", "19", "--alpha", "27.5", "--json"]],
    "jenike-limit": [["jenike", "--delta", "50", "--phi-w", "20", "--json"]],
    "jenike-wedge": [
        [
            "jenike",
            "--delta",
            "40",
            "--phi-w",
            "15",
            "--alpha",
            "20",
            "--geometry",
            "wedge",
            "--json",
        ],
    ],
    "jenike-ff": [
        [
            "jenike",
            "--delta",
            "50",
            "--phi-w",
            "20",
            "--alpha",
            "20",
            "--flow-function",
            "{tmp}/ff.toml",
            "--bulk-density",
            "1500",
            "--json",
        ],
    ],
    # compare
    "compare-cone": [
        [
            "compare",
            *MU,
            "--alpha",
            "30",
            "--outlet-diameter",
            "0.032",
            "--particle-diameter",
            "0.004",
            "--particle-density",
            "2500",
            "--json",
        ],
    ],
    "compare-wedge": [
        [
            "compare",
            *MU,
            "--alpha",
            "30",
            "--geometry",
            "wedge",
            "--outlet-width",
            "0.032",
            "--slot-length",
            "0.5",
            "--particle-diameter",
            "0.004",
            "--particle-density",
            "2500",
            "--json",
        ],
    ],
    "compare-all-options": [
        [
            "compare",
            "--mu",
            "0.5",
            "--alpha",
            "20",
            "--outlet-diameter",
            "0.05",
            "--particle-diameter",
            "0.002",
            "--particle-density",
            "1200",
            "--solids-fraction",
            "0.58",
            "--r1",
            "8",
            "--delta",
            "35",
            "--beta-d",
            "40",
            "--beverloo-k",
            "1.2",
            "--g",
            "9.81",
            "--wall-friction",
            "0.2",
            "--json",
        ],
    ],
    # rough
    "rough-cone": [["rough", *MU, "--alpha", "30", "--wall-friction", "0.3", "--json"]],
    "rough-wedge": [
        [
            "rough",
            *MU,
            "--alpha",
            "25",
            "--phi-w",
            "10",
            "--geometry",
            "wedge",
            "--model",
            "nsd",
            "--json",
        ],
    ],
    "rough-radial-gravity": [
        [
            "rough",
            "--mu",
            "0.5",
            "--alpha",
            "20",
            "--wall-friction",
            "0.1",
            "--gravity",
            "radial",
            "--r1",
            "6",
            "--json",
        ],
    ],
    "rough-sweep": [
        [
            "rough",
            *MU,
            "--alpha",
            "20,30",
            "--wall-friction",
            "0,0.2",
            "--model",
            "no-nsd",
            "--out",
            "{tmp}/r.json",
        ],
    ],
    # DEM (the dem extra; one rank is reproducible bit for bit)
    "dem-run-cone": [[*DEM_CONE, "--out", "{tmp}/run", "--json"]],
    "dem-run-wedge": [[*DEM_WEDGE, "--out", "{tmp}/run", "--json"]],
    "dem-compare": [
        [*DEM_CONE, "--out", "{tmp}/run", "--json"],
        ["dem", "compare", "{tmp}/run", "--json"],
    ],
    "compare-dem": [
        [*DEM_CONE, "--out", "{tmp}/run", "--json"],
        [
            "compare",
            *MU,
            "--alpha",
            "30",
            "--outlet-diameter",
            "0.032",
            "--particle-diameter",
            "0.004",
            "--particle-density",
            "2500",
            "--dem",
            "{tmp}/run",
            "--json",
        ],
    ],
    # continuum (the continuum extra, Python >= 3.12)
    "continuum-cone": [[*CONT_CONE, "--json"]],
    "continuum-wedge-coulomb": [
        [*CONT_WEDGE, "--wall", "coulomb", "--wall-friction", "0.2", "--json"]
    ],
    "continuum-cone-phi": [
        [*CONT_CONE, "--solids-fraction", "0.55", "--particle-density", "2000", "--json"]
    ],
    "compare-continuum": [
        [
            "compare",
            *MU,
            "--alpha",
            "30",
            "--outlet-diameter",
            "0.02",
            "--particle-diameter",
            "0.001",
            "--particle-density",
            "2500",
            "--r1",
            "4",
            "--continuum",
            "--json",
        ],
    ],
}

# fmt: on

#: Which cases need an optional extra.
EXTRA = {
    "dem-run-cone": "dem",
    "dem-run-wedge": "dem",
    "dem-compare": "dem",
    "compare-dem": "dem",
    "continuum-cone": "continuum",
    "continuum-wedge-coulomb": "continuum",
    "continuum-cone-phi": "continuum",
    "compare-continuum": "continuum",
}

#: The file a case's output is read from, where it writes one instead of printing.
READ = {"sweep-json": "s.json", "sweep-wedge": "s.json", "rough-sweep": "r.json"}

#: Files a case needs in ``{tmp}`` before it runs.
FILES = {"jenike-ff": {"ff.toml": "a = 0.4\nb = 120.0\n"}}
