"""Functions stay short: at most 60 lines (from ``def`` to the last line, docstring
included) in the modules that the one-way layering moved code between: the signal and
termination module, the command line's DEM commands and the DEM and continuum result,
run-directory, reference, validation, simulation and checkpoint modules. Parsed from the
source; a function that was longer before and was not touched is listed and may not grow.
"""

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "hopperflow"
MAX_LINES = 60
MODULES = (
    "_signals.py",
    "__main__.py",
    "campaign/__init__.py",
    "campaign/_core.py",
    "campaign/_dask.py",
    "campaign/_progress.py",
    "cli/continuum_campaign.py",
    "cli/__init__.py",
    "cli/dem.py",
    "cli/dem_more.py",
    "cli/dem_shear_campaign.py",
    "cli/empty.py",
    "empty.py",
    "radial/surcharge.py",
    "silo.py",
    "stress_field/janssen.py",
    "continuum/_meshing.py",
    "continuum/campaign.py",
    "continuum/radial_fabric.py",
    "continuum/result.py",
    "continuum/run.py",
    "continuum/solver.py",
    "continuum/validate.py",
    "dem/_engine.py",
    "dem/campaign.py",
    "dem/checkpoint_state.py",
    "dem/reference.py",
    "dem/result.py",
    "dem/rundir.py",
    "dem/shear_campaign.py",
    "dem/simulation.py",
    "dem/validate.py",
)
#: Longer than MAX_LINES before the layering, and untouched by it: their length now (none
#: left: dem/result.py's analyse was split when the recycling runs' clog came).
KNOWN: dict[str, int] = {}


def _functions(tree, prefix=""):
    """``(qualified name, lines)`` of every function and method, nested ones too."""
    for node in ast.iter_child_nodes(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            name = prefix + node.name
            yield name, node.end_lineno - node.lineno + 1
            yield from _functions(node, name + ".")
        elif isinstance(node, ast.ClassDef):
            yield from _functions(node, prefix + node.name + ".")
        else:
            yield from _functions(node, prefix)


@pytest.mark.parametrize("module", MODULES)
def test_functions_are_at_most_60_lines(module):
    path = SRC / module
    if not path.is_file():
        pytest.skip(f"{module} is gone")
    tree = ast.parse(path.read_text(encoding="utf-8"))
    long = {
        f"{module}:{name}": n
        for name, n in _functions(tree)
        if n > KNOWN.get(f"{module}:{name}", MAX_LINES)
    }
    assert not long, f"functions over {MAX_LINES} lines (or longer than before): {long}"


def test_the_length_counts_the_docstring_and_nested_functions():
    tree = ast.parse("class A:\n    def f(self):\n        '''doc'''\n        def g():\n"
                     "            pass\n        return g\n")  # fmt: skip
    assert dict(_functions(tree)) == {"A.f": 5, "A.f.g": 2}
