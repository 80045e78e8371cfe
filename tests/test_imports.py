"""The package's module-level imports form no cycle.

Parsed from the source (nothing is imported): every ``import`` and ``from ... import`` at
module level (inside ``if``/``try`` blocks too, not inside functions or classes) of every
module under ``src/hopperflow`` gives an edge to the hopperflow module it names
(``from . import x`` names the submodule ``x`` where there is one, else the package).
A cycle means some module runs while another it needs is half-initialised.
"""

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = "hopperflow"


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted((SRC / PACKAGE).rglob("*.py")):
        parts = list(path.relative_to(SRC).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _top_level(body):
    """The statements that run when the module is imported (not function or class bodies)."""
    for node in body:
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
        elif isinstance(node, (ast.If, ast.Try, ast.With)):
            for field in ("body", "orelse", "finalbody"):
                yield from _top_level(getattr(node, field, []))
            for handler in getattr(node, "handlers", []):
                yield from _top_level(handler.body)


def _edges(name: str, path: Path, modules) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = set()
    for node in _top_level(tree.body):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        else:
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                source = ".".join([*base, *([node.module] if node.module else [])])
            else:
                source = node.module or ""
            targets = [
                f"{source}.{a.name}" if f"{source}.{a.name}" in modules else source
                for a in node.names
            ]
        out |= {t for t in targets if t in modules and t != name}
    return out


def _graph():
    modules = _modules()
    return {name: _edges(name, path, modules) for name, path in modules.items()}


def _cycle(graph):
    """One cycle as a list of modules, or None (depth-first search, three colours)."""
    state, stack = {}, []

    def visit(node):
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return [*stack[stack.index(nxt) :], nxt]
            if nxt not in state:
                found = visit(nxt)
                if found:
                    return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


def test_the_package_imports_form_no_cycle():
    cycle = _cycle(_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_the_cycle_finder_finds_a_cycle():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set(), "c": {"a", "b"}}) is None


@pytest.mark.parametrize(
    "text, edge",
    [
        ("from . import _validate", "hopperflow._validate"),
        ("from .errors import InputError", "hopperflow.errors"),
        ("import hopperflow.geometry", "hopperflow.geometry"),
        ("if True:\n    from .geometry import Cone", "hopperflow.geometry"),
    ],
)
def test_edges_are_read_from_module_level_imports(tmp_path, text, edge):
    path = tmp_path / "m.py"
    path.write_text(text + "\ndef f():\n    from . import compare\n")
    modules = _modules()
    got = _edges("hopperflow.m", path, modules)
    assert got == {edge}


def test_a_radial_command_with_a_case_file_does_not_import_scipy(tmp_path):
    """``hopperflow solve`` starts in a fraction of a second: scipy and matplotlib are
    imported only by the commands (and case-file tables) that need them."""
    import subprocess
    import sys

    case = tmp_path / "case.toml"
    case.write_text("[hopper]\nr1_over_r0 = 10.0\n[material]\nparticle_friction = 0.3\n")
    code = (
        "import sys; from hopperflow.cli import main; "
        f"main(['solve', '--case', {str(case)!r}, '--json']); "
        "print(sorted({m.split('.')[0] for m in sys.modules} & {'scipy', 'matplotlib'}))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True)  # fmt: skip
    assert done.stdout.strip().splitlines()[-1] == "[]", done.stdout[-200:]
