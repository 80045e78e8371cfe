"""The documentation's code: every ``>>>`` example on a docs page runs and prints what the
page says it prints (the pages' Python blocks, run in order as one session per page), and
every ``$ hopperflow ...`` line of a console block that shows its output prints that
output (run in-process)."""

import contextlib
import doctest
import io
import re
import shlex
from pathlib import Path

import matplotlib
import pytest

DOCS = Path(__file__).resolve().parent.parent / "docs"
SKIP = ("_build", "api/generated", "auto_examples", "_templates")
FENCE = re.compile(r"^(`{3,}|~{3,})(python|pycon|console)\s*$(.*?)^\1\s*$", re.M | re.S)
FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE


def pages():
    for page in sorted(DOCS.rglob("*.md")):
        rel = page.relative_to(DOCS).as_posix()
        if not rel.startswith(SKIP) and examples(page.read_text(encoding="utf-8")):
            yield rel


def examples(text: str) -> str:
    """The pages' examples as one doctest: Python blocks holding ``>>>`` as they are,
    console blocks as calls of the command for each command shown with its output."""
    blocks = []
    for match in FENCE.finditer(text):
        kind, body = match.group(2), match.group(3)
        if kind == "console":
            body = console_as_doctest(body)
        if ">>>" in body:
            blocks.append(body.strip("\n") + "\n")
    return "\n\n".join(blocks)


def console_as_doctest(body: str) -> str:
    """``$ hopperflow ARGS`` followed by output lines -> ``>>> _cli([ARGS])`` + output."""
    out, command, shown = [], None, []

    def flush():
        if command is not None and shown:
            out.append(f">>> _cli({shlex.split(command)[1:]!r})")
            out.extend(line if line.strip() else "<BLANKLINE>" for line in shown)

    for line in body.splitlines():
        if line.startswith("$ "):
            flush()
            command, shown = (line[2:] if line.startswith("$ hopperflow ") else None), []
        elif command is not None:
            shown.append(line)
    flush()
    return "\n".join(out)


def _cli(argv):
    from hopperflow.cli import main

    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        code = main(argv)
    print(buffer.getvalue(), end="")
    assert code == 0, f"hopperflow {' '.join(argv)} exited {code}"


@pytest.mark.parametrize(
    "page, tried",
    [
        ("```python\n>>> 1 + 1\n3\n```\n", 1),
        ("```console\n$ hopperflow fit --C 1.4\nmu = 0.5\n$ ls\nx\n```\n", 1),
    ],
)
def test_blocks_are_found_and_a_wrong_output_fails(page, tried):
    test = doctest.DocTestParser().get_doctest(examples(page), {"_cli": _cli}, "p", "p", 0)
    runner = doctest.DocTestRunner(optionflags=FLAGS)
    runner.run(test, out=lambda _: None)
    assert runner.summarize(verbose=False) == (tried, tried)


def test_a_console_command_without_output_is_not_run():
    assert examples("```console\n$ hopperflow dem run --mu 0.3\n$ hopperflow figures\n```") == ""


@pytest.mark.parametrize("page", list(pages()))
def test_docs_page_examples(page, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # pages that write files write them here
    matplotlib.use("Agg")
    text = examples((DOCS / page).read_text(encoding="utf-8"))
    test = doctest.DocTestParser().get_doctest(text, {"_cli": _cli}, page, str(DOCS / page), 0)
    runner = doctest.DocTestRunner(optionflags=FLAGS)
    report = []
    runner.run(test, out=report.append)
    failed, tried = runner.summarize(verbose=False)
    assert tried > 0
    assert failed == 0, "".join(report)
