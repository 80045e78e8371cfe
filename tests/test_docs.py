"""The documentation's code: every ``>>>`` example on a docs page runs and prints what the
page says it prints (the pages' Python blocks, run in order as one session per page)."""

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
        if not rel.startswith(SKIP) and ">>>" in page.read_text(encoding="utf-8"):
            yield rel


def examples(text: str) -> str:
    """The pages' Python blocks that hold ``>>>`` examples, one after another."""
    blocks = [m.group(3) for m in FENCE.finditer(text) if ">>>" in m.group(3)]
    return "\n\n".join(block.strip("\n") + "\n" for block in blocks)


def test_blocks_are_found_and_a_wrong_output_fails():
    page = "```python\n>>> 1 + 1\n3\n```\n"
    test = doctest.DocTestParser().get_doctest(examples(page), {}, "page", "page", 0)
    runner = doctest.DocTestRunner(optionflags=FLAGS)
    runner.run(test, out=lambda _: None)
    assert runner.summarize(verbose=False) == (1, 1)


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
