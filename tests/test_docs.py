"""The documentation's code: every ``>>>`` example on a docs page runs and prints what the
page says it prints (the pages' Python blocks, run in order as one session per page).
The pages' ``console`` blocks are run by tests/test_console_examples.py."""

import doctest
import re
from pathlib import Path

import matplotlib
import pytest

DOCS = Path(__file__).resolve().parent.parent / "docs"
SKIP = ("_build", "api/generated", "auto_examples", "_templates")
FENCE = re.compile(r"^(`{3,}|~{3,})(python|pycon)\s*$(.*?)^\1\s*$", re.M | re.S)
FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE


def pages():
    for page in sorted(DOCS.rglob("*.md")):
        rel = page.relative_to(DOCS).as_posix()
        if not rel.startswith(SKIP) and examples(page.read_text(encoding="utf-8")):
            yield rel


def examples(text: str) -> str:
    """The pages' Python examples as one doctest, line for line with the page (so a
    failure names the page's line): blocks holding ``>>>`` as they are, all else blank."""
    lines = [""] * (text.count("\n") + 1)
    for match in FENCE.finditer(text):
        body = match.group(3)
        if ">>>" not in body:
            continue
        first = text.count("\n", 0, match.start(3))  # the line the body starts on
        for offset, line in enumerate(body.split("\n")):
            lines[first + offset] = line
    return "\n".join(lines) if any(">>>" in line for line in lines) else ""


@pytest.mark.parametrize("page, tried", [("```python\n>>> 1 + 1\n3\n```\n", 1)])
def test_blocks_are_found_and_a_wrong_output_fails(page, tried):
    test = doctest.DocTestParser().get_doctest(examples(page), {}, "p", "p", 0)
    runner = doctest.DocTestRunner(optionflags=FLAGS)
    runner.run(test, out=lambda _: None)
    assert runner.summarize(verbose=False) == (tried, tried)


def test_console_blocks_are_left_to_the_console_test():
    assert examples("```console\n$ hopperflow fit --C 1.4\nmu = 0.5\n```") == ""


@pytest.mark.parametrize("page", list(pages()))
def test_docs_page_examples(page, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # pages that write files write them here
    matplotlib.use("Agg")
    text = examples((DOCS / page).read_text(encoding="utf-8"))
    test = doctest.DocTestParser().get_doctest(text, {}, page, str(DOCS / page), 0)
    runner = doctest.DocTestRunner(optionflags=FLAGS)
    report = []
    runner.run(test, out=report.append)
    failed, tried = runner.summarize(verbose=False)
    assert tried > 0
    assert failed == 0, "".join(report)
