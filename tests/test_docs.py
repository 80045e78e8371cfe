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
    """The pages' examples as one doctest, line for line with the page (so a failure
    names the page's line): Python blocks holding ``>>>`` as they are, console blocks as
    calls of the command for each command shown with its output, all else blank."""
    lines = [""] * (text.count("\n") + 1)
    for match in FENCE.finditer(text):
        kind, body = match.group(2), match.group(3)
        if ">>>" not in body and kind != "console":
            continue
        first = text.count("\n", 0, match.start(3))  # the line the body starts on
        body_lines = body.split("\n")
        if kind == "console":
            body_lines = console_as_doctest(body_lines)
        for offset, line in enumerate(body_lines):
            lines[first + offset] = line
    return "\n".join(lines) if any(">>>" in line for line in lines) else ""


def console_as_doctest(lines: list[str]) -> list[str]:
    """``$ hopperflow ARGS`` followed by output lines -> ``>>> _cli([ARGS])`` + output;
    other commands, and commands shown without output, become blank lines."""
    out = [""] * len(lines)
    i = 0
    while i < len(lines):
        line = lines[i]
        j = i + 1
        while j < len(lines) and not lines[j].startswith("$ ") and lines[j].strip():
            j += 1
        if line.startswith("$ hopperflow ") and j > i + 1:
            out[i] = f">>> _cli({shlex.split(line[2:])[1:]!r})"
            out[i + 1 : j] = lines[i + 1 : j]
        i = max(j, i + 1)
    return out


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
